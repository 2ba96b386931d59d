#include "common/config/yaml_proto.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "client/cli/model_loading.h"
#include "worker/model/paper_parameters.h"

namespace perch::config {
namespace {

using perch::v1::Model;

Status Merge(const std::string& yaml, Model* model) {
  return MergeYaml(YAML::Load(yaml), model, "model.yaml", cli::ModelMergeOptions());
}

TEST(YamlProtoTest, OverlayChangesOnlyGivenKeys) {
  Model m = model::PaperModel();
  ASSERT_TRUE(Merge("foam:\n  normal_damping: 4.2\n", &m).ok());
  EXPECT_DOUBLE_EQ(m.foam().normal_damping(), 4.2);
  EXPECT_DOUBLE_EQ(m.foam().stiffness(), model::PaperModel().foam().stiffness());
  EXPECT_DOUBLE_EQ(m.body().mass(), 0.12);
}

TEST(YamlProtoTest, UnknownKeyNamesFileLineAndSuggestsFix) {
  Model m = model::PaperModel();
  const Status st = Merge("foam:\n  stifness: 90\n", &m);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("model.yaml:2:3"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("unknown key 'stifness' in 'foam'"), std::string::npos)
      << st.message();
  EXPECT_NE(st.message().find("did you mean 'stiffness'"), std::string::npos) << st.message();
  EXPECT_DOUBLE_EQ(m.foam().stiffness(), 85.0);  // nothing half-applied for that key
}

TEST(YamlProtoTest, ReportsAllOfAFilesErrorsAtOnce) {
  Model m = model::PaperModel();
  const Status st = Merge(
      "foam:\n  stifness: 90\n  normal_damping: fast\nbody:\n  mass: -1\n  inertia: 2e-4\n"
      "effects:\n  pad_slip: {enabled: maybe}\n",
      &m);
  ASSERT_FALSE(st.ok());
  const std::string& text = st.message();
  const size_t a = text.find("model.yaml:2:3: unknown key 'stifness'");
  const size_t b =
      text.find("model.yaml:3:19: foam.normal_damping = 'fast' is not a finite number");
  const size_t c = text.find("model.yaml:5:9: body.mass = -1 is outside its physical range");
  const size_t d =
      text.find("model.yaml:8:23: effects.pad_slip.enabled = 'maybe' is not true or false");
  ASSERT_NE(a, std::string::npos) << text;
  ASSERT_NE(b, std::string::npos) << text;
  ASSERT_NE(c, std::string::npos) << text;
  ASSERT_NE(d, std::string::npos) << text;
  EXPECT_TRUE(a < b && b < c && c < d) << text;  // in file order, one line each
  EXPECT_NE(text.find("\n(4 errors)"), std::string::npos) << text;
  EXPECT_DOUBLE_EQ(m.body().inertia(), 2e-4);  // the good keys around them were still read
}

TEST(YamlProtoTest, OutOfRangeNamesPathRangeAndUnit) {
  Model m = model::PaperModel();
  const Status st = Merge("body:\n  mass: -0.1\n", &m);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("model.yaml:2:9: body.mass = -0.1 is outside its physical range"),
            std::string::npos)
      << st.message();
  EXPECT_NE(st.message().find("kg"), std::string::npos) << st.message();
}

TEST(YamlProtoTest, RejectsNonFiniteAndNonNumbers) {
  for (const char* bad : {"nan", ".nan", "inf", "-.inf", "fast", "1.0x"}) {
    Model m = model::PaperModel();
    const Status st = Merge(std::string("wall:\n  stiffness: ") + bad + "\n", &m);
    ASSERT_FALSE(st.ok()) << bad;
    EXPECT_NE(st.message().find("wall.stiffness"), std::string::npos) << st.message();
    EXPECT_NE(st.message().find("not a finite number"), std::string::npos) << st.message();
  }
}

TEST(YamlProtoTest, WrongShapeIsReported) {
  Model m = model::PaperModel();
  EXPECT_NE(Merge("foam: 3\n", &m).message().find("must be a mapping"), std::string::npos);
  EXPECT_NE(Merge("foam:\n  stiffness: [1, 2]\n", &m).message().find("single value"),
            std::string::npos);
  EXPECT_NE(Merge("foam:\n  enabled: maybe\n", &m).message().find("not true or false"),
            std::string::npos);
}

TEST(YamlProtoTest, EnumsAcceptLowercaseNamesAndListChoices) {
  Model m = model::PaperModel();
  ASSERT_TRUE(Merge("solver:\n  method: bdf\n", &m).ok());
  EXPECT_EQ(m.solver().method(), perch::v1::Solver::BDF);
  const Status st = Merge("solver:\n  method: rk4\n", &m);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("adams, bdf, erk_dp"), std::string::npos) << st.message();
}

TEST(YamlProtoTest, PresetThenOverrides) {
  Model m = model::PaperModel();
  ASSERT_TRUE(Merge("gripper:\n  preset: microspine\n  truss:\n    truss_angle: 40\n", &m).ok());
  EXPECT_EQ(m.gripper().preset(), "microspine");
  EXPECT_DOUBLE_EQ(m.gripper().truss().truss_angle(), 40.0);  // override wins
  EXPECT_EQ(m.gripper().limit_surface().shape(), perch::v1::LimitSurface::POLYGON);
  const Status bad = Merge("gripper:\n  preset: velcro\n", &m);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("dry-adhesive, microspine"), std::string::npos) << bad.message();
}

TEST(YamlProtoTest, OverrideUsesSameChecks) {
  Model m = model::PaperModel();
  ASSERT_TRUE(ApplyOverride("foam.normal_damping=4.2", &m).ok());
  EXPECT_DOUBLE_EQ(m.foam().normal_damping(), 4.2);
  const Status st = ApplyOverride("rebound.stiffness=-5", &m);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("--set rebound.stiffness=-5"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("outside its physical range"), std::string::npos);
  EXPECT_FALSE(ApplyOverride("foam.normal_damping", &m).ok());
  EXPECT_NE(ApplyOverride("fome.normal_damping=1", &m).message().find("did you mean 'foam'"),
            std::string::npos);
  EXPECT_DOUBLE_EQ(m.rebound().stiffness(), 150.0);  // the failed override changed nothing
}

TEST(YamlProtoTest, FileErrorsNameThePath) {
  Model m;
  const Status missing = MergeYamlFile("/nonexistent/model.yaml", &m);
  EXPECT_EQ(missing.code(), Status::Code::kNotFound);
  EXPECT_NE(missing.message().find("/nonexistent/model.yaml"), std::string::npos);

  const std::string path = testing::TempDir() + "/broken.yaml";
  std::ofstream(path) << "foam:\n  stiffness: [1,\n";
  const Status broken = MergeYamlFile(path, &m);
  ASSERT_FALSE(broken.ok());
  EXPECT_NE(broken.message().find(path + ":"), std::string::npos) << broken.message();
  EXPECT_NE(broken.message().find("not valid YAML"), std::string::npos);
}

TEST(YamlProtoTest, ValidateRangesCatchesProgrammaticValues) {
  Model m = model::PaperModel();
  EXPECT_TRUE(ValidateRanges(m).ok());
  m.mutable_wall()->set_stiffness(std::nan(""));
  EXPECT_NE(ValidateRanges(m).message().find("wall.stiffness is not a finite number"),
            std::string::npos);
  m = model::PaperModel();
  m.mutable_gripper()->mutable_truss()->set_truss_angle(95);
  EXPECT_NE(ValidateRanges(m).message().find("gripper.truss.truss_angle"), std::string::npos);
}

TEST(YamlProtoTest, ResolveDoublePath) {
  auto p = ResolveDoublePath(Model::descriptor(), "wall.normal_damping");
  ASSERT_TRUE(p.ok()) << p.status().message();
  Model m = model::PaperModel();
  EXPECT_DOUBLE_EQ(GetDouble(m, *p), m.wall().normal_damping());
  SetDouble(&m, *p, 12.5);
  EXPECT_DOUBLE_EQ(m.wall().normal_damping(), 12.5);
  EXPECT_FALSE(ResolveDoublePath(Model::descriptor(), "wall").ok());
  EXPECT_FALSE(ResolveDoublePath(Model::descriptor(), "foam.enabled").ok());
  const auto bad = ResolveDoublePath(Model::descriptor(), "wall.dampin");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("valid keys"), std::string::npos);
}

TEST(YamlProtoTest, ToYamlRoundTrips) {
  const Model original = model::PaperModel();
  Model copy;
  ASSERT_TRUE(
      MergeYaml(YAML::Load(ToYaml(original)), &copy, "dump", cli::ModelMergeOptions()).ok());
  EXPECT_EQ(copy.SerializeAsString(), original.SerializeAsString());
}

}  // namespace
}  // namespace perch::config
