// Trials that would separate rival candidates: where two fitted models the data cannot
// tell apart predict different outcome mixes, and how many trials a test needs there.
#pragma once

#include <nlohmann/json.hpp>
#include <vector>

#include "client/calibration/campaign.h"
#include "client/calibration/selection.h"

namespace perch::calibration {

/// Every configuration over the launcher's useful range (the measured range widened to
/// 0.2-3.6 m/s x 0-1 m/s: the trials that separate two effects are usually outside the
/// campaign that could not), 48 samples per point on draws of their own (`seed`), ranked
/// by the largest total variation distance between any two rivals' outcome mixes; the six
/// best, each with every rival's predicted mix and the trials a two-sided 5% test with 80%
/// power needs on the class that differs most between the two most different rivals:
/// n = 7.84 (p1 q1 + p2 q2 + 0.02) / (p1 - p2)^2, at least 5.
StatusOr<nlohmann::json> SeparatingTrials(const Campaign& d,
                                          const std::vector<perch::v1::Model>& models,
                                          const perch::v1::LauncherScatter& scatter, uint64_t seed,
                                          int threads, const std::vector<const Scored*>& rivals);

}  // namespace perch::calibration
