#include "client/sweep/sweep_loader.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <string>

namespace perch::cli {
namespace {

std::string Write(const std::string& name, const std::string& text) {
  const std::string path = testing::TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

const char* kGood =
    "name: t\n"
    "seed: 3\n"
    "samples_per_cell: 4\n"
    "configurations: [vertical, inverted]\n"
    "normal_velocity: {min: 0.5, max: 2.0, count: 4}\n"
    "tangential_velocity: {values: [0, 0.3]}\n"
    "uncertainty:\n"
    "  - {parameter: wall.normal_damping, kind: normal, mean: 27, sd: 3}\n";

TEST(SweepLoaderTest, ResolvesConfigurationsIntoCompleteModels) {
  auto spec = LoadSweep(Write("good.yaml", kGood), {"foam.normal_damping=3.0"});
  ASSERT_TRUE(spec.ok()) << spec.status().message();
  ASSERT_EQ(spec->configurations_size(), 2);
  EXPECT_EQ(spec->configurations(1).name(), "inverted");
  EXPECT_DOUBLE_EQ(spec->configurations(0).resolved_model().foam().normal_damping(), 3.0);
  EXPECT_DOUBLE_EQ(spec->configurations(1).resolved_model().body().mass(), 0.12);
}

TEST(SweepLoaderTest, TextLoadsAsTheFileDoesAndNamesItsSourceInErrors) {
  const std::string path = Write("text.yaml", kGood);
  auto from_file = LoadSweep(path);
  auto from_text = LoadSweepText(kGood, "<string>", testing::TempDir());
  ASSERT_TRUE(from_file.ok() && from_text.ok()) << from_text.status().message();
  EXPECT_EQ(from_file->SerializeAsString(), from_text->SerializeAsString());
  // `extends` is relative to the base directory given.
  auto extended = LoadSweepText("extends: text.yaml\nname: ext\n", "<string>", testing::TempDir());
  ASSERT_TRUE(extended.ok()) << extended.status().message();
  EXPECT_EQ(extended->name(), "ext");
  EXPECT_EQ(extended->configurations_size(), 2);
  auto bad = LoadSweepText("name: t\nsamples_per_cell: 4\nno_such_key: 1\n", "<string>", ".");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message().rfind("<string>:3", 0), 0u) << bad.status().message();
  auto syntax = LoadSweepText("name: [\n", "<dict>", ".");
  ASSERT_FALSE(syntax.ok());
  EXPECT_NE(syntax.status().message().find("<dict>:"), std::string::npos);
  EXPECT_NE(syntax.status().message().find("not valid YAML"), std::string::npos);
}

TEST(SweepLoaderTest, ErrorsNameFileLineAndFix) {
  struct Case {
    const char* yaml;
    const char* expect;
  } cases[] = {
      {"samples_per_cell: 4\nnormal_velocity: {min: 1, max: 2, count: 2}\nseeed: 3\n",
       ":3:1: unknown key 'seeed'; did you mean 'seed'?"},
      {"samples_per_cell: 4\nnormal_velocity: {min: 1, max: 2, count: 2}\n"
       "uncertainty:\n  - {parameter: wall.normal_damping, kind: normal, mean: 27}\n",
       ":4:5: uncertainty[0]: a normal distribution needs mean and sd"},
      {"samples_per_cell: 4\nnormal_velocity: {min: 1, max: 2, count: 2}\n"
       "uncertainty:\n  - {parameter: wall.dampin, kind: normal, mean: 27, sd: 1}\n",
       ":4:17: uncertainty[0].parameter: unknown parameter 'wall.dampin'"},
      {"samples_per_cell: 4\nnormal_velocity: {min: 1, max: 2, count: 2}\n"
       "configurations: [vertical, ceiling-ish]\n",
       ":3:28: configurations[1]: unknown configuration 'ceiling-ish'"},
      {"samples_per_cell: 4\nnormal_velocity: {min: 1, max: 2, count: 2}\neffects: [pad_slp]\n",
       ":3:11: effects[0]: unknown effect 'pad_slp' (known: pad_slip"},
      {"samples_per_cell: 4\nnormal_velocity: {min: 1, max: 2, count: 2}\n"
       "set: [rebound.stiffness=-1]\n",
       ":3:7: --set rebound.stiffness=-1: rebound.stiffness = -1 is outside its physical range"},
      {"samples_per_cell: 0\nnormal_velocity: {min: 1, max: 2, count: 2}\n",
       ":1:19: samples_per_cell = 0 is outside its physical range [1, 1e+07]"},
      {"samples_per_cell: 4\nnormal_velocity: {min: 1, max: 2, count: 2}\nmodel_file: nope.yaml\n",
       "nope.yaml: cannot open file"},
      {"samples_per_cell: 4\nnormal_velocity: {min: 1, max: 2, count: [2]}\n",
       ":2:42: normal_velocity.count must be a single value"},
  };
  int i = 0;
  for (const auto& c : cases) {
    const std::string path = Write("bad" + std::to_string(i++) + ".yaml", c.yaml);
    auto spec = LoadSweep(path);
    ASSERT_FALSE(spec.ok()) << c.yaml;
    EXPECT_NE(spec.status().message().find(c.expect), std::string::npos)
        << "got: " << spec.status().message() << "\nwant: " << c.expect;
    EXPECT_EQ(spec.status().message().rfind(path, 0), 0u) << spec.status().message();
  }
}

TEST(SweepLoaderTest, ModelFileIsRelativeToTheSweepAndExtendsInherits) {
  Write("gear.yaml", "rebound:\n  stiffness: 60\n");
  Write("base.yaml", std::string(kGood) + "model_file: gear.yaml\n");
  const std::string child = Write("child.yaml",
                                  "extends: base.yaml\nname: child\nset: [foam.enabled=false]\n"
                                  "configurations: [vertical]\n");
  auto spec = LoadSweep(child);
  ASSERT_TRUE(spec.ok()) << spec.status().message();
  EXPECT_EQ(spec->name(), "child");
  EXPECT_EQ(spec->samples_per_cell(), 4);     // inherited
  ASSERT_EQ(spec->configurations_size(), 1);  // lists given in the child replace the base's
  const auto& m = spec->configurations(0).resolved_model();
  EXPECT_DOUBLE_EQ(m.rebound().stiffness(), 60);  // the base's model file
  EXPECT_FALSE(m.foam().enabled());               // the child's override
  EXPECT_EQ(spec->uncertainty_size(), 1);
}

TEST(SweepLoaderTest, ReportsAllErrorsOfTheFileTogether) {
  // Mistakes in different keys (caught while reading) and in the model overrides of two
  // configurations (caught while resolving) are each reported in one go.
  auto typos = LoadSweep(Write("typos.yaml",
                               "samples_per_cell: 4\nnormal_velocity: {min: 1, max: 2, count: 2}\n"
                               "seeed: 3\nscatter: {pitch: -1}\n"));
  ASSERT_FALSE(typos.ok());
  EXPECT_NE(typos.status().message().find(":3:1: unknown key 'seeed'"), std::string::npos)
      << typos.status().message();
  EXPECT_NE(typos.status().message().find(":4:18: scatter.pitch = -1 is outside"),
            std::string::npos)
      << typos.status().message();
  auto sets = LoadSweep(Write("sets.yaml",
                              "samples_per_cell: 4\nnormal_velocity: {min: 1, max: 2, count: 2}\n"
                              "configurations:\n  - {name: vertical, set: [foam.stifness=1]}\n"
                              "  - {name: inverted, set: [wall.stiffness=-5]}\n"));
  ASSERT_FALSE(sets.ok());
  const std::string& text = sets.status().message();
  EXPECT_NE(text.find(":4:28: --set foam.stifness=1"), std::string::npos) << text;
  EXPECT_NE(text.find(":5:28: --set wall.stiffness=-5"), std::string::npos) << text;
  EXPECT_NE(text.find("(2 errors)"), std::string::npos) << text;
}

TEST(SweepLoaderTest, ExtendsReplacesAWholeAxis) {
  // The base sweeps v_n as a range; the child asks for one value (a list): the child's
  // axis replaces the base's instead of being merged into it.
  Write("range-base.yaml", kGood);
  auto spec = LoadSweep(Write("one-value.yaml",
                              "extends: range-base.yaml\nnormal_velocity: {values: [1.4]}\n"
                              "tangential_velocity: {min: 0, max: 0.6, count: 3}\n"));
  ASSERT_TRUE(spec.ok()) << spec.status().message();
  EXPECT_FALSE(spec->normal_velocity().has_min());
  EXPECT_EQ(spec->normal_velocity().count(), 0);
  ASSERT_EQ(spec->normal_velocity().values_size(), 1);
  EXPECT_DOUBLE_EQ(spec->normal_velocity().values(0), 1.4);
  EXPECT_EQ(spec->tangential_velocity().values_size(), 0);  // list -> range works too
  EXPECT_EQ(spec->tangential_velocity().count(), 3);
  EXPECT_EQ(spec->samples_per_cell(), 4);  // everything else still inherited
  // Other messages still merge key by key: the child changes one scatter value only.
  Write("scatter-base.yaml", std::string(kGood) + "scatter: {normal_velocity: 0.05, pitch: 2}\n");
  auto merged =
      LoadSweep(Write("scatter.yaml", "extends: scatter-base.yaml\nscatter: {pitch: 3}\n"));
  ASSERT_TRUE(merged.ok()) << merged.status().message();
  EXPECT_DOUBLE_EQ(merged->scatter().normal_velocity(), 0.05);
  EXPECT_DOUBLE_EQ(merged->scatter().pitch(), 3);
}

TEST(SweepLoaderTest, ErrorsNameTheFileThatSetTheKey) {
  // A rule broken by what the base file set is reported at the base file's line, not at
  // the child's.
  const std::string base = Write(
      "bad-base.yaml",
      "samples_per_cell: 4\nnormal_velocity: {min: 1, max: 2, count: 2}\n"
      "uncertainty:\n  - {parameter: foam.normal_damping, kind: uniform, lower: 3, upper: 1}\n");
  auto spec = LoadSweep(Write("bad-child.yaml", "extends: bad-base.yaml\nname: child\n"));
  ASSERT_FALSE(spec.ok());
  EXPECT_NE(spec.status().message().find(
                base + ":4:5: uncertainty[0]: a uniform distribution needs lower < upper"),
            std::string::npos)
      << spec.status().message();
  // A base's model_file is relative to the base, wherever the child is.
  std::system(("mkdir -p " + testing::TempDir() + "/designs").c_str());
  Write("designs/gear.yaml", "rebound:\n  stiffness: 61\n");
  Write("designs/base.yaml", std::string(kGood) + "model_file: gear.yaml\n");
  auto child = LoadSweep(Write("elsewhere.yaml", "extends: designs/base.yaml\n"));
  ASSERT_TRUE(child.ok()) << child.status().message();
  EXPECT_DOUBLE_EQ(child->configurations(0).resolved_model().rebound().stiffness(), 61);
}

TEST(SweepLoaderTest, ShippedExamplesLoad) {
  for (const char* name :
       {"vertical-wall", "fig9-configurations", "fig11-2x-normal-damping",
        "fig11-4x-tangential-damping", "fig11-soft-rebound-no-foam-damping", "microspine-trial"}) {
    auto spec = LoadSweep(std::string(PERCH_SOURCE_DIR) + "/client/examples/" + name + ".yaml");
    EXPECT_TRUE(spec.ok()) << name << ": " << spec.status().message();
  }
}

}  // namespace
}  // namespace perch::cli
