#include "client/calibration/campaign.h"

#include <map>
#include <tuple>

namespace perch::calibration {

Campaign GroupTrials(std::vector<trials::Trial> trials) {
  Campaign d;
  std::map<std::tuple<std::string, double, double, std::string, double, double>, int> index;
  std::map<std::string, int> gripper_model, config_index;
  for (const auto& t : trials) {
    if (!gripper_model.count(t.gripper)) {
      gripper_model[t.gripper] = static_cast<int>(d.model_grippers.size());
      d.model_grippers.push_back(t.gripper);
    }
    if (!config_index.count(t.configuration)) {
      config_index[t.configuration] = static_cast<int>(d.configurations.size());
      d.configurations.push_back(t.configuration);
    }
    const auto key = std::make_tuple(t.configuration, t.surface_angle, t.pitch, t.gripper,
                                     t.normal_velocity, t.tangential_velocity);
    auto it = index.find(key);
    if (it == index.end()) {
      Condition c;
      c.model = gripper_model[t.gripper];
      c.configuration = t.configuration;
      c.surface_angle = t.surface_angle;
      c.pitch = t.pitch;
      c.normal_velocity = t.normal_velocity;
      c.tangential_velocity = t.tangential_velocity;
      it = index.emplace(key, static_cast<int>(d.conditions.size())).first;
      d.conditions.push_back(c);
      d.observed.push_back(Counts{});
      d.fold.push_back(config_index[t.configuration]);
    }
    d.trial_condition.push_back(it->second);
    ++d.observed[static_cast<size_t>(it->second)][static_cast<size_t>(t.outcome)];
    d.any_trace = d.any_trace || !t.trace.empty();
    if (t.outcome == trials::Observed::kUnknownFailure) ++d.lapses;
  }
  // Coarsen conditions that mix recorded and unrecorded failure modes.
  for (auto& k : d.observed) {
    if (k[kFailureClass] == 0) continue;
    ++d.modeless_conditions;
    for (int c = 1; c < kNumClasses; ++c) {
      if (c == kUnknownClass) continue;  // a lapse stays a lapse
      k[kFailureClass] += k[static_cast<size_t>(c)];
      k[static_cast<size_t>(c)] = 0;
    }
  }
  d.trials = std::move(trials);
  return d;
}

bool LapseUnidentifiable(const Campaign& c) {
  if (c.lapses > 0) return false;
  for (const auto& k : c.observed) {
    for (int cls = 1; cls < kNumClasses; ++cls) {
      if (k[static_cast<size_t>(cls)] > 0) return false;  // a recorded mode
    }
  }
  return c.modeless_conditions > 0;
}

}  // namespace perch::calibration
