#include "client/plot/label_placement.h"

#include <gtest/gtest.h>

namespace perch::plot {
namespace {

// Checks that no placed label covers any marker or another label, and all are in `frame`.
void ExpectClear(const std::vector<LabelDisc>& discs, const std::vector<LabelPlacement>& placed,
                 const LabelBox& frame) {
  for (size_t i = 0; i < placed.size(); ++i) {
    const LabelBox& b = placed[i].box;
    EXPECT_TRUE(placed[i].clear) << "label " << i;
    EXPECT_GE(b.left, frame.left) << "label " << i;
    EXPECT_LE(b.right, frame.right) << "label " << i;
    EXPECT_GE(b.top, frame.top) << "label " << i;
    EXPECT_LE(b.bottom, frame.bottom) << "label " << i;
    for (size_t d = 0; d < discs.size(); ++d)
      EXPECT_FALSE(Overlaps(b, discs[d])) << "label " << i << " covers marker " << d;
    for (size_t j = 0; j < i; ++j)
      EXPECT_FALSE(Overlaps(b, placed[j].box)) << "labels " << i << " and " << j;
  }
}

// The inverted panel of the pad-slip example: a row of ringed markers 35 px apart (0.3 m/s
// on a 640 px axis), residual labels "-12" about 22 px wide. A label always put to the
// right of its marker (the old rule) starts 9 px from the centre, inside the 11 px ring,
// and its end reaches the next ring.
TEST(LabelPlacement, RowOfRingedMarkersGetsLabelsThatTouchNothing) {
  const LabelBox frame{90, 450, 640, 740};
  std::vector<LabelDisc> discs;
  std::vector<LabelRequest> labels;
  for (int i = 0; i < 12; ++i) {
    discs.push_back({108 + 35.0 * i, 500, 11});
    labels.push_back({i, 22});
  }
  const auto placed = PlaceLabels(discs, labels, frame);
  ASSERT_EQ(placed.size(), labels.size());
  ExpectClear(discs, placed, frame);
  // The old place (right, starting 9 px from the centre) would cover the marker's ring.
  EXPECT_TRUE(Overlaps(LabelBox{117, 491, 139, 502}, discs[0]));
}

TEST(LabelPlacement, DenseGridStaysClear) {
  const LabelBox frame{0, 0, 400, 300};
  std::vector<LabelDisc> discs;
  std::vector<LabelRequest> labels;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 8; ++c) {
      discs.push_back({30 + 45.0 * c, 40 + 60.0 * r, 7});
      labels.push_back({static_cast<int>(discs.size()) - 1, 30});  // "17/20"
    }
  ExpectClear(discs, PlaceLabels(discs, labels, frame), frame);
}

TEST(LabelPlacement, MarkerAtTheRightEdgeIsLabelledOnItsLeft) {
  const LabelBox frame{0, 0, 200, 100};
  const std::vector<LabelDisc> discs = {{195, 50, 7}};
  const auto placed = PlaceLabels(discs, {{0, 30}}, frame);
  ASSERT_EQ(placed.size(), 1u);
  EXPECT_EQ(placed[0].align, 1);
  EXPECT_LT(placed[0].box.right, 195 - 7);
  ExpectClear(discs, placed, frame);
}

TEST(LabelPlacement, NoRoomIsReportedAndTheLeastCoveredPlaceTaken) {
  // Markers closer than a label is wide on every side: nothing is clear.
  const LabelBox frame{0, 0, 100, 100};
  std::vector<LabelDisc> discs;
  for (int r = 0; r < 5; ++r)
    for (int c = 0; c < 5; ++c) discs.push_back({10 + 20.0 * c, 10 + 20.0 * r, 8});
  const auto placed = PlaceLabels(discs, {{12, 40}}, frame);  // the centre marker
  ASSERT_EQ(placed.size(), 1u);
  EXPECT_FALSE(placed[0].clear);
  EXPECT_GE(placed[0].box.left, frame.left);  // still inside the frame
  EXPECT_LE(placed[0].box.right, frame.right);
}

TEST(LabelPlacement, SecondLabelAvoidsTheFirst) {
  // Two markers side by side with room only on one side each: the second must not take the
  // place of the first's label.
  const LabelBox frame{0, 0, 300, 200};
  const std::vector<LabelDisc> discs = {{100, 100, 7}, {150, 100, 7}};
  const auto placed = PlaceLabels(discs, {{0, 34}, {1, 34}}, frame);
  ExpectClear(discs, placed, frame);
}

}  // namespace
}  // namespace perch::plot
