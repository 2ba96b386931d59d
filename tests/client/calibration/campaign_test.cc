// Grouping trials into conditions, coarsening of unrecorded failure modes, the lapse rule.
#include "client/calibration/campaign.h"

#include <gtest/gtest.h>

namespace perch::calibration {
namespace {

trials::Trial T(const std::string& cfg, double vn, trials::Observed o) {
  trials::Trial t;
  t.configuration = cfg;
  t.normal_velocity = vn;
  t.outcome = o;
  return t;
}

TEST(CampaignTest, GroupsByConditionInFlightOrder) {
  using O = trials::Observed;
  const Campaign c =
      GroupTrials({T("vertical", 1.4, O::kSuccess), T("inverted", 1.4, O::kJam),
                   T("vertical", 1.4, O::kPadFailure), T("vertical", 2.0, O::kUnknownFailure)});
  ASSERT_EQ(c.conditions.size(), 3u);
  EXPECT_EQ(c.configurations, (std::vector<std::string>{"vertical", "inverted"}));
  EXPECT_EQ(c.fold, (std::vector<int>{0, 1, 0}));
  EXPECT_EQ(c.trial_condition, (std::vector<int>{0, 1, 0, 2}));
  EXPECT_EQ(c.observed[0][0], 1u);
  EXPECT_EQ(c.observed[0][3], 1u);
  EXPECT_EQ(c.lapses, 1);
  EXPECT_FALSE(LapseUnidentifiable(c));
}

TEST(CampaignTest, AConditionWithAnUnrecordedModeIsCoarsenedWhole) {
  using O = trials::Observed;
  const Campaign c =
      GroupTrials({T("vertical", 1.4, O::kSuccess), T("vertical", 1.4, O::kFailure),
                   T("vertical", 1.4, O::kJam), T("vertical", 1.4, O::kUnknownFailure)});
  ASSERT_EQ(c.conditions.size(), 1u);
  EXPECT_EQ(c.modeless_conditions, 1);
  EXPECT_EQ(c.observed[0][0], 1u);
  EXPECT_EQ(c.observed[0][2], 0u);              // the jam folded in ...
  EXPECT_EQ(c.observed[0][kFailureClass], 2u);  // ... with the unrecorded failure
  EXPECT_EQ(c.observed[0][kUnknownClass], 1u);  // a lapse stays a lapse
}

TEST(CampaignTest, ALapseCannotBeToldFromAFailureWithoutModesOrLapses) {
  using O = trials::Observed;
  std::vector<trials::Trial> t;
  for (int i = 0; i < 17; ++i) t.push_back(T("microspine", 1.5, O::kSuccess));
  for (int i = 0; i < 3; ++i) t.push_back(T("microspine", 1.5, O::kFailure));
  EXPECT_TRUE(LapseUnidentifiable(GroupTrials(t)));
  t.push_back(T("microspine", 1.5, O::kUnknownFailure));  // a recorded misfire: it can
  EXPECT_FALSE(LapseUnidentifiable(GroupTrials(t)));
}

}  // namespace
}  // namespace perch::calibration
