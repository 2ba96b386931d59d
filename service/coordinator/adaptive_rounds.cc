#include "service/coordinator/adaptive_rounds.h"

#include <algorithm>

#include "client/envelope/adaptive_sequence.h"

namespace perch::service {
namespace {

// A round's job aims at cells_per_job x samples_per_job trajectories, samples_per_job 200 when
// not given (the default job of a uniform sweep: 4 cells x 200 samples; bench/ found the
// throughput flat from ~400 trajectories per job), however few samples each point asks.
constexpr uint32_t kSamplesPerJob = 200;

std::vector<RoundRequest> ToRows(const envelope::AdaptivePlan& plan,
                                 const std::vector<envelope::SampleRequest>& requests) {
  std::vector<RoundRequest> rows;
  rows.reserve(requests.size());
  for (const envelope::SampleRequest& r : requests) {
    rows.push_back({r.point, plan.points()[r.point].key, r.sample_begin, r.sample_end});
  }
  return rows;
}

}  // namespace

AdaptiveRounds::AdaptiveRounds(const perch::v1::SweepSpec& spec, const runner::SweepLayout& layout,
                               std::vector<RoundRow> stored)
    : plan_(layout, envelope::SettingsOf(spec)), stored_(std::move(stored)) {}

void AdaptiveRounds::AddStored(const std::vector<StoredCells>& results) {
  for (const StoredCells& r : results) {
    for (const perch::v1::CellResult& c : r.cells) {
      results_[c.cell()].emplace_back(r.sample_begin, FromWire(c));
    }
    last_row_ = std::max(last_row_, r.row);
  }
}

runner::CellAggregate AdaptiveRounds::Stored(uint32_t key, uint32_t begin, uint32_t end) const {
  runner::CellAggregate sum;
  auto it = results_.find(key);
  if (it == results_.end()) return sum;
  for (const auto& [sample, a] : it->second) {
    if (sample >= begin && sample < end) sum.Merge(a);
  }
  return sum;
}

uint64_t AdaptiveRounds::round_total() const {
  if (!round_running()) return 0;
  uint64_t n = 0;
  for (const RoundRequest& r : current_) n += r.sample_end - r.sample_begin;
  return n;
}

AdaptiveRounds::Next AdaptiveRounds::Advance(int64_t now_ms) {
  Next next;
  for (;;) {
    if (unconfirmed_) {
      next.kind = Next::kNewRound;
      next.round = stored_.back();
      return next;
    }
    if (begun_) {
      // The round ends only when every requested sample is stored.
      std::vector<runner::CellAggregate> sums;
      sums.reserve(current_.size());
      for (const RoundRequest& r : current_) {
        sums.push_back(Stored(r.key, r.sample_begin, r.sample_end));
        if (sums.back().n != r.sample_end - r.sample_begin) return next;  // kWaiting
      }
      for (size_t i = 0; i < current_.size(); ++i) plan_.Add(current_[i].point, sums[i]);
      for (const RoundRequest& r : current_) {
        auto& v = results_[r.key];
        v.erase(std::remove_if(v.begin(), v.end(),
                               [&](const auto& e) {
                                 return e.first >= r.sample_begin && e.first < r.sample_end;
                               }),
                v.end());
        if (v.empty()) results_.erase(r.key);
      }
      plan_.EndRound();
      begun_ = false;
      current_.clear();
    }
    const uint32_t points = static_cast<uint32_t>(plan_.points().size());
    const uint64_t used = plan_.used();
    const std::vector<RoundRequest> requests = ToRows(plan_, plan_.BeginRound());
    const uint32_t round = plan_.rounds() + 1;
    if (round <= stored_.size()) {
      // A round an earlier coordinator decided: this one must decide the same.
      if (requests != stored_[round - 1].requests) {
        next.kind = Next::kMismatch;
        next.error = "round " + std::to_string(round) +
                     " as stored differs from what this coordinator decides from the earlier "
                     "rounds' results (a different perch-coordinator version started this "
                     "sweep?); finish it with that version";
        return next;
      }
      current_ = requests;
      begun_ = true;
      continue;
    }
    if (requests.empty()) {
      next.kind = Next::kDone;
      return next;
    }
    RoundRow row;
    row.round = round;
    row.requests = requests;
    row.points = points;
    row.open_points = static_cast<uint32_t>(requests.size());
    row.used_before = used;
    row.decided_ms = now_ms;
    stored_.push_back(row);
    current_ = requests;
    begun_ = true;
    unconfirmed_ = true;
  }
}

void AdaptiveRounds::Confirm() { unconfirmed_ = false; }

std::vector<runner::Job> AdaptiveRounds::PlanRoundJobs(const std::vector<RoundRequest>& requests,
                                                       runner::JobSize size) {
  std::vector<runner::Job> jobs;
  for (size_t i = 0; i < requests.size();) {
    const RoundRequest& first = requests[i];
    const uint32_t samples = first.sample_end - first.sample_begin;
    const uint32_t block = size.samples > 0 ? std::min(size.samples, samples) : samples;
    const uint64_t target = uint64_t{std::max<uint32_t>(1, size.cells)} *
                            (size.samples > 0 ? size.samples : kSamplesPerJob);
    const uint32_t max_cells = static_cast<uint32_t>(std::max<uint64_t>(1, target / block));
    size_t end = i + 1;
    while (end < requests.size() && end - i < max_cells &&
           requests[end].key == requests[end - 1].key + 1 &&
           requests[end].sample_begin == first.sample_begin &&
           requests[end].sample_end == first.sample_end) {
      ++end;
    }
    for (uint32_t s = first.sample_begin; s < first.sample_end; s += block) {
      runner::Job j;
      j.cell_begin = first.key;
      j.cell_end = requests[end - 1].key + 1;
      j.sample_begin = s;
      j.sample_end = std::min(first.sample_end, s + block);
      j.id = runner::JobId(j.cell_begin, j.sample_begin);
      jobs.push_back(j);
    }
    i = end;
  }
  return jobs;
}

}  // namespace perch::service
