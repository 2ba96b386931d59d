// The Pareto front of two objectives by an epsilon-constraint scan (Haimes, Lasdon & Wismer
// 1971), a search of its own rather than a filter of the points a single-objective search
// happened to visit:
//   1. the first objective's optimum A (given: the main search's) and its second value;
//   2. the second objective's optimum B: a search (search.h: ISRES, then COBYLA) for the
//      second objective under the same constraints, started from A and the known point
//      with the best second value;
//   3. for each of `levels` thresholds eps evenly between A's and B's second values, a
//      COBYLA search for the first objective under the constraints plus second >= eps,
//      started from the best known point that meets eps.
// Each search is SearchBatched, so on the service its batches run together; points already
// scored are not scored again (the caller's evaluator keeps them).
//
// Thread-safety: runs on the calling thread.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "client/optimize/search.h"

namespace perch::optimize {

/// Both objectives (maximised) and the constraint values (feasible when all <= 0) of a point.
struct BiValue {
  double first = 0, second = 0;
  std::vector<double> constraints;
  bool stop = false;
};

/// Scores a batch of points in order (it may end early at a value with `stop`).
using BiObjective = std::function<std::vector<BiValue>(const std::vector<PendingPoint>&)>;

struct ParetoOptions {
  std::vector<double> lower, upper;
  int num_constraints = 0;
  std::vector<double> first_optimum;  // A
  /// Points scored already, with their values (not scored again; candidate starts).
  std::vector<std::pair<std::vector<double>, BiValue>> known;
  int levels = 5;        // thresholds between A and B
  int evaluations = 20;  // per search (B's and each level's)
  uint64_t seed = 1;
  /// Called once per point scored, in order; `search` is "anchor" (B) or "level K".
  std::function<void(const std::string& search, const PendingPoint&, const BiValue&)> on_record;
};

struct ParetoPoint {
  std::vector<double> x;
  double first = 0, second = 0;
  double epsilon = 0;  // the threshold on the second objective (A: its own value)
  std::string search;  // "A", "B" or "level K"
};

struct ParetoResult {
  std::vector<ParetoPoint> optima;  // A, the levels' optima (second ascending), B
  bool stopped = false;
};

ParetoResult ParetoScan(const BiObjective& f, const ParetoOptions& options);

/// Indices of the non-dominated points of (first, second) pairs (both maximised), sorted by
/// first ascending; equal pairs are kept once.
std::vector<size_t> NonDominated(const std::vector<std::pair<double, double>>& points);

}  // namespace perch::optimize
