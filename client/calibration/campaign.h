// A launcher campaign grouped into conditions: the measured side of calibration.
//
// Trials are grouped by (configuration, surface angle, commanded pitch, gripper, v_n, v_t);
// each condition gets its observed class counts (predictor.h's classes, plus `failure`
// for a failure whose mode was not recorded). A condition in which some failures have no
// recorded mode is coarsened to success/failure as a whole (its recorded modes are counted
// as `failure` too): mixing the two in one multinomial would count those trials twice.
#pragma once

#include <string>
#include <vector>

#include "client/calibration/predictor.h"
#include "client/trials/trials.h"

namespace perch::calibration {

struct Campaign {
  std::vector<trials::Trial> trials;  // file order = flight order
  std::vector<Condition> conditions;
  std::vector<Counts> observed;             // per condition
  std::vector<int> trial_condition;         // per trial
  std::vector<std::string> configurations;  // distinct names, first-seen order
  std::vector<int> fold;                    // per condition: its configuration's index
  std::vector<std::string> model_grippers;  // per model index
  bool any_trace = false;
  int modeless_conditions = 0;  // conditions recorded as success/failure only
  int lapses = 0;               // unknown_failure trials
};

/// Groups `trials` (see above).
Campaign GroupTrials(std::vector<trials::Trial> trials);

/// True when the campaign recorded no failure modes and no lapses (success/failure only):
/// its lapse rate cannot be told from the model's failure rate and must be fixed.
bool LapseUnidentifiable(const Campaign& c);

}  // namespace perch::calibration
