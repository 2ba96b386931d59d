#include "client/envelope/adaptive_plan.h"

#include <algorithm>

namespace perch::envelope {

const char* StopReasonName(StopReason r) {
  switch (r) {
    case StopReason::kDecided:
      return "decided";
    case StopReason::kMaxSamples:
      return "max_samples";
    case StopReason::kBudget:
      return "budget";
    default:
      return "running";
  }
}

void LookAt(const AdaptiveSettings& settings, AdaptivePoint* point) {
  AdaptivePoint& p = *point;
  const ProbInterval cs = MixtureConfidenceSequence(p.k(), p.n(), settings.alpha());
  const ProbInterval next{std::max(p.interval.lo, cs.lo), std::min(p.interval.hi, cs.hi)};
  // An empty intersection (probability <= alpha) falls back to the latest sequence.
  p.interval = next.lo <= next.hi ? next : cs;
  ++p.looks;
  p.verdicts.resize(settings.levels.size());
  bool decided = true;
  for (size_t l = 0; l < settings.levels.size(); ++l) {
    p.verdicts[l] = VerdictOf(p.interval, settings.levels[l]);
    decided = decided && p.verdicts[l] != Verdict::kOpen;
  }
  if (decided) {
    p.stop = StopReason::kDecided;
  } else if (p.n() >= settings.max_samples) {
    p.stop = StopReason::kMaxSamples;
  }
}

AdaptivePlan::AdaptivePlan(const runner::SweepLayout& layout, AdaptiveSettings settings)
    : layout_(&layout), settings_(std::move(settings)), lattice_(layout, settings_.depth) {
  fine_ = lattice_.factor();
  const uint32_t nvn = static_cast<uint32_t>(layout.normal_velocities().size());
  const uint32_t nvt = static_cast<uint32_t>(layout.tangential_velocities().size());
  swept_vn_ = nvn > 1;
  swept_vt_ = nvt > 1;
  for (uint32_t c = 0; c < layout.num_cells(); ++c) {
    AdaptivePoint p;
    p.info = layout.cell(c);
    p.grid_cell = static_cast<int>(c);
    p.key = c;
    p.fine_vn = p.info.vn_index * fine_;
    p.fine_vt = p.info.vt_index * fine_;
    p.verdicts.assign(settings_.levels.size(), Verdict::kOpen);
    index_[{p.info.panel, p.fine_vn, p.fine_vt}] = c;
    points_.push_back(std::move(p));
  }
  if (settings_.depth > 0 && (swept_vn_ || swept_vt_)) {
    for (uint32_t panel = 0; panel < layout.panels().size(); ++panel) {
      for (uint32_t j = 0; j < (swept_vt_ ? nvt - 1 : 1); ++j) {
        for (uint32_t i = 0; i < (swept_vn_ ? nvn - 1 : 1); ++i) {
          pending_.push_back({panel, i * fine_, j * fine_, fine_, 0});
        }
      }
    }
  }
}

uint32_t AdaptivePlan::open_points() const {
  uint32_t n = 0;
  for (const AdaptivePoint& p : points_) n += p.stop == StopReason::kRunning;
  return n;
}

uint32_t AdaptivePlan::PointAt(uint32_t panel, uint32_t i, uint32_t j, uint32_t depth) {
  const auto key = std::make_tuple(panel, i, j);
  if (auto it = index_.find(key); it != index_.end()) return it->second;
  AdaptivePoint p;
  p.key = lattice_.Key(panel, i, j);
  p.info = lattice_.Point(*layout_, p.key);
  p.depth = depth;
  p.fine_vn = i;
  p.fine_vt = j;
  p.verdicts.assign(settings_.levels.size(), Verdict::kOpen);
  const uint32_t index = static_cast<uint32_t>(points_.size());
  index_[key] = index;
  points_.push_back(std::move(p));
  return index;
}

Status AdaptivePlan::Check(const runner::SweepLayout& layout, const AdaptiveSettings& settings) {
  return runner::RefinedLattice::Check(layout, settings.depth);
}

std::vector<uint32_t> AdaptivePlan::Corners(const Square& s) const {
  std::vector<uint32_t> out;
  for (uint32_t dj = 0; dj <= (swept_vt_ ? 1u : 0u); ++dj) {
    for (uint32_t di = 0; di <= (swept_vn_ ? 1u : 0u); ++di) {
      out.push_back(index_.at({s.panel, s.i0 + di * s.size, s.j0 + dj * s.size}));
    }
  }
  return out;
}

std::vector<SampleRequest> AdaptivePlan::BeginRound() {
  std::vector<SampleRequest> requests;
  in_round_.assign(points_.size(), 0);
  std::vector<uint64_t> want(points_.size(), 0);
  uint64_t total = 0;
  for (uint32_t i = 0; i < points_.size(); ++i) {
    const AdaptivePoint& p = points_[i];
    if (p.stop != StopReason::kRunning) continue;
    want[i] = NextLook(p.n(), settings_) - p.n();
    total += want[i];
  }
  // A budget that cannot serve the whole round shares what is left in proportion to each
  // point's request (rounded down, the remainder one sample each in point order), so no
  // part of the sweep is starved for being late in point order.
  const uint64_t left = settings_.budget > used_ ? settings_.budget - used_ : 0;
  if (settings_.budget > 0 && total > left) {
    uint64_t given = 0;
    std::vector<uint64_t> share(points_.size(), 0);
    for (uint32_t i = 0; i < points_.size(); ++i) {
      share[i] = static_cast<uint64_t>((static_cast<unsigned __int128>(want[i]) * left) /
                                       static_cast<unsigned __int128>(total));
      given += share[i];
    }
    for (uint32_t i = 0; i < points_.size() && given < left; ++i) {
      if (share[i] < want[i]) ++share[i], ++given;
    }
    want = std::move(share);
  }
  for (uint32_t i = 0; i < points_.size(); ++i) {
    AdaptivePoint& p = points_[i];
    if (p.stop != StopReason::kRunning) continue;
    if (want[i] == 0) {
      p.stop = StopReason::kBudget;
      continue;
    }
    requests.push_back({i, p.n(), p.n() + static_cast<uint32_t>(want[i])});
    in_round_[i] = 1;
  }
  return requests;
}

void AdaptivePlan::Add(uint32_t point, const runner::CellAggregate& results) {
  points_[point].aggregate.Merge(results);
  used_ += results.n;
}

uint32_t AdaptivePlan::EndRound() {
  ++rounds_;
  for (uint32_t i = 0; i < in_round_.size(); ++i) {
    if (!in_round_[i]) continue;
    LookAt(settings_, &points_[i]);
  }
  in_round_.assign(points_.size(), 0);
  // Refinement: a square whose corners have all stopped is split unless they agree.
  const uint32_t before = static_cast<uint32_t>(points_.size());
  std::vector<Square> still;
  std::vector<Square> children;
  for (const Square& s : pending_) {
    const std::vector<uint32_t> corners = Corners(s);
    bool settled = true, agree = true;
    for (uint32_t c : corners) {
      const AdaptivePoint& p = points_[c];
      settled = settled && p.stop != StopReason::kRunning;
      agree = agree && p.stop == StopReason::kDecided && p.verdicts == points_[corners[0]].verdicts;
    }
    if (!settled) {
      still.push_back(s);
      continue;
    }
    const bool spent = settings_.budget > 0 && used_ >= settings_.budget;
    if (agree || spent || s.depth >= settings_.depth || s.size < 2) continue;
    const uint32_t h = s.size / 2, d = s.depth + 1;
    // New points in row-major order of the halved lattice (v_t rows, v_n inner).
    for (uint32_t dj = 0; dj <= (swept_vt_ ? 2u : 0u); ++dj) {
      for (uint32_t di = 0; di <= (swept_vn_ ? 2u : 0u); ++di) {
        PointAt(s.panel, s.i0 + di * h, s.j0 + dj * h, d);
      }
    }
    for (uint32_t dj = 0; dj <= (swept_vt_ ? 1u : 0u); ++dj) {
      for (uint32_t di = 0; di <= (swept_vn_ ? 1u : 0u); ++di) {
        children.push_back({s.panel, s.i0 + di * h, s.j0 + dj * h, h, d});
      }
    }
  }
  still.insert(still.end(), children.begin(), children.end());
  pending_ = std::move(still);
  return static_cast<uint32_t>(points_.size()) - before;
}

}  // namespace perch::envelope
