// The search, the sensitivity analysis and the overlay rules on problems whose answers are
// known without the optimiser.
#include "client/optimize/search.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "client/optimize/design_overlay.h"
#include "client/optimize/pareto.h"
#include "client/optimize/sensitivity.h"
#include "client/optimize/spec_loader.h"
#include "client/sweep/sweep_loader.h"

namespace perch::optimize {
namespace {

// max -(x-0.3)^2 - (y-0.7)^2 subject to x + y <= 0.8 on [0,1]^2: the unconstrained peak
// (0.3, 0.7) is cut off; the optimum is its projection on x + y = 0.8, (0.2, 0.6), where the
// objective's gradient (0.2, 0.2) is normal to the constraint.
PointValue Quadratic(const std::vector<double>& x) {
  PointValue v;
  v.objective = -std::pow(x[0] - 0.3, 2) - std::pow(x[1] - 0.7, 2);
  v.constraints = {x[0] + x[1] - 0.8};
  return v;
}

SearchOptions QuadraticOptions(uint64_t seed) {
  SearchOptions o;
  o.lower = {0, 0};
  o.upper = {1, 1};
  o.starts = {{0.9, 0.1}};
  o.num_constraints = 1;
  o.evaluations = 400;
  o.local_fraction = 0.4;
  o.seed = seed;
  return o;
}

TEST(SearchTest, FindsTheConstrainedOptimumOfAKnownProblem) {
  const SearchResult r = Search(Quadratic, QuadraticOptions(3));
  ASSERT_GE(r.best, 0);
  const SearchRecord& b = r.history[static_cast<size_t>(r.best)];
  EXPECT_TRUE(b.feasible);
  EXPECT_NEAR(b.x[0], 0.2, 0.005);
  EXPECT_NEAR(b.x[1], 0.6, 0.005);
  EXPECT_LE(b.x[0] + b.x[1], 0.8 + 1e-9);
  EXPECT_LE(static_cast<int>(r.history.size()), 400);
  // Both phases ran, and the polish improved on the global phase's best.
  double global_best = -HUGE_VAL;
  for (const auto& h : r.history) {
    if (h.phase != "local" && h.feasible) global_best = std::max(global_best, h.value.objective);
  }
  EXPECT_GT(b.value.objective, global_best);
  EXPECT_EQ(b.phase, "local");
}

TEST(SearchTest, AMonotoneObjectiveEndsOnItsConstraint) {
  // max x + 2y subject to y <= 0.4 and x <= 0.9 (both bind): optimum (0.9, 0.4).
  SearchOptions o;
  o.lower = {0, 0};
  o.upper = {1, 1};
  o.num_constraints = 2;
  o.evaluations = 300;
  o.seed = 11;
  const SearchResult r = Search(
      [](const std::vector<double>& x) {
        PointValue v;
        v.objective = x[0] + 2 * x[1];
        v.constraints = {(x[1] - 0.4) / 0.4, (x[0] - 0.9) / 0.9};
        return v;
      },
      o);
  const SearchRecord& b = r.history[static_cast<size_t>(r.best)];
  EXPECT_TRUE(b.feasible);
  EXPECT_NEAR(b.x[0], 0.9, 0.01);
  EXPECT_NEAR(b.x[1], 0.4, 0.01);
}

TEST(SearchTest, DeterministicPerSeed) {
  const SearchResult a = Search(Quadratic, QuadraticOptions(5));
  const SearchResult b = Search(Quadratic, QuadraticOptions(5));
  const SearchResult c = Search(Quadratic, QuadraticOptions(6));
  ASSERT_EQ(a.history.size(), b.history.size());
  for (size_t i = 0; i < a.history.size(); ++i) EXPECT_EQ(a.history[i].x, b.history[i].x);
  bool differs = a.history.size() != c.history.size();
  for (size_t i = 0; !differs && i < a.history.size(); ++i) {
    differs = a.history[i].x != c.history[i].x;
  }
  EXPECT_TRUE(differs) << "another seed gives another search";
}

TEST(SearchTest, StopsWhenTheObjectiveAsks) {
  int calls = 0;
  const SearchResult r = Search(
      [&](const std::vector<double>& x) {
        PointValue v = Quadratic(x);
        v.stop = ++calls == 6;
        return v;
      },
      QuadraticOptions(1));
  EXPECT_TRUE(r.stopped);
  EXPECT_EQ(r.history.size(), 5u);  // the stopped evaluation is not recorded
  EXPECT_GE(r.best, 0);
}

TEST(SearchTest, BatchesChangeNothingAndHoldWholeGenerations) {
  // The same search handed over in batches (as on the service) and one point at a time.
  std::vector<size_t> sizes;
  std::vector<std::vector<double>> order;
  auto batched_f = [&](const std::vector<PendingPoint>& points) {
    sizes.push_back(points.size());
    std::vector<PointValue> values;
    for (const PendingPoint& p : points) {
      order.push_back(p.x);
      values.push_back(Quadratic(p.x));
    }
    return values;
  };
  SearchOptions o = QuadraticOptions(5);
  const SearchResult batched = SearchBatched(batched_f, o);
  o.batches = false;
  const SearchResult plain = Search(Quadratic, o);
  ASSERT_EQ(batched.history.size(), plain.history.size());
  for (size_t i = 0; i < plain.history.size(); ++i) {
    EXPECT_EQ(batched.history[i].x, plain.history[i].x) << i;
    EXPECT_EQ(batched.history[i].phase, plain.history[i].phase) << i;
    EXPECT_EQ(batched.history[i].value.objective, plain.history[i].value.objective) << i;
  }
  EXPECT_EQ(batched.best, plain.best);
  EXPECT_EQ(batched.speculative, 0);
  // Every point evaluated once, in the history's order.
  ASSERT_EQ(order.size(), plain.history.size());
  for (size_t i = 0; i < order.size(); ++i) EXPECT_EQ(order[i], plain.history[i].x);
  // ISRES's generations (12 members for 2 parameters) went in whole batches: the start and
  // the first generation's 11 new members together, then 12 (minus survivors already known).
  ASSERT_GE(sizes.size(), 3u);
  EXPECT_EQ(sizes[0], 12u);
  size_t most = 0;
  for (size_t k : sizes) most = std::max(most, k);
  EXPECT_EQ(most, 12u);
  EXPECT_EQ(sizes.back(), 1u);  // the COBYLA polish: one point at a time
}

TEST(ParetoTest, TheEpsilonConstraintScanLiesOnAKnownFront) {
  // max f1 = x, max f2 = 1 - x^2 - y^2 on [0,1]^2 with x + y <= 1.5 (not binding on the
  // front): every Pareto-optimal point has y = 0, so the front is f2 = 1 - f1^2, f1 in [0, 1].
  auto f = [](const std::vector<PendingPoint>& points) {
    std::vector<BiValue> out;
    for (const PendingPoint& p : points) {
      BiValue v;
      v.first = p.x[0];
      v.second = 1 - p.x[0] * p.x[0] - p.x[1] * p.x[1];
      v.constraints = {(p.x[0] + p.x[1] - 1.5) / 1.5};
      out.push_back(v);
    }
    return out;
  };
  ParetoOptions o;
  o.lower = {0, 0};
  o.upper = {1, 1};
  o.num_constraints = 1;
  o.first_optimum = {1.0, 0.3};  // the first objective's optimum (any y)
  o.levels = 4;
  o.evaluations = 60;
  o.seed = 3;
  const ParetoResult r = ParetoScan(f, o);
  ASSERT_FALSE(r.stopped);
  ASSERT_EQ(r.optima.size(), 6u);  // A, 4 levels, B
  EXPECT_EQ(r.optima.front().search, "A");
  EXPECT_EQ(r.optima.back().search, "B");
  // B: the second objective's optimum, (0, 0), f2 = 1.
  EXPECT_NEAR(r.optima.back().second, 1.0, 1e-3);
  for (size_t i = 1; i + 1 < r.optima.size(); ++i) {
    const ParetoPoint& p = r.optima[i];
    // On the front (y -> 0), at its threshold (the constraint binds), in order.
    EXPECT_NEAR(p.second, 1 - p.first * p.first, 2e-3) << p.search;
    EXPECT_NEAR(p.x[1], 0.0, 0.05) << p.search;
    EXPECT_GE(p.second, p.epsilon - 1e-6) << p.search;
    EXPECT_NEAR(p.second, p.epsilon, 5e-3) << p.search;
    EXPECT_GT(p.second, r.optima[i - 1].second) << p.search;
  }
  // The front spans the range: the levels' f1 fall from near 1 toward 0.
  EXPECT_GT(r.optima[1].first, 0.8);
  EXPECT_LT(r.optima[4].first, 0.6);
  // NonDominated keeps exactly the non-dominated pairs, sorted by the first.
  const std::vector<size_t> nd =
      NonDominated({{0.5, 0.5}, {0.2, 0.9}, {0.4, 0.4}, {0.9, 0.1}, {0.5, 0.5}});
  EXPECT_EQ(nd, (std::vector<size_t>{1, 0, 3}));
}

TEST(SensitivityTest, MorrisOnALinearFunctionGivesItsSlopes) {
  // f = 3 x + 0.5 y + 0 z: every elementary effect of x is 3 * step, and so on.
  const std::vector<double> lower = {0, 0, 0}, upper = {1, 2, 1};
  MorrisOptions o;
  o.trajectories = 5;
  o.seed = 9;
  const auto rows = MorrisEffects(
      [](const std::vector<double>& x) -> std::optional<double> { return 3 * x[0] + 0.5 * x[1]; },
      {0.5, 1.0, 0.5}, lower, upper, {"x", "y", "z"}, o);
  ASSERT_EQ(rows.size(), 3u);
  // Box +-10% of the range: widths 0.2, 0.4, 0.2; step = 2/3 of it.
  EXPECT_NEAR(rows[0].step, 0.2 * 2 / 3.0, 1e-12);
  EXPECT_NEAR(rows[0].mu_star, 3 * rows[0].step, 1e-12);
  EXPECT_NEAR(rows[0].mu, 3 * rows[0].step, 1e-12);
  EXPECT_NEAR(rows[1].mu_star, 0.5 * rows[1].step, 1e-12);
  EXPECT_NEAR(rows[2].mu_star, 0, 1e-12);
  EXPECT_NEAR(rows[0].sigma, 0, 1e-12);
  EXPECT_EQ(rows[0].effects, 5);
}

TEST(SensitivityTest, InteractionsShowInSigma) {
  MorrisOptions o;
  o.trajectories = 8;
  const auto rows = MorrisEffects(
      [](const std::vector<double>& x) -> std::optional<double> { return x[0] * x[1]; }, {0.5, 0.5},
      {0, 0}, {1, 1}, {"x", "y"}, o);
  EXPECT_GT(rows[0].sigma, 0);
  EXPECT_GT(rows[0].mu, 0);
}

TEST(DesignOverlayTest, RecentresEachKindOnTheDesignValue) {
  using perch::v1::Distribution;
  Distribution ln;
  ln.set_parameter("foam.normal_damping");
  ln.set_kind(Distribution::LOG_NORMAL);
  ln.set_median(2.1);
  ln.set_log_sd(0.15);
  Distribution r = RecentreDistribution(ln, 4.2, 0, 1000);
  EXPECT_EQ(r.median(), 4.2);
  EXPECT_EQ(r.log_sd(), 0.15);
  r = RecentreDistribution(ln, 0, 0, 1000);  // switched off: keeps its stream, ~0
  EXPECT_EQ(r.kind(), Distribution::UNIFORM);
  EXPECT_EQ(r.lower(), 0);
  EXPECT_LE(r.upper(), 1e-12);
  Distribution tn;
  tn.set_kind(Distribution::TRUNCATED_NORMAL);
  tn.set_mean(27);
  tn.set_sd(3);
  tn.set_lower(18);
  tn.set_upper(40);
  r = RecentreDistribution(tn, 10, 0, 1e4);
  EXPECT_EQ(r.mean(), 10);
  EXPECT_EQ(r.lower(), 1);
  EXPECT_EQ(r.upper(), 23);
  Distribution u;
  u.set_kind(Distribution::UNIFORM);
  u.set_lower(2e-4);
  u.set_upper(3e-4);
  r = RecentreDistribution(u, 4e-4, 1e-7, 1);
  EXPECT_NEAR(r.lower(), 3.5e-4, 1e-15);
  EXPECT_NEAR(r.upper(), 4.5e-4, 1e-15);
}

TEST(DesignOverlayTest, DesignYamlReadsBackAsTheSameDoubles) {
  Design d;
  d.values = {{"foam.normal_damping", 4.1828208705595848}, {"rebound.stiffness", 1.0 / 3}};
  d.gripper = "microspine";
  const YAML::Node node = YAML::Load(DesignYaml(d, {"a comment"}));
  EXPECT_EQ(node["foam"]["normal_damping"].as<double>(), 4.1828208705595848);
  EXPECT_EQ(node["rebound"]["stiffness"].as<double>(), 1.0 / 3);
  EXPECT_EQ(node["gripper"]["preset"].as<std::string>(), "microspine");
}

TEST(DesignOverlayTest, ReCentresWhatTheOverlaySetsOrAPresetChanges) {
  auto sweep =
      cli::LoadSweep(std::string(PERCH_SOURCE_DIR) + "/client/examples/vertical-wall.yaml");
  ASSERT_TRUE(sweep.ok()) << sweep.status().message();
  auto find = [](const perch::v1::SweepSpec& s, const std::string& p) {
    for (const auto& d : s.uncertainty()) {
      if (d.parameter() == p) return d;
    }
    return perch::v1::Distribution();
  };
  auto out = ApplyModelOverlay(
      *sweep, YAML::Load("foam: {normal_damping: 4.2}\ngripper: {preset: microspine}"), "o.yaml");
  ASSERT_TRUE(out.ok()) << out.status().message();
  const auto& m = out->configurations(0).resolved_model();
  EXPECT_EQ(m.foam().normal_damping(), 4.2);
  EXPECT_EQ(find(*out, "foam.normal_damping").median(), 4.2);
  // The preset's stroke, not the base's, is the centre of the stroke's uncertainty.
  EXPECT_NE(m.gripper().truss().stroke(),
            sweep->configurations(0).resolved_model().gripper().truss().stroke());
  EXPECT_EQ(find(*out, "gripper.truss.stroke").mean(), m.gripper().truss().stroke());
  EXPECT_EQ(find(*out, "gripper.truss.stroke").sd(), find(*sweep, "gripper.truss.stroke").sd());
  // Untouched entries stay as they were.
  EXPECT_EQ(find(*out, "wall.normal_damping").mean(), find(*sweep, "wall.normal_damping").mean());
  // A bad overlay names its file and line.
  auto bad = ApplyModelOverlay(*sweep, YAML::Load("foam:\n  normal_dampign: 1"), "o.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("o.yaml:2:"), std::string::npos) << bad.status().message();
}

}  // namespace
}  // namespace perch::optimize
