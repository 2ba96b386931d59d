// DIR/report.md from calibration.json's content: the verdict, the gap before and after,
// the candidates, the confusion matrices, the worst cells and the figures.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "common/util/status.h"

namespace perch::calibration {

Status WriteReport(const nlohmann::json& calibration, const std::string& dir);

}  // namespace perch::calibration
