#include "client/plot/envelope_plot.h"

#include <cairo.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace perch::plot {
namespace {

using envelope::CellStats;
using envelope::Envelope;
using envelope::MeasuredPoint;
using envelope::Panel;
using sim::Outcome;

const std::vector<double> kVn = {0.25, 0.5, 0.75, 1.0, 1.25, 1.5};
const std::vector<double> kVt = {-0.5, 0.0, 0.5, 1.0};

/// Outcome counts of a cell of the synthetic envelope: {outcome, count} pairs.
using Counts = std::vector<std::pair<Outcome, uint32_t>>;

/// `success_lo..success_hi` (vn indices) succeed; below that no_latch, above pad_failure,
/// with a few special cells so every kind of mark appears.
Counts VerticalCounts(int j, int i, int success_lo, int success_hi) {
  if (j == 0 && i == 0) return {{Outcome::kSuccess, 8}, {Outcome::kJam, 12}};
  if (j == 3 && i == 3) return {{Outcome::kSuccess, 6}, {Outcome::kSlip, 14}};
  if (i < success_lo) return {{Outcome::kSuccess, 2}, {Outcome::kNoLatch, 18}};
  if (i <= success_hi) return {{Outcome::kSuccess, 20}};
  if (i == success_hi + 1) return {{Outcome::kSuccess, 10}, {Outcome::kPadFailure, 10}};
  return {{Outcome::kPadFailure, 20}};
}

Counts InvertedCounts(int j, int i) {
  if (j == 3 && i == 5) return {{Outcome::kSuccess, 1}, {Outcome::kSolverError, 19}};
  if (i < 2) return {{Outcome::kSuccess, 4}, {Outcome::kNoLatch, 16}};
  if (i <= 4) return {{Outcome::kSuccess, 17}, {Outcome::kSlip, 3}};
  return {{Outcome::kSuccess, 3}, {Outcome::kJam, 17}};
}

/// Two panels ("vertical" 90 deg, "inverted" 180 deg), 6 v_n x 4 v_t each. In the vertical
/// panel cell (vt 2, vn 0) was not run and (vt 3, vn 0) is absent.
Envelope MakeEnvelope(int vertical_success_lo = 1, int vertical_success_hi = 3) {
  Envelope env;
  env.sweep_name = "synthetic";
  env.planned_per_cell = 20;
  for (int p = 0; p < 2; ++p) {
    Panel panel;
    panel.configuration = p == 0 ? "vertical" : "inverted";
    panel.surface_angle = p == 0 ? 90 : 180;
    panel.pitch = 0;
    panel.normal_velocities = kVn;
    panel.tangential_velocities = kVt;
    for (int j = 0; j < static_cast<int>(kVt.size()); ++j) {
      for (int i = 0; i < static_cast<int>(kVn.size()); ++i) {
        if (p == 0 && j == 3 && i == 0) {
          panel.cells.push_back(-1);
          continue;
        }
        CellStats c;
        c.panel = p;
        c.vn_index = i;
        c.vt_index = j;
        c.normal_velocity = kVn[static_cast<size_t>(i)];
        c.tangential_velocity = kVt[static_cast<size_t>(j)];
        const bool not_run = p == 0 && j == 2 && i == 0;
        if (!not_run) {
          const Counts counts = p == 0
                                    ? VerticalCounts(j, i, vertical_success_lo, vertical_success_hi)
                                    : InvertedCounts(j, i);
          for (const auto& [o, count] : counts) {
            c.counts[sim::OutcomeIndex(o)] = count;
            c.n += count;
          }
        }
        envelope::ComputeStats(&c);
        panel.cells.push_back(static_cast<int>(env.cells.size()));
        env.cells.push_back(c);
      }
    }
    env.panels.push_back(std::move(panel));
  }
  return env;
}

std::string TempPath(const std::string& name) {
  return (std::filesystem::path(testing::TempDir()) / name).string();
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

struct Rgb8 {
  int r, g, b;
};

/// A decoded PNG.
class Image {
 public:
  explicit Image(const std::string& path)
      : surface_(cairo_image_surface_create_from_png(path.c_str()), cairo_surface_destroy) {}
  bool ok() const { return cairo_surface_status(surface_.get()) == CAIRO_STATUS_SUCCESS; }
  int width() const { return cairo_image_surface_get_width(surface_.get()); }
  int height() const { return cairo_image_surface_get_height(surface_.get()); }
  /// The pixel containing figure point (x, y); the figure is opaque, so no un-premultiply.
  Rgb8 At(double x, double y) const {
    cairo_surface_flush(surface_.get());
    const int px = static_cast<int>(x), py = static_cast<int>(y);
    EXPECT_TRUE(px >= 0 && px < width() && py >= 0 && py < height()) << x << "," << y;
    const unsigned char* data = cairo_image_surface_get_data(surface_.get());
    const int stride = cairo_image_surface_get_stride(surface_.get());
    uint32_t v;
    std::memcpy(&v, data + static_cast<ptrdiff_t>(py) * stride + px * 4, sizeof v);
    return {static_cast<int>((v >> 16) & 0xff), static_cast<int>((v >> 8) & 0xff),
            static_cast<int>(v & 0xff)};
  }
  bool IsDark(double x, double y) const {
    const Rgb8 c = At(x, y);
    return c.r < 70 && c.g < 70 && c.b < 70;
  }

 private:
  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surface_;
};

/// Pixel position of (v_n, v_t) in a panel.
std::pair<double, double> Pixel(const Envelope& env, const PlotOptions& options, int panel,
                                double vn, double vt) {
  double x = -1, y = -1;
  EXPECT_TRUE(EnvelopeDataToPixel(env, options, panel, vn, vt, &x, &y));
  return {x, y};
}

TEST(EnvelopePlotTest, WritesSvgAndPng) {
  const Envelope env = MakeEnvelope();
  PlotOptions options;
  options.title = "synthetic envelope";
  const std::string svg = TempPath("envelope_basic.svg");
  const std::string png = TempPath("envelope_basic.png");
  ASSERT_TRUE(WriteEnvelopePlots(env, options, svg, png).ok());

  ASSERT_TRUE(std::filesystem::exists(svg));
  ASSERT_TRUE(std::filesystem::exists(png));
  EXPECT_GT(std::filesystem::file_size(svg), 5000u);
  EXPECT_GT(std::filesystem::file_size(png), 5000u);

  const std::string svg_text = ReadFile(svg);
  EXPECT_EQ(svg_text.rfind("<?xml", 0), 0u);
  EXPECT_NE(svg_text.find("<svg"), std::string::npos);
  EXPECT_NE(svg_text.find("</svg>"), std::string::npos);

  const std::string png_bytes = ReadFile(png);
  ASSERT_GE(png_bytes.size(), 8u);
  EXPECT_EQ(png_bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));

  const FigureSize size = EnvelopeFigureSize(env, options);
  EXPECT_EQ(size.width, 900);
  EXPECT_GE(size.height, 2 * 380);
  Image image(png);
  ASSERT_TRUE(image.ok());
  EXPECT_EQ(image.width(), size.width);
  EXPECT_EQ(image.height(), size.height);
}

TEST(EnvelopePlotTest, CellColoursFollowDominantOutcome) {
  const Envelope env = MakeEnvelope();
  const PlotOptions options;
  const std::string png = TempPath("envelope_colours.png");
  ASSERT_TRUE(WriteEnvelopePlots(env, options, "", png).ok());
  EXPECT_FALSE(std::filesystem::exists(TempPath("envelope_colours.svg")));
  Image image(png);
  ASSERT_TRUE(image.ok());

  // Vertical panel, v_t = 0: vn index 2 is 20/20 success, vn index 5 is 20/20 pad_failure.
  const auto [sx, sy] = Pixel(env, options, 0, kVn[2], kVt[1]);
  const auto [fx, fy] = Pixel(env, options, 0, kVn[5], kVt[1]);
  const Rgb8 success = image.At(sx, sy);
  const Rgb8 failure = image.At(fx, fy);
  EXPECT_GT(success.b, success.r + 80) << success.r << " " << success.g << " " << success.b;
  EXPECT_GT(failure.r, failure.b + 80) << failure.r << " " << failure.g << " " << failure.b;

  // Shading: the uncertain 10/20 cell (vn index 4) is paler than the 20/20 cell.
  const auto [ux, uy] = Pixel(env, options, 0, kVn[4], kVt[1]);
  const Rgb8 pale = image.At(ux, uy);
  EXPECT_GT(pale.r + pale.g + pale.b, success.r + success.g + success.b + 150);

  // The uncertain cell has a dark inset outline near its top edge.
  const double top_edge = Pixel(env, options, 0, kVn[4], (kVt[1] + kVt[2]) / 2).second;
  bool dark = false;
  for (int d = 0; d <= 5; ++d) dark = dark || image.IsDark(ux, top_edge + d);
  EXPECT_TRUE(dark);
  // ...while a certain success cell does not.
  dark = false;
  for (int d = 0; d <= 5; ++d) dark = dark || image.IsDark(sx, top_edge + d);
  EXPECT_FALSE(dark);

  // The second panel is drawn too: inverted, vn index 3 is mostly success (blue).
  const auto [ix, iy] = Pixel(env, options, 1, kVn[3], kVt[2]);
  EXPECT_GT(iy, sy);
  const Rgb8 inverted = image.At(ix, iy);
  EXPECT_GT(inverted.b, inverted.r + 40);
  // ...and its jam cells are orange-brown: red > green > blue.
  const auto [jx, jy] = Pixel(env, options, 1, kVn[5], kVt[0]);
  const Rgb8 jam = image.At(jx, jy);
  EXPECT_GT(jam.r, jam.g);
  EXPECT_GT(jam.g, jam.b);

  // The absent cell is blank (white), the not-run cell grey-hatched (not white, not blue).
  const auto [ax, ay] = Pixel(env, options, 0, kVn[0], kVt[3]);
  const Rgb8 absent = image.At(ax, ay);
  EXPECT_GT(absent.r, 250);
  EXPECT_GT(absent.g, 250);
  EXPECT_GT(absent.b, 250);
}

// Adaptive refinement: a refined point is drawn as a cell of its own size (half the grid
// spacing per level of depth) centred on its coordinates, over the grid cells.
TEST(EnvelopePlotTest, RefinedPointsAreDrawnAtTheirSize) {
  Envelope env = MakeEnvelope();
  env.adaptive = true;
  env.levels = {0.5};
  // Between vn index 2 and 3 (both 20/20 success) at v_t index 1: a pad_failure point at
  // depth 1 (width 0.125 m/s), and one at depth 2 (width 0.0625) at v_t index 2.
  auto refined = [&](double vn, int vt_index, int depth) {
    CellStats c;
    c.panel = 0;
    c.vn_index = 2;
    c.vt_index = vt_index;
    c.normal_velocity = vn;
    c.tangential_velocity = kVt[static_cast<size_t>(vt_index)];
    c.counts[sim::OutcomeIndex(Outcome::kPadFailure)] = 20;
    c.n = 20;
    envelope::ComputeStats(&c);
    c.adaptive = true;
    c.depth = depth;
    c.verdicts = {"below"};
    env.refined.push_back(c);
  };
  refined(0.875, 1, 1);
  refined(0.8125, 2, 2);
  const PlotOptions options;
  const std::string png = TempPath("envelope_refined.png");
  ASSERT_TRUE(WriteEnvelopePlots(env, options, "", png).ok());
  Image image(png);
  ASSERT_TRUE(image.ok());
  auto is_red = [&](double vn, double vt) {
    const auto [x, y] = Pixel(env, options, 0, vn, vt);
    const Rgb8 c = image.At(x, y);
    return c.r > c.b + 80;
  };
  auto is_blue = [&](double vn, double vt) {
    const auto [x, y] = Pixel(env, options, 0, vn, vt);
    const Rgb8 c = image.At(x, y);
    return c.b > c.r + 80;
  };
  // Depth 1: red within 0.0625 of 0.875 (along v_n) and 0.125 (along v_t), blue beyond;
  // depth 2: within 0.03125 and 0.0625.
  EXPECT_TRUE(is_red(0.875, kVt[1]));
  EXPECT_TRUE(is_red(0.875 + 0.05, kVt[1] + 0.1));
  EXPECT_TRUE(is_red(0.875 - 0.05, kVt[1] - 0.1));
  EXPECT_TRUE(is_blue(0.875 + 0.08, kVt[1]));
  EXPECT_TRUE(is_blue(0.875 - 0.08, kVt[1]));
  EXPECT_TRUE(is_blue(0.875, kVt[1] + 0.15));
  EXPECT_TRUE(is_red(0.8125, kVt[2]));
  EXPECT_TRUE(is_red(0.8125 + 0.025, kVt[2] + 0.05));
  EXPECT_TRUE(is_blue(0.8125 + 0.045, kVt[2]));
  EXPECT_TRUE(is_blue(0.8125, kVt[2] + 0.09));
  // Without the refined points the same places are the grid cells' blue.
  env.refined.clear();
  ASSERT_TRUE(WriteEnvelopePlots(env, options, "", png).ok());
  Image plain(png);
  const auto [x, y] = Pixel(env, options, 0, 0.875, kVt[1]);
  EXPECT_GT(plain.At(x, y).b, plain.At(x, y).r + 80);
}

TEST(EnvelopePlotTest, NonexistentDirectoryNamesThePath) {
  const Envelope env = MakeEnvelope();
  const std::string dir = TempPath("no/such/directory");
  const std::string svg = dir + "/envelope.svg";
  const std::string png = dir + "/envelope.png";

  Status st = WriteEnvelopePlots(env, {}, svg, "");
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), Status::Code::kIoError);
  EXPECT_NE(st.message().find(svg), std::string::npos) << st.message();

  st = WriteEnvelopePlots(env, {}, "", png);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), Status::Code::kIoError);
  EXPECT_NE(st.message().find(png), std::string::npos) << st.message();
}

TEST(EnvelopePlotTest, MeasuredPointsAndBaseBoundary) {
  const Envelope env = MakeEnvelope();
  // In the base envelope vn indices 0..1 of the vertical panel succeed and index 2 is 10/20
  // (p_hat = 0.5 counts as success), so its boundary runs between vn indices 2 and 3, where
  // the new envelope (success at 1..3) is success on both sides.
  const Envelope base = MakeEnvelope(0, 1);

  PlotOptions without;
  without.title = "compare: synthetic vs base";
  without.measured = {
      {"vertical", 0.5, 0.75, 3, 5},  // on a cell edge
      {"vertical", 2.0, 1.5, 1, 4},   // outside the grid: the axes widen
      {"inverted", 1.0, 0.5, 4, 4},
      {"no such configuration", 1.0, 0.0, 1, 1},  // ignored
  };
  PlotOptions with = without;
  with.base = &base;

  const std::string png_without = TempPath("envelope_without_base.png");
  const std::string png_with = TempPath("envelope_full.png");
  ASSERT_TRUE(WriteEnvelopePlots(env, without, "", png_without).ok());
  const Status st = WriteEnvelopePlots(env, with, TempPath("envelope_full.svg"), png_with);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_NE(ReadFile(png_without), ReadFile(png_with));

  Image a(png_without), b(png_with);
  ASSERT_TRUE(a.ok());
  ASSERT_TRUE(b.ok());

  // The out-of-grid point is inside the figure, left of the legend.
  const auto [ox, oy] = Pixel(env, with, 0, 2.0, 1.5);
  EXPECT_GT(ox, 0);
  EXPECT_LT(ox, 700);
  EXPECT_GT(oy, 0);

  // Marker 3/5: the wedge starts at 12 o'clock and runs clockwise over 216 deg, so the pixel
  // right of the centre is dark and the one left of it is white.
  const auto [mx, my] = Pixel(env, with, 0, 0.5, 0.75);
  EXPECT_TRUE(b.IsDark(mx + 3, my));
  const Rgb8 left = b.At(mx - 3, my);
  EXPECT_GT(left.r + left.g + left.b, 3 * 230);

  // Dashed dark pixels along the base boundary (vn between indices 2 and 3, row v_t = 0) in
  // the figure with the base, none without.
  const double edge_x = Pixel(env, with, 0, (kVn[2] + kVn[3]) / 2, 0).first;
  const double row_lo = Pixel(env, with, 0, 0, (kVt[0] + kVt[1]) / 2).second;
  const double row_hi = Pixel(env, with, 0, 0, (kVt[1] + kVt[2]) / 2).second;
  int dark_with = 0, dark_without = 0;
  for (double y = row_hi + 2; y < row_lo - 2; y += 1) {
    for (int dx = -1; dx <= 1; ++dx) {
      dark_with += b.IsDark(edge_x + dx, y);
      dark_without += a.IsDark(edge_x + dx, y);
    }
  }
  EXPECT_GT(dark_with, 10);
  EXPECT_EQ(dark_without, 0);
}

TEST(EnvelopePlotTest, DegenerateInputsDrawWithoutError) {
  // No panels at all.
  Envelope empty;
  EXPECT_TRUE(WriteEnvelopePlots(empty, {}, TempPath("empty.svg"), TempPath("empty.png")).ok());
  Image image(TempPath("empty.png"));
  ASSERT_TRUE(image.ok());
  EXPECT_EQ(image.height(), EnvelopeFigureSize(empty, {}).height);
  EXPECT_FALSE(EnvelopeDataToPixel(empty, {}, 0, 0, 0, nullptr, nullptr));

  // A single-cell panel (single-value axes get a nominal width) and a panel whose cell
  // table does not match its grid (skipped, not a crash).
  Envelope env;
  Panel one;
  one.configuration = "vertical";
  one.normal_velocities = {1.0};
  one.tangential_velocities = {0.0};
  one.cells = {0};
  env.panels.push_back(one);
  Panel broken = one;
  broken.configuration = "broken";
  broken.cells = {};
  env.panels.push_back(broken);
  CellStats c;
  c.n = 3;
  c.counts[sim::OutcomeIndex(Outcome::kSuccess)] = 3;
  envelope::ComputeStats(&c);
  env.cells.push_back(c);
  const std::string png = TempPath("single.png");
  ASSERT_TRUE(WriteEnvelopePlots(env, {}, "", png).ok());
  Image single(png);
  ASSERT_TRUE(single.ok());
  const auto [x, y] = Pixel(env, {}, 0, 1.0, 0.0);
  const Rgb8 centre = single.At(x, y);
  EXPECT_GT(centre.b, centre.r + 80);
}

}  // namespace
}  // namespace perch::plot
