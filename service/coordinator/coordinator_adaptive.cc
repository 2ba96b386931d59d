// Adaptive sweeps on the coordinator (service/PROTOCOL.md, "Adaptive sweeps"): their rounds
// are decided by AdaptiveRounds from stored results, stored with the round's jobs through
// the path that adds samples to any sweep (ExtendSweep), and replayed from the store by a
// restarted coordinator; status and envelope pages say where the rounds are.
#include <spdlog/spdlog.h>

#include <algorithm>

#include "service/client/adaptive_wire.h"
#include "service/coordinator/coordinator.h"

namespace perch::service {

Status Coordinator::LoadAdaptive(size_t index) {
  SweepState& s = *sweeps_[index];
  StatusOr<std::vector<RoundRow>> rounds = store_->LoadRounds(s.row.sweep_id);
  if (!rounds.ok()) return rounds.status();
  StatusOr<std::vector<StoredCells>> results = store_->LoadResultsAfter(s.row.sweep_id, 0);
  if (!results.ok()) return results.status();
  s.rounds = std::make_unique<AdaptiveRounds>(s.row.spec, s.layout, std::move(*rounds));
  s.rounds->AddStored(*results);
  // Outcome tallies over every point, refined ones too.
  std::fill(std::begin(s.by_outcome), std::end(s.by_outcome), 0);
  for (const StoredCells& r : *results) {
    for (const auto& c : r.cells) {
      for (int o = 0; o < sim::kNumOutcomes && o < c.counts_size(); ++o) {
        s.by_outcome[o] += c.counts(o);
      }
    }
  }
  AdvanceAdaptive(index);
  return Status::Ok();
}

void Coordinator::AdvanceAdaptiveSweeps() {
  for (size_t i = 0; i < sweeps_.size(); ++i) {
    SweepState& s = *sweeps_[i];
    if (!s.running() || !s.row.spec.has_adaptive() || !store_ok_) continue;
    if (!s.rounds) {
      // A round could not be stored earlier: start again from what the store holds.
      if (Status st = LoadAdaptive(i); !st.ok()) SetStoreError(st);
      continue;
    }
    if (s.jobs_done == s.jobs.size()) AdvanceAdaptive(i);
  }
}

void Coordinator::AdvanceAdaptive(size_t index) {
  SweepState& s = *sweeps_[index];
  if (!s.rounds) return;
  if (store_ok_ && s.running()) {
    StatusOr<std::vector<StoredCells>> results =
        store_->LoadResultsAfter(s.row.sweep_id, s.rounds->last_row());
    if (!results.ok()) {
      SetStoreError(results.status());
      return;
    }
    s.rounds->AddStored(*results);
  }
  const AdaptiveRounds::Next next = s.rounds->Advance(clock_->WallMs());
  switch (next.kind) {
    case AdaptiveRounds::Next::kWaiting:
      return;
    case AdaptiveRounds::Next::kMismatch:
      if (!s.running()) return;
      spdlog::error("sweep {}: {}", s.row.sweep_id, next.error);
      s.row.state = "failed";
      s.row.error = next.error;
      s.row.finished_ms = clock_->WallMs();
      if (Status st =
              store_->SetSweepState(s.row.sweep_id, "failed", s.row.finished_ms, next.error);
          !st.ok()) {
        SetStoreError(st);
      }
      for (size_t ji : s.pending) s.jobs[ji].queued = false;
      s.pending.clear();
      PublishSweep(s, true);
      return;
    case AdaptiveRounds::Next::kDone:
      if (!s.running()) return;
      s.row.state = "complete";
      s.row.finished_ms = clock_->WallMs();
      if (Status st = store_->SetSweepState(s.row.sweep_id, "complete", s.row.finished_ms);
          !st.ok()) {
        SetStoreError(st);
      }
      spdlog::info("sweep {} complete: {} trajectories in {} rounds, {} points ({} open), {:.1f} s",
                   s.row.sweep_id, s.trajectories_done, s.rounds->plan().rounds(),
                   s.rounds->plan().points().size(), s.rounds->plan().open_points(),
                   (clock_->NowMs() - s.started_ms) / 1000.0);
      return;
    case AdaptiveRounds::Next::kNewRound: {
      if (!s.running() || !store_ok_) return;
      RoundRow round = next.round;
      const std::vector<runner::Job> jobs =
          AdaptiveRounds::PlanRoundJobs(round.requests, options_.job_size);
      round.jobs = static_cast<uint32_t>(jobs.size());
      Status st = ExtendSweep(s, jobs, [&] { return store_->InsertRound(s.row.sweep_id, round); });
      if (!st.ok()) {
        // Not stored: decided again from the store once it works.
        spdlog::warn("sweep {}: round {} not stored: {}", s.row.sweep_id, round.round,
                     st.message());
        s.rounds.reset();
        return;
      }
      s.rounds->Confirm();
      uint64_t trajectories = 0;
      for (const auto& j : jobs) trajectories += j.trajectories();
      spdlog::info("sweep {}: round {}: {} of {} points open, {} trajectories in {} jobs",
                   s.row.sweep_id, round.round, round.open_points, s.rounds->plan().points().size(),
                   trajectories, jobs.size());
      return;
    }
  }
}

void Coordinator::AdaptiveStatusOf(const SweepState& s, perch::v1::AdaptiveStatus* out) const {
  if (!s.rounds) return;
  const envelope::AdaptivePlan& plan = s.rounds->plan();
  out->set_rounds(plan.rounds());
  out->set_round_running(s.rounds->round_running());
  out->set_points(static_cast<uint32_t>(plan.points().size()));
  out->set_refined_points(static_cast<uint32_t>(plan.points().size() - s.layout.num_cells()));
  out->set_open_points(plan.open_points());
  out->set_used(plan.used());
  out->set_budget(plan.settings().budget);
  // The running round's stored trajectories: every stored job's but the finished rounds'
  // (the plan only reads a round's results once it is complete).
  const bool running = s.rounds->round_running();
  out->set_round_done(
      running && s.trajectories_done > plan.used() ? s.trajectories_done - plan.used() : 0);
  out->set_round_total(s.rounds->round_total());
}

void Coordinator::AdaptiveEnvelopePage(const SweepState& s, const perch::v1::EnvelopeRequest& req,
                                       perch::v1::ClientReply* reply) const {
  const std::vector<envelope::AdaptivePoint>& points = s.rounds->plan().points();
  const uint32_t total = static_cast<uint32_t>(points.size());
  const uint32_t first = std::min(req.first_cell(), total);
  const uint32_t count = std::min<uint32_t>(
      total - first, std::max<uint32_t>(1, std::min<uint32_t>(req.max_cells(), 4096)));
  if (first == 0) *reply->mutable_spec() = s.row.spec;
  reply->set_total_cells(total);
  reply->set_first_cell(first);
  for (uint32_t i = first; i < first + count; ++i) {
    AdaptivePointToWire(points[i], reply->add_points());
  }
  AdaptiveStatusOf(s, reply->mutable_adaptive());
}

}  // namespace perch::service
