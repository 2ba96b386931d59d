#include "client/calibration/traces.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>

namespace perch::calibration {
namespace {

constexpr double kPi = 3.14159265358979323846;

double Amplitude(double f_hz, double cutoff) {
  const double dt = 1e-3;
  std::vector<double> x(4000);
  for (size_t i = 0; i < x.size(); ++i) x[i] = std::sin(2 * kPi * f_hz * i * dt);
  ZeroPhaseLowPass(cutoff, dt, &x);
  // Amplitude from the mean square over whole cycles (the samples miss the crests).
  double sq = 0;
  for (size_t i = 1000; i < 3000; ++i) sq += x[i] * x[i];
  return std::sqrt(2 * sq / 2000);
}

TEST(TracesTest, ZeroPhaseButterworthGainIsMinus6dBAtTheCutoff) {
  // Forward-backward squares a 2nd-order Butterworth's magnitude: |H|^2 = 1/(1 + (f/fc)^4).
  EXPECT_NEAR(Amplitude(10, 100), 1 / (1 + std::pow(0.1, 4)), 0.01);
  EXPECT_NEAR(Amplitude(100, 100), 0.5, 0.02);
  EXPECT_LT(Amplitude(300, 100), 0.02);
}

TEST(TracesTest, FilterHasNoPhaseLag) {
  // A symmetric pulse stays centred where it was.
  const double dt = 1e-3;
  std::vector<double> x(400, 0.0);
  for (int i = -10; i <= 10; ++i) x[static_cast<size_t>(200 + i)] = 1.0 - std::abs(i) / 10.0;
  ZeroPhaseLowPass(100, dt, &x);
  const auto peak = std::max_element(x.begin(), x.end()) - x.begin();
  EXPECT_EQ(peak, 200);
  EXPECT_NEAR(x[190], x[210], 1e-9);
}

TEST(TracesTest, WriteReadRoundTripAndErrorsNameTheLine) {
  ForceTrace t;
  t.dt = 1e-3;
  t.normal = {0, 1.5, 2.25};
  t.shear = {0, -0.5, 0.125};
  const std::string path = testing::TempDir() + "/trace.csv";
  ASSERT_TRUE(WriteTrace(path, t).ok());
  auto back = ReadTrace(path);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_NEAR(back->dt, 1e-3, 1e-12);
  EXPECT_EQ(back->normal, t.normal);
  EXPECT_EQ(back->shear, t.shear);
  std::ofstream(path) << "time_s,normal_force_n,shear_force_n\n0,1,2\n0.001,x,2\n";
  auto bad = ReadTrace(path);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find(":3:"), std::string::npos) << bad.status().message();
  std::ofstream(path) << "time_s,normal_force_n,shear_force_n\n0,1,2\n0.001,1,2\n0.005,1,2\n";
  bad = ReadTrace(path);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("evenly spaced"), std::string::npos);
}

TEST(TracesTest, CompareAlignsAtTouchdownAndSplitsPhases) {
  // The same pulse shifted by 5 samples: aligned, the residual is zero.
  ForceTrace sim, meas;
  for (int i = 0; i < 100; ++i) {
    const double f = i >= 10 && i < 60 ? std::sin(kPi * (i - 10) / 50.0) * 5 - (i > 50 ? 3 : 0) : 0;
    sim.normal.push_back(f);
    sim.shear.push_back(0);
    sim.phase.push_back(i < 10   ? model::Phase::kApproach
                        : i < 20 ? model::Phase::kEngaging
                                 : model::Phase::kLatched);
  }
  meas.normal.assign(5, 0.0);
  meas.normal.insert(meas.normal.end(), sim.normal.begin(), sim.normal.end());
  meas.shear.assign(meas.normal.size(), 0.0);
  PhaseResidual r = CompareTraces(meas, sim);
  ASSERT_TRUE(r.aligned);
  EXPECT_NEAR(r.TotalRms(), 0, 1e-12);
  EXPECT_GT(r.samples[0], 0);
  EXPECT_GT(r.samples[1], 0);
  EXPECT_GT(r.samples[2], 0);
  // An offset of 1 N in the measurement after touchdown shows as 1 N in the rebound.
  for (size_t i = 16; i < meas.normal.size(); ++i) meas.normal[i] += 1;
  r = CompareTraces(meas, sim);
  EXPECT_NEAR(r.Rms(2), 1.0, 1e-9);
}

}  // namespace
}  // namespace perch::calibration
