// The set of files an envelope is delivered as: DIR/envelope.{csv,json,svg,png} and
// envelope.csv-metadata.json. Shared by
// `perch run` and (for the distributed service) `perch envelope ID --out DIR`.
#pragma once

#include <string>
#include <vector>

#include "client/envelope/envelope.h"
#include "client/envelope/envelope_io.h"
#include "common/util/status.h"

namespace perch::envelope {

/// Creates `dir` if needed and writes the five files; the first failure is returned.
Status WriteEnvelopeOutputs(const std::string& dir, const Envelope& env, const Provenance& prov,
                            const perch::v1::SweepSpec& resolved,
                            const std::vector<MeasuredPoint>& measured);

/// mkdir -p.
Status MakeDirectories(const std::string& dir);

}  // namespace perch::envelope
