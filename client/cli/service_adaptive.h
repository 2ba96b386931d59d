// `perch status`, `perch watch` and `perch envelope ID` for adaptive sweeps run by the
// coordinator (client/envelope/ADAPTIVE.md, service/PROTOCOL.md "Adaptive sweeps").
#pragma once

#include <string>

#include "client/envelope/adaptive_run.h"
#include "client/envelope/envelope.h"
#include "common/util/status.h"
#include "perch/v1/service.pb.h"
#include "service/client/service_client.h"

namespace perch::cli {

/// Where a sweep's rounds are, from its status (the coordinator's AdaptiveStatus).
envelope::AdaptiveProgress AdaptiveProgressOf(const perch::v1::SweepStatus& s);

/// The envelope of adaptive sweep `sweep_id` after its finished rounds: every point, page
/// by page, read again from the first page if a round ends between pages; built as `perch
/// run` builds it, so a complete sweep's files are `perch run`'s byte for byte. `spec`
/// receives the sweep's resolved spec.
StatusOr<envelope::Envelope> FetchAdaptiveEnvelope(service::ServiceClient* client,
                                                   const std::string& sweep_id,
                                                   perch::v1::SweepSpec* spec);

}  // namespace perch::cli
