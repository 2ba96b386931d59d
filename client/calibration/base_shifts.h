// Base-model shifts: the lab's own hardware differing from Table I, as candidates.
//
// A launcher campaign is flown with one lab's gear, not the paper's: hand-cut foam, stock
// springs, assembled joints and pads differ from Table I by a spread the lab can state.
// A library effect that mimics such a difference (Hunt-Crossley foam for a lab's stiffer
// foam damping, limit_scale for its weaker pads) would otherwise be named for it: that was
// every false name measured on null campaigns (CALIBRATION.md). So every shift below is
// tried as a candidate beside the effects, with the same margins: one parameter, a factor
// on the model's own value (each configuration's, so mixed grippers stay right) bounded
// to exp(+-2 sd) of the stated spread (95% of labs). An effect is named only when it beats
// every shift that could mimic it; a shift that wins is reported as "the base model is
// off", not as a missing effect, and the search goes on from the model with it.
//
// The spreads are the lab's statement (log-normal sd of the factor); the defaults are the
// physical reasons written beside them. `perch calibrate --base-shifts none` turns the
// candidates off; `--base-shifts foam.damping,pads` picks some.
#pragma once

#include <string>
#include <vector>

namespace perch::calibration {

struct BaseShift {
  std::string name;                // "foam.damping": the candidate is "base:foam.damping"
  std::vector<std::string> paths;  // model fields scaled together by the factor
  double log_sd = 0;               // the lab's spread of the factor (log-normal sd)
  /// The factor multiplies the whole adhesion limit surface (shear and normal capacity,
  /// every polygon point: the lab's pads are bigger or smaller than Fig. 10's), not fields.
  bool limit_surface = false;
  /// The library effect the shift can stand in for, never stacked on it: within the
  /// shift's bounds the two give the same model (limit_scale is a smaller limit surface).
  std::string mimics;
  std::string reason;
};

constexpr char kBaseShiftPrefix[] = "base:";

/// The default table (base_shifts.cc says why each spread).
const std::vector<BaseShift>& BaseShiftTable();
/// "base:foam.damping" -> its entry; nullptr for anything else (effects).
const BaseShift* FindBaseShift(const std::string& item);
inline bool IsBaseShift(const std::string& item) { return item.rfind(kBaseShiftPrefix, 0) == 0; }
/// Two items that may not be stacked (a shift and the effect it mimics).
bool Conflict(const std::string& a, const std::string& b);

}  // namespace perch::calibration
