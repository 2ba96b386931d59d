// The rounds of one adaptive sweep on the coordinator (client/envelope/ADAPTIVE.md,
// service/PROTOCOL.md "Adaptive sweeps"): the embedded AdaptivePlan, fed with the results
// the store holds.
//
// A round's requests are decided by AdaptivePlan::BeginRound from the finished rounds
// only; the coordinator stores them (adaptive_rounds) in the transaction that adds the
// round's jobs, and the round ends (AdaptivePlan::Add, EndRound) once every requested sample
// is stored. A restarted coordinator builds a new AdaptiveRounds from the stored rounds and
// results: it replays the stored rounds, checking that each one decides exactly the
// requests that were stored, and continues where the last one stands. Results are summed
// exactly (aggregate.h), so nothing depends on which worker ran what, when, or how jobs
// were cut.
//
// Thread-safety: not thread-safe; the coordinator's thread owns it.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "client/envelope/adaptive_plan.h"
#include "service/store/store.h"
#include "worker/runner/planner.h"

namespace perch::service {

class AdaptiveRounds {
 public:
  /// `layout` (the sweep's) must outlive this. `stored`: the rounds decided so far, in order.
  AdaptiveRounds(const perch::v1::SweepSpec& spec, const runner::SweepLayout& layout,
                 std::vector<RoundRow> stored);

  /// Takes results stored after last_row() (Store::LoadResultsAfter(sweep, last_row())).
  void AddStored(const std::vector<StoredCells>& results);
  int64_t last_row() const { return last_row_; }

  /// What Advance found.
  struct Next {
    enum Kind { kWaiting, kNewRound, kDone, kMismatch } kind = kWaiting;
    RoundRow round;     // kNewRound: to store with its jobs, then Confirm()
    std::string error;  // kMismatch: which stored round this coordinator decides otherwise
  };
  /// Ends the running round if every requested sample is in, replays stored rounds, and
  /// decides the next round (kNewRound, the same one again until Confirm()), or finds the
  /// sweep done (no point open).
  Next Advance(int64_t now_ms);
  /// The round Advance returned is stored: it runs now.
  void Confirm();

  const envelope::AdaptivePlan& plan() const { return plan_; }
  /// Rounds decided (stored), the running one included.
  uint32_t decided() const { return static_cast<uint32_t>(stored_.size()); }
  bool round_running() const { return begun_ && !unconfirmed_; }
  /// Trajectories requested by the running round.
  uint64_t round_total() const;

  /// Jobs for a round's requests: consecutive points (keys k, k + 1, ...) asking for the same
  /// samples share a job of about size.cells x size.samples trajectories (size.samples 0:
  /// 200), at least one point; size.samples > 0 also splits a point's samples. Ids are JobId(first
  /// key, first sample): unique, as a point's rounds ask for disjoint samples.
  static std::vector<runner::Job> PlanRoundJobs(const std::vector<RoundRequest>& requests,
                                                runner::JobSize size);

 private:
  /// Samples stored for `key` within [begin, end), summed.
  runner::CellAggregate Stored(uint32_t key, uint32_t begin, uint32_t end) const;

  envelope::AdaptivePlan plan_;
  std::vector<RoundRow> stored_;
  std::vector<RoundRequest> current_;  // the running round's requests
  bool begun_ = false;                 // BeginRound was called for current_
  bool unconfirmed_ = false;           // current_ was decided here and is not stored yet
  // Stored results not yet added to the plan: key -> (sample_begin, aggregate) per job.
  std::map<uint32_t, std::vector<std::pair<uint32_t, runner::CellAggregate>>> results_;
  int64_t last_row_ = 0;
};

}  // namespace perch::service
