// The search: NLopt's ISRES (Runarsson & Yao's improved stochastic ranking evolution
// strategy, a global method that handles inequality constraints) over the design box, then
// a COBYLA polish (derivative-free, constrained) from the best point found. Objectives are
// Monte Carlo estimates on common random numbers: piecewise constant in the design, so no
// gradient method applies. Coordinates are scaled to [0, 1] for NLopt.
//
// Deterministic: ISRES's random numbers come from NLopt's generator seeded with `seed`, the
// objective is a pure function of the point, so the same problem and seed give the same
// history. Points already evaluated are not evaluated again (a cache keyed by the exact
// coordinates). SearchBatched hands the points over in batches that can be evaluated
// together (on the service: every worker busy) with the same history.
//
// Thread-safety: Search() runs on the calling thread (the objective may use threads).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace perch::optimize {

/// What the objective returns for a point: the value to maximise and the constraint values
/// (feasible when every one is <= 0; scaled to order 1). `stop` ends the search (the point's
/// value is then not used).
struct PointValue {
  double objective = 0;
  std::vector<double> constraints;
  bool stop = false;
};

struct SearchRecord {
  std::vector<double> x;  // natural units
  PointValue value;
  bool feasible = false;
  std::string phase;  // "global" or "local"
};

struct SearchOptions {
  std::vector<double> lower, upper;
  /// Points evaluated first, in order (inside the bounds; e.g. the base design and known
  /// designs): they are candidates like any other, and the polish starts from the best
  /// point found, so the search never ends below the best of them.
  std::vector<std::vector<double>> starts;
  int num_constraints = 0;
  int evaluations = 60;         // the whole budget (global + local)
  double local_fraction = 0.3;  // share of it for the COBYLA polish
  uint64_t seed = 1;
  /// SearchBatched: hand over whole batches (false: one point at a time, the plain
  /// sequential search; the same history, for checking that batching changes nothing).
  bool batches = true;
  /// Called after every new evaluation (for progress and best-so-far output).
  std::function<void(const std::vector<SearchRecord>&)> on_record;
};

struct SearchResult {
  std::vector<SearchRecord> history;  // every point evaluated, in order
  int best = -1;                      // best feasible record (or, if none, the least violating)
  bool stopped = false;               // the objective asked to stop
  bool any_feasible = false;
  /// Points evaluated in a batch that the search then did not ask for (0 for ISRES and
  /// COBYLA: a batch is the rest of a generation, or one polish step).
  int speculative = 0;
};

/// Maximises `f` over the box. `f` is called only with points inside the bounds.
SearchResult Search(const std::function<PointValue(const std::vector<double>&)>& f,
                    const SearchOptions& options);

/// A point the search asks for, and the phase asking ("start", "global", "local").
struct PendingPoint {
  std::vector<double> x;
  std::string phase;
};

/// Evaluates a batch of points (e.g. together on the distributed service) and returns their
/// values in order; it may end early at a value with `stop`, or return fewer values.
using BatchObjective = std::function<std::vector<PointValue>(const std::vector<PendingPoint>&)>;

/// Search() with the points handed over in batches: the starts and each ISRES generation
/// together (their members are drawn before any is evaluated), the COBYLA polish one at a
/// time. The search is replayed on the values known after each batch, so history, optimum
/// and every decision are exactly those of Search() on the same values. `on_record` is
/// called after every evaluated point, in evaluation order.
SearchResult SearchBatched(const BatchObjective& f, const SearchOptions& options);

/// The index of the best record of `history` (feasible with the largest objective; if none
/// is feasible, the one with the smallest total violation); -1 if empty.
int BestRecord(const std::vector<SearchRecord>& history);

}  // namespace perch::optimize
