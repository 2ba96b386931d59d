#include "client/calibration/base_shifts.h"

namespace perch::calibration {

const std::vector<BaseShift>& BaseShiftTable() {
  // Spreads of a lab's build about Table I (1 sd of the log factor), from how each part is
  // made. Deliberately not every parameter: the lab weighs its vehicle (mass), measures its
  // truss stroke, and the wall's stiffness and damping are already fitted (fit.h). Normal
  // and tangential foam damping move together here (one foam), the pads' shear and normal
  // capacity together (one size): a lab whose limit surface changes shape, or whose foam
  // damps differently in shear, is outside these candidates (and the tests' labs are).
  static const std::vector<BaseShift> kTable = {
      {"foam.damping",
       {"foam.normal_damping", "foam.tangential_damping"},
       0.20,
       false,
       "",
       "foam damping is rate-dependent and the least known of Table I (hand-cut, ages)"},
      {"foam.stiffness",
       {"foam.stiffness"},
       0.12,
       false,
       "",
       "hand-cut foam thickness and density"},
      {"truss.joint_friction",
       {"gripper.truss.joint_friction"},
       0.15,
       false,
       "",
       "joint friction depends on the assembly"},
      {"truss.collapse_stiffness",
       {"gripper.truss.collapse_stiffness"},
       0.08,
       false,
       "",
       "the truss spring is a stock part (+-8%)"},
      {"rebound.stiffness",
       {"rebound.stiffness"},
       0.10,
       false,
       "",
       "the rebound spring is a stock part"},
      // Pads weaker or stronger than Fig. 10's by up to 2 sd of a 10% spread: the whole
      // limit surface times a factor in [exp(-0.2), exp(0.2)] (shear and normal together:
      // one pad size). Weaker pads are what limit_scale models too, so the two are never
      // stacked and within 4 AICc they are ambiguous; stronger pads have no effect to
      // mimic them, and without this side of the shift a lab with 20-28% stronger pads
      // had hunt_crossley named (perturbed null campaigns, 2026-12-18).
      {"pads",
       {},
       0.10,
       true,
       "limit_scale",
       "pad capacity varies from pad to pad and with the surface's cleanliness"},
  };
  return kTable;
}

const BaseShift* FindBaseShift(const std::string& item) {
  if (!IsBaseShift(item)) return nullptr;
  const std::string name = item.substr(sizeof(kBaseShiftPrefix) - 1);
  for (const auto& s : BaseShiftTable())
    if (s.name == name) return &s;
  return nullptr;
}

bool Conflict(const std::string& a, const std::string& b) {
  const BaseShift* sa = FindBaseShift(a);
  const BaseShift* sb = FindBaseShift(b);
  if (sa != nullptr && !sa->mimics.empty() && sa->mimics == b) return true;
  if (sb != nullptr && !sb->mimics.empty() && sb->mimics == a) return true;
  return false;
}

}  // namespace perch::calibration
