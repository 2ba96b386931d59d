#include "worker/runner/sweep.h"

#include <gtest/gtest.h>

#include "worker/model/paper_parameters.h"

namespace perch::runner {
namespace {

perch::v1::SweepSpec Minimal() {
  perch::v1::SweepSpec s;
  s.set_samples_per_cell(3);
  s.mutable_normal_velocity()->set_min(0.5);
  s.mutable_normal_velocity()->set_max(2.0);
  s.mutable_normal_velocity()->set_count(4);
  return s;
}

std::string IssuePath(const perch::v1::SweepSpec& s, bool resolved = false) {
  auto issue = CheckSweep(s, resolved);
  return issue ? issue->path + ": " + issue->message : "";
}

TEST(SweepTest, AxisValues) {
  perch::v1::Axis a;
  EXPECT_EQ(AxisValues(a, 7.0), std::vector<double>{7.0});
  a.set_min(0);
  a.set_max(1);
  a.set_count(5);
  EXPECT_EQ(AxisValues(a, 0), (std::vector<double>{0, 0.25, 0.5, 0.75, 1}));
  perch::v1::Axis list;
  list.add_values(1.5);
  list.add_values(0.5);
  EXPECT_EQ(AxisValues(list, 0), (std::vector<double>{1.5, 0.5}));
}

TEST(SweepTest, RejectsBadAxesConfigurationsAndDistributions) {
  EXPECT_EQ(IssuePath(Minimal()), "");
  auto s = Minimal();
  s.set_samples_per_cell(0);
  EXPECT_EQ(IssuePath(s).rfind("samples_per_cell", 0), 0u);
  s = Minimal();
  s.clear_normal_velocity();  // any subset of axes: v_n defaults to 1.4 m/s
  EXPECT_EQ(IssuePath(s), "");
  s = Minimal();
  s.mutable_normal_velocity()->set_min(-1);
  EXPECT_NE(IssuePath(s).find("outside (0, 50] m/s"), std::string::npos);
  s = Minimal();
  s.mutable_normal_velocity()->add_values(1);
  EXPECT_NE(IssuePath(s).find("not both"), std::string::npos);
  s = Minimal();
  s.add_configurations()->set_name("wall-ish");
  EXPECT_NE(IssuePath(s).find("unknown configuration 'wall-ish'"), std::string::npos);
  s = Minimal();
  s.add_configurations()->set_name("vertical");
  s.mutable_surface_angle()->add_values(45);
  EXPECT_EQ(IssuePath(s).rfind("surface_angle: configuration 'vertical' fixes", 0), 0u);
  s = Minimal();
  auto* d = s.add_uncertainty();
  d->set_parameter("foam.stiffness");
  d->set_kind(perch::v1::Distribution::UNIFORM);
  d->set_lower(-5);
  d->set_upper(10);
  EXPECT_NE(IssuePath(s).find("uncertainty[0]: lower and upper must lie in foam.stiffness's "
                              "physical range [0, 100000] N/m"),
            std::string::npos);
  d->set_parameter("foam.stiffnes");
  EXPECT_EQ(IssuePath(s).rfind("uncertainty[0].parameter", 0), 0u);
  d->set_parameter("foam.stiffness");
  d->set_kind(perch::v1::Distribution::LOG_NORMAL);
  EXPECT_NE(IssuePath(s).find("needs median and log_sd"), std::string::npos);
}

TEST(SweepTest, LayoutOrdersCellsByConfigurationThenGrid) {
  auto s = Minimal();
  s.mutable_tangential_velocity()->add_values(0);
  s.mutable_tangential_velocity()->add_values(0.5);
  for (const char* name : {"vertical", "inverted"}) {
    auto* c = s.add_configurations();
    c->set_name(name);
    *c->mutable_resolved_model() = model::PaperModel();
  }
  auto layout = SweepLayout::Build(s);
  ASSERT_TRUE(layout.ok()) << layout.status().message();
  ASSERT_EQ(layout->num_cells(), 16u);
  ASSERT_EQ(layout->panels().size(), 2u);
  EXPECT_EQ(layout->panels()[1].name, "inverted");
  EXPECT_EQ(layout->panels()[1].surface_angle, 180);
  EXPECT_EQ(layout->panels()[1].first_cell, 8u);
  const CellInfo& c = layout->cell(13);  // inverted, v_t row 1, v_n column 1
  EXPECT_EQ(c.configuration, 1u);
  EXPECT_EQ(c.vt_index, 1u);
  EXPECT_EQ(c.vn_index, 1u);
  EXPECT_DOUBLE_EQ(c.normal_velocity, 1.0);
  EXPECT_DOUBLE_EQ(c.tangential_velocity, 0.5);
  EXPECT_EQ(layout->total_trajectories(), 48u);
}

TEST(SweepTest, ResolvedSweepNeedsCompilableModels) {
  auto s = Minimal();
  auto* c = s.add_configurations();
  c->set_name("vertical");
  EXPECT_NE(IssuePath(s, true).find("not resolved"), std::string::npos);
  *c->mutable_resolved_model() = model::PaperModel();
  c->mutable_resolved_model()->mutable_gripper()->mutable_truss()->set_truss_angle(80);
  c->mutable_resolved_model()->mutable_gripper()->mutable_truss()->set_joint_friction(1);
  EXPECT_NE(IssuePath(s, true).find("jams at any approach"), std::string::npos);
}

}  // namespace
}  // namespace perch::runner
