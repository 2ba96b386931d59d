// The paper's vehicle and grippers as parameter sets. Every value is explained in
// worker/model/ASSUMPTIONS.md; this file is the only place numbers of the model live.
#pragma once

#include <string_view>

#include "common/util/status.h"
#include "perch/v1/model.pb.h"

namespace perch::model {

/// The 120 g quadrotor with the dry-adhesive opposed-grip gear of Sections II-III, with
/// the integration settings chosen by the convergence study (worker/sim/INTEGRATION.md).
perch::v1::Model PaperModel();

/// Gripper presets: "dry-adhesive" (Fig. 6 limit surface) and "microspine" (Section II-F,
/// Fig. 10). Unknown names give InvalidArgument listing the valid ones.
Status ApplyGripperPreset(std::string_view preset, perch::v1::Gripper* gripper);

/// The preset names, for help texts.
inline constexpr std::string_view kGripperPresets[] = {"dry-adhesive", "microspine"};

}  // namespace perch::model
