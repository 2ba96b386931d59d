// perch synth's trials: reproducible, the hidden effect shows, input errors are precise.
#include "client/calibration/synth.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "client/calibration/design.h"
#include "client/trials/trials.h"

namespace perch::calibration {
namespace {

std::string Slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string Design(const std::string& body) {
  const std::string path = testing::TempDir() + "/design.yaml";
  std::ofstream(path) << body;
  return path;
}

const char* kSmall = R"(name: small
trials_per_condition: 10
scatter: {normal_velocity: 0.05, tangential_velocity: 0.05, pitch: 2}
lapse: 0.1
configurations:
  - name: vertical
    normal_velocity: {values: [1.2, 1.6]}
    tangential_velocity: {values: [0.0, 0.8]}
)";

TEST(SynthTest, ShippedDesignHas72ConditionsOf20Trials) {
  auto d = LoadDesign(std::string(PERCH_SOURCE_DIR) + "/client/examples/calibration-design.yaml");
  ASSERT_TRUE(d.ok()) << d.status().message();
  EXPECT_EQ(d->conditions.size(), 72u);
  EXPECT_EQ(d->design.trials_per_condition(), 20);
  EXPECT_EQ(d->resolved.configurations_size(), 3);
}

TEST(SynthTest, SameSeedSameFileOtherSeedOtherTrials) {
  auto d = LoadDesign(Design(kSmall));
  ASSERT_TRUE(d.ok()) << d.status().message();
  SynthOptions o;
  o.seed = 7;
  const std::string a = testing::TempDir() + "/a.csv", b = testing::TempDir() + "/b.csv",
                    c = testing::TempDir() + "/c.csv";
  ASSERT_TRUE(Synthesize(*d, o, a).ok());
  ASSERT_TRUE(Synthesize(*d, o, b).ok());
  o.seed = 8;
  ASSERT_TRUE(Synthesize(*d, o, c).ok());
  EXPECT_EQ(Slurp(a), Slurp(b));
  EXPECT_NE(Slurp(a), Slurp(c));
  // The file reads back as trials, all 40 of them.
  auto trials = trials::ReadTrials(a);
  ASSERT_TRUE(trials.ok()) << trials.status().message();
  EXPECT_EQ(trials->size(), 40u);
}

TEST(SynthTest, HiddenPadSlipTurnsTangentialSuccessesIntoSlips) {
  auto d = LoadDesign(Design(kSmall));
  ASSERT_TRUE(d.ok());
  SynthOptions o;
  o.seed = 3;
  auto clean = Synthesize(*d, o, testing::TempDir() + "/clean.csv");
  o.effects = {"pad_slip.max_travel=0.003"};
  auto slip = Synthesize(*d, o, testing::TempDir() + "/slip.csv");
  ASSERT_TRUE(clean.ok() && slip.ok());
  EXPECT_EQ(clean->by_class[4], 0u);
  EXPECT_GE(slip->by_class[4], 5u);  // v_t = 0.8 conditions slip
  EXPECT_LT(slip->by_class[0], clean->by_class[0]);
}

TEST(SynthTest, LapsesAreUnknownFailuresAtTheDesignRate) {
  auto d =
      LoadDesign(Design(std::string(kSmall).replace(std::string(kSmall).find("10\n"), 3, "500\n")));
  ASSERT_TRUE(d.ok()) << d.status().message();
  SynthOptions o;
  auto s = Synthesize(*d, o, testing::TempDir() + "/lapse.csv");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->trials, 2000);
  EXPECT_NEAR(s->by_class[kUnknownClass] / 2000.0, 0.1, 0.02);
}

TEST(SynthTest, WearLowersSuccessLateInTheCampaign) {
  auto d =
      LoadDesign(Design(std::string(kSmall).replace(std::string(kSmall).find("10\n"), 3, "100\n")));
  ASSERT_TRUE(d.ok());
  SynthOptions o;
  o.wear = 0.8;
  const std::string path = testing::TempDir() + "/wear.csv";
  ASSERT_TRUE(Synthesize(*d, o, path).ok());
  auto trials = trials::ReadTrials(path);
  ASSERT_TRUE(trials.ok());
  int early = 0, late = 0;
  const size_t n = trials->size();
  for (size_t i = 0; i < n; ++i) {
    if ((*trials)[i].outcome == trials::Observed::kSuccess) (i < n / 2 ? early : late)++;
  }
  EXPECT_GT(early, late + 40);
}

TEST(SynthTest, BadEffectsAndDesignsAreNamed) {
  ModelPatch p;
  Status st = ParseEffectSetting("pad_slop=1", &p);
  EXPECT_NE(st.message().find("unknown effect 'pad_slop'"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("pad_slip"), std::string::npos);
  st = ParseEffectSetting("pad_slip.travel=0.004", &p);
  EXPECT_NE(st.message().find("max_travel"), std::string::npos) << st.message();
  st = ParseEffectSetting("pad_slip.max_travel=1", &p);
  EXPECT_NE(st.message().find("must lie in"), std::string::npos) << st.message();
  st = ParseEffectSetting("latch_bounce=fast", &p);
  EXPECT_NE(st.message().find("not a number"), std::string::npos) << st.message();
  EXPECT_TRUE(ParseEffectSetting("latch_bounce=2.5", &p).ok());

  auto d = LoadDesign(Design("trials_per_condition: 5\nconfigurations:\n  - name: vertical\n"));
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("configurations[0].normal_velocity"), std::string::npos)
      << d.status().message();
  d = LoadDesign(Design("trials_per_condition: 5\nconfigurationz: []\n"));
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find(":2"), std::string::npos) << d.status().message();
  d =
      LoadDesign(Design("trials_per_condition: 5\nconfigurations:\n  - name: wall\n    "
                        "normal_velocity: {values: [1]}\n"));
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("unknown configuration 'wall'"), std::string::npos)
      << d.status().message();
}

}  // namespace
}  // namespace perch::calibration
