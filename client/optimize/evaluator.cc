#include "client/optimize/evaluator.h"

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "client/envelope/build_envelope.h"
#include "client/envelope/summary.h"
#include "worker/runner/sampler.h"

namespace perch::optimize {
namespace {

using perch::v1::Constraint;
using perch::v1::Objective;

constexpr uint64_t kRobustLabel = 0x726f62757374ULL;  // "robust"

// Linear-interpolation quantile (type 7) of `v` (not empty).
double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double h = q * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(h));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (h - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

// The sweep with its uncertain parameters fixed at the m-th parameter draw of `seed`.
perch::v1::SweepSpec FixParameters(const perch::v1::SweepSpec& s, uint64_t seed, uint32_t m) {
  perch::v1::SweepSpec d = s;
  d.set_seed(seed);
  auto sampler = runner::Sampler::Make(d);
  perch::v1::SweepSpec fixed = s;
  fixed.clear_uncertainty();
  if (!sampler.ok()) return fixed;
  for (auto& cfg : *fixed.mutable_configurations()) {
    sampler->DrawParameters(m, 0, cfg.mutable_resolved_model());
  }
  return fixed;
}

}  // namespace

std::string DeterministicBytes(const google::protobuf::Message& m) {
  std::string out;
  {
    google::protobuf::io::StringOutputStream stream(&out);
    google::protobuf::io::CodedOutputStream coded(&stream);
    coded.SetSerializationDeterministic(true);
    m.SerializeToCodedStream(&coded);
  }
  return out;
}

uint64_t DeriveSeed(uint64_t seed, uint64_t label) {
  uint64_t z = seed ^ (label * 0x9e3779b97f4a7c15ULL);
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

StatusOr<perch::v1::SweepSpec> Evaluator::DesignSweep(const Design& design) const {
  const YAML::Node overlay = YAML::Load(DesignYaml(design));
  if (overlay.IsNull()) return problem_.base;
  return ApplyModelOverlay(problem_.base, overlay, "design");
}

void Evaluator::Prefetch(const std::vector<Candidate>& candidates) {
  if (!remote_ || candidates.empty()) return;
  recording_ = true;
  for (const Candidate& c : candidates) (void)Evaluate(c.design, c.seed);
  recording_ = false;
  PrefetchSweeps({});
}

void Evaluator::PrefetchSweeps(const std::vector<perch::v1::SweepSpec>& sweeps) {
  if (!remote_) return;
  if (!sweeps.empty()) {
    recording_ = true;
    for (const auto& s : sweeps) (void)Run(s);
    recording_ = false;
  }
  std::vector<perch::v1::SweepSpec> specs = std::move(recorded_);
  std::vector<int> uses = std::move(recorded_uses_);
  recorded_.clear();
  recorded_uses_.clear();
  recorded_index_.clear();
  if (specs.empty() || !failure_.ok() || (stop_ && stop_->load())) return;
  auto batch = remote_(specs);
  if (!batch.ok()) {
    failure_ = batch.status().WithContext("the service");
    return;
  }
  if (batch->interrupted) return;  // the stop flag is up: every Run returns incomplete
  for (size_t i = 0; i < specs.size(); ++i) {
    Prefetched& p = prefetched_[DeterministicBytes(specs[i])];
    p.cells = std::move(batch->cells[i]);
    p.uses += uses[i];
  }
}

std::vector<Evaluation> Evaluator::EvaluateAll(const std::vector<Candidate>& candidates) {
  Prefetch(candidates);
  std::vector<Evaluation> out;
  for (const Candidate& c : candidates) {
    out.push_back(Evaluate(c.design, c.seed));
    if (out.back().interrupted) break;
  }
  return out;
}

runner::LocalRunResult Evaluator::Run(const perch::v1::SweepSpec& spec) {
  if (remote_) {
    runner::LocalRunResult r;
    if (!failure_.ok() || (stop_ && stop_->load())) return r;
    const std::string key = DeterministicBytes(spec);
    if (recording_) {
      // Placeholder cells (one trajectory each, a success): only the sweeps asked for
      // matter, and they do not depend on the results.
      auto [it, added] = recorded_index_.emplace(key, recorded_.size());
      if (added) {
        recorded_.push_back(spec);
        recorded_uses_.push_back(0);
      }
      ++recorded_uses_[it->second];
      auto layout = runner::SweepLayout::Build(spec);
      r.cells.assign(layout.ok() ? layout->num_cells() : 1, runner::CellAggregate{});
      for (auto& c : r.cells) c.n = 1, c.counts[0] = 1;
      r.complete = true;
      return r;
    }
    std::vector<runner::CellAggregate> cells;
    if (auto it = prefetched_.find(key); it != prefetched_.end()) {
      if (--it->second.uses <= 0) {
        cells = std::move(it->second.cells);
        prefetched_.erase(it);
      } else {
        cells = it->second.cells;
      }
    } else {
      auto batch = remote_({spec});
      if (!batch.ok()) {
        failure_ = batch.status().WithContext("the service");
        return r;
      }
      if (batch->interrupted) return r;
      cells = std::move(batch->cells.front());
    }
    r.cells = std::move(cells);
    for (const auto& c : r.cells) r.done += c.n;
    r.total = r.done;
    r.complete = true;
    trajectories_ += r.done;
    return r;
  }
  auto program = runner::SweepProgram::Make(spec);
  if (!program.ok()) {
    failure_ = program.status();
    return {};
  }
  runner::LocalRunOptions options;
  options.threads = std::max(1, threads_);
  options.stop = stop_;
  options.checkpoint_interval_s = 1e9;
  runner::LocalRunResult r = runner::RunLocally(*program, options);
  trajectories_ += r.done;
  return r;
}

double Evaluator::ExpectedSuccess(const perch::v1::ApproachDistribution& a, perch::v1::SweepSpec s,
                                  uint64_t seed, Evaluation* e) {
  s.set_seed(seed);
  s.mutable_normal_velocity()->Clear();
  s.mutable_normal_velocity()->add_values(a.normal_velocity_mean());
  s.mutable_tangential_velocity()->Clear();
  s.mutable_tangential_velocity()->add_values(a.tangential_velocity_mean());
  s.clear_pitch();
  s.mutable_scatter()->set_normal_velocity(a.normal_velocity_sd());
  s.mutable_scatter()->set_tangential_velocity(a.tangential_velocity_sd());
  s.mutable_scatter()->set_pitch(a.pitch_sd());
  s.set_samples_per_cell(a.samples());
  const runner::LocalRunResult r = Run(s);
  e->trajectories += r.done;
  if (!r.complete) {
    e->interrupted = true;
    return kNaN;
  }
  double sum = 0;
  for (const auto& c : r.cells) {
    sum += static_cast<double>(c.counts[sim::OutcomeIndex(sim::Outcome::kSuccess)]) / c.n;
  }
  return sum / static_cast<double>(r.cells.size());
}

void Evaluator::GridFigures(perch::v1::SweepSpec s, uint64_t seed, Evaluation* e) {
  s.set_seed(seed);
  auto layout = runner::SweepLayout::Build(s);
  const runner::LocalRunResult r = Run(s);
  e->trajectories += r.done;
  if (!r.complete || !layout.ok()) {
    e->interrupted = true;
    return;
  }
  const envelope::Envelope env = envelope::BuildEnvelope(s.name(), *layout, r.cells);
  double area = 0, worst_min_vn = -HUGE_VAL;
  for (const auto& ps : envelope::Summarise(env)) {
    if (std::isfinite(ps.success_area)) area += ps.success_area;
    worst_min_vn =
        std::max(worst_min_vn, std::isfinite(ps.min_perch_vn) ? ps.min_perch_vn : HUGE_VAL);
  }
  uint64_t latched = 0;
  int64_t force = 0, margin = 0;
  for (const auto& c : r.cells) {
    latched += c.latched;
    force += c.sum_peak_force;
    margin += c.sum_margin;
  }
  e->figures[Constraint::SUCCESS_AREA] = area;
  e->figures[Constraint::MIN_PERCH_NORMAL_VELOCITY] =
      std::isfinite(worst_min_vn) ? worst_min_vn : kNaN;
  e->figures[Constraint::MEAN_PEAK_REBOUND_FORCE] =
      latched ? static_cast<double>(force) * 1e-9 / static_cast<double>(latched) : kNaN;
  e->figures[Constraint::MEAN_LIMIT_MARGIN] =
      latched ? static_cast<double>(margin) * 1e-9 / static_cast<double>(latched) : kNaN;
}

double Evaluator::ObjectiveValue(const Objective& o, const perch::v1::SweepSpec& s, uint64_t seed,
                                 Evaluation* e) {
  auto plain = [&](const perch::v1::SweepSpec& spec, Evaluation* into) {
    if (o.kind() == Objective::EXPECTED_SUCCESS) {
      return ExpectedSuccess(o.approach(), spec, seed, into);
    }
    GridFigures(spec, seed, into);
    return into->figures[Constraint::SUCCESS_AREA];
  };
  if (!o.has_robust()) {
    if (o.kind() == Objective::EXPECTED_SUCCESS) {
      if (std::isnan(e->figures[Constraint::EXPECTED_SUCCESS])) {
        e->figures[Constraint::EXPECTED_SUCCESS] = plain(s, e);
      }
      return e->figures[Constraint::EXPECTED_SUCCESS];
    }
    if (std::isnan(e->figures[Constraint::SUCCESS_AREA])) plain(s, e);
    return e->figures[Constraint::SUCCESS_AREA];
  }
  std::vector<double> values;
  const uint64_t outer = DeriveSeed(seed, kRobustLabel);
  for (int m = 0; m < o.robust().draws() && !e->interrupted; ++m) {
    Evaluation scratch;
    const double v = plain(FixParameters(s, outer, static_cast<uint32_t>(m)), &scratch);
    e->trajectories += scratch.trajectories;
    if (scratch.interrupted) e->interrupted = true;
    values.push_back(v);
  }
  if (e->interrupted) return kNaN;
  return Quantile(values, o.robust().quantile());
}

std::string Evaluator::Key(const Design& design, uint64_t seed) {
  std::string key = design.gripper;
  char buf[64];
  for (const Assignment& a : design.values) {
    std::snprintf(buf, sizeof(buf), "=%a;", a.value);
    key += "|" + a.parameter + buf;
  }
  std::snprintf(buf, sizeof(buf), "@%llu", static_cast<unsigned long long>(seed));
  return key + buf;
}

void Evaluator::Remember(const std::map<std::string, Evaluation>& done) {
  for (const auto& [key, e] : done) memo_[key] = Known{e, false};
}

Evaluation Evaluator::Evaluate(const Design& design, uint64_t seed) {
  const std::string key = Key(design, seed);
  if (auto it = memo_.find(key); it != memo_.end()) {
    if (!recording_ && !it->second.counted) {
      it->second.counted = true;
      trajectories_ += it->second.e.trajectories;
    }
    return it->second.e;
  }
  Evaluation e = Compute(design, seed);
  if (!recording_ && !e.interrupted && failure_.ok()) {
    memo_[key] = Known{e, true};
    if (on_evaluated_) on_evaluated_(key, e);
  }
  return e;
}

Evaluation Evaluator::Compute(const Design& design, uint64_t seed) {
  Evaluation e;
  auto spec = DesignSweep(design);
  if (!spec.ok()) {
    e.status = spec.status();
    return e;
  }
  const perch::v1::OptimizeSpec& os = problem_.spec;
  if (problem_.needs_grid()) GridFigures(*spec, seed, &e);
  if (!e.interrupted) e.objective = ObjectiveValue(os.objective(), *spec, seed, &e);
  if (!e.interrupted && os.has_second_objective()) {
    e.second = ObjectiveValue(os.second_objective(), *spec, seed, &e);
  }
  if (!e.interrupted) {
    for (const auto& c : os.constraints()) {
      if (c.figure() == Constraint::EXPECTED_SUCCESS &&
          std::isnan(e.figures[Constraint::EXPECTED_SUCCESS])) {
        const Objective& o = os.objective().kind() == Objective::EXPECTED_SUCCESS
                                 ? os.objective()
                                 : os.second_objective();
        e.figures[Constraint::EXPECTED_SUCCESS] = ExpectedSuccess(o.approach(), *spec, seed, &e);
      }
    }
  }
  return e;
}

}  // namespace perch::optimize
