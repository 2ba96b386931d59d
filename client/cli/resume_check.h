// `perch run --resume DIR` may be given the sweep file and --set values again (as a user
// repeats the command line that was interrupted): they must describe the very sweep
// interrupted in DIR. This names what differs when they do not.
#pragma once

#include <string>

#include "perch/v1/sweep.pb.h"

namespace perch::cli {

/// Empty when `given` (the sweep file and --set values resolved now) equals `interrupted`
/// (DIR/.perch-run/sweep.binpb); otherwise one line per differing field (at most
/// `max_fields`, then "..."): "normal_velocity.count: 34 in the interrupted run, 20 now".
std::string DescribeSweepDifferences(const perch::v1::SweepSpec& interrupted,
                                     const perch::v1::SweepSpec& given, int max_fields = 6);

}  // namespace perch::cli
