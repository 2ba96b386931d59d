// The coordinator's health and metrics in Prometheus text exposition format, served on a
// local port by perch-coordinator (--metrics-port): /metrics and /healthz.
#pragma once

#include <string>

#include "service/coordinator/coordinator.h"

namespace perch::service {

/// Prometheus text format (version 0.0.4) of a metrics snapshot.
std::string FormatPrometheus(const CoordinatorMetrics& m);

}  // namespace perch::service
