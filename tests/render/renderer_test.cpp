#include "swarm/render/renderer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <utility>

#include "demo_snapshot.hpp"

namespace swarm::render {
namespace {

Rgb pixel(const Image& img, double x, double y) {
  const int xi = static_cast<int>(std::floor(x)), yi = static_cast<int>(std::floor(y));
  const std::uint8_t* p = &img.rgb[(static_cast<std::size_t>(yi) * img.width + xi) * 3];
  return {p[0], p[1], p[2]};
}

class RendererTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { ::unsetenv("DISPLAY"); }  // must work headless
};

Layout only(Panel p) {
  Layout l;
  l.panels = {p};
  l.columns = 1;
  l.overlay = false;
  l.coloring = Layout::RobotColoring::Palette;
  return l;
}

// One robot of radius r at (x, y) in a 1 m arena.
Snapshot oneRobot(double x, double y, double r) {
  Snapshot s;
  s.positions_m.resize(1, 2);
  s.positions_m << x, y;
  s.radii_m = ScalarArray::Constant(1, r);
  return s;
}

// Pixel (column, row) of a point in metres on the first panel of a scene.
std::pair<double, double> pixelOf(const Scene& scene, double x_m, double y_m) {
  const Viewport plot = scene.panels[0].plot;
  const double k = scene.panels[0].meters_to_px;
  return {plot.x + x_m * k, plot.y + plot.height - y_m * k};
}

TEST_F(RendererTest, CreatesAHeadlessContextThatDraws) {
  ASSERT_EQ(std::getenv("DISPLAY"), nullptr);
  Renderer r(64, 48);
  const Image& img = r.renderFrame(testing::makeDemoSnapshot(10, 0.0), Layout{});
  ASSERT_EQ(img.width, 64);
  ASSERT_EQ(img.height, 48);
  ASSERT_EQ(img.rgb.size(), 64u * 48u * 3u);
  // What was drawn, not only the buffer's size: a robot of radius 0.1 m at the arena's centre covers
  // the centre pixel in its colour, and the frame's corner is background.
  // (At 320 x 240: a 64 x 48 frame's caption, scaled with the image, covers the robot.)
  const Layout layout = only(Panel::Swarm);
  const Snapshot s = oneRobot(0.5, 0.5, 0.1);
  Renderer larger(320, 240);
  const Image& drawn = larger.renderFrame(s, layout);
  const auto [cx, cy] = pixelOf(buildScene(s, layout, 320, 240), 0.5, 0.5);
  EXPECT_EQ(pixel(drawn, cx, cy), paletteColor(0));
  EXPECT_EQ(pixel(drawn, 0, 0), (Rgb{255, 255, 255}));
}

TEST_F(RendererTest, RobotPixelHasItsColourAndFollowsTheRobot) {
  Snapshot s;
  s.positions_m.resize(1, 2);
  s.positions_m << 0.3, 0.6;
  s.radii_m = ScalarArray::Constant(1, 0.04);
  const Layout layout = only(Panel::Swarm);
  Renderer r(400, 400);
  const Scene scene = buildScene(s, layout, 400, 400);
  const Viewport plot = scene.panels[0].plot;
  const double k = scene.panels[0].meters_to_px, rpx = 0.04 * k;
  const auto at = [&](double xm, double ym) {
    return std::pair{plot.x + xm * k, plot.y + plot.height - ym * k};
  };
  const Rgb robot = paletteColor(0), background{255, 255, 255};

  const Image& img = r.renderFrame(s, layout);
  auto [cx, cy] = at(0.3, 0.6);
  EXPECT_EQ(pixel(img, cx, cy), robot);
  EXPECT_EQ(pixel(img, cx + rpx * 0.7, cy), robot);
  EXPECT_EQ(pixel(img, cx + rpx + 2, cy), background);
  EXPECT_EQ(pixel(img, cx, cy - rpx - 2), background);
  EXPECT_EQ(pixel(img, cx - rpx * 0.8, cy - rpx * 0.8), background);  // outside a disc, inside its square

  s.positions_m << 0.7, 0.2;
  const Image& moved = r.renderFrame(s, layout);
  auto [mx, my] = at(0.7, 0.2);
  EXPECT_EQ(pixel(moved, mx, my), robot);
  EXPECT_EQ(pixel(moved, cx, cy), background);
  EXPECT_GT(my, cy);  // lower y in metres is lower on screen
}

TEST_F(RendererTest, HottestCellIsAtTheTopForTheLastGridRow) {
  Snapshot s;
  const int nx = 8, ny = 8;
  s.p_hat = GridField::Constant(ny, nx, 0.2);
  s.p_hat(ny - 1, 2) = 1.0;
  const Layout layout = only(Panel::Density);
  Renderer r(300, 300);
  const Viewport plot = buildScene(s, layout, 300, 300).panels[0].plot;
  const Image& img = r.renderFrame(s, layout);
  const double cw = static_cast<double>(plot.width) / nx, ch = static_cast<double>(plot.height) / ny;
  EXPECT_EQ(pixel(img, plot.x + 2.5 * cw, plot.y + 0.5 * ch), viridis(1.0));       // top row
  EXPECT_EQ(pixel(img, plot.x + 2.5 * cw, plot.y + (ny - 0.5) * ch), viridis(0.2));  // bottom row
  EXPECT_EQ(pixel(img, plot.x + 5.5 * cw, plot.y + 0.5 * ch), viridis(0.2));
}

// Two GL contexts on one thread, used in turn: each frame shows its own robot at the place its own
// scene gives, and not the other renderer's robot (a renderer drawing into the context made current
// last, or reading back the wrong buffer, fails this).
TEST_F(RendererTest, TwoRenderersOnOneThread) {
  Renderer a(240, 180), b(360, 270);  // large enough that the captions stay clear of the robots
  const Layout layout = only(Panel::Swarm);
  const Snapshot sa = oneRobot(0.25, 0.7, 0.08), sb = oneRobot(0.75, 0.3, 0.08);
  const auto [ax, ay] = pixelOf(buildScene(sa, layout, 240, 180), 0.25, 0.7);
  const auto [bx, by] = pixelOf(buildScene(sb, layout, 360, 270), 0.75, 0.3);
  const auto [a_other_x, a_other_y] = pixelOf(buildScene(sa, layout, 240, 180), 0.75, 0.3);
  const auto [b_other_x, b_other_y] = pixelOf(buildScene(sb, layout, 360, 270), 0.25, 0.7);
  const Rgb robot = paletteColor(0), background{255, 255, 255};
  for (int round = 0; round < 2; ++round) {
    const Image first = a.renderFrame(sa, layout);
    const Image second = b.renderFrame(sb, layout);
    ASSERT_EQ(first.width, 240);
    ASSERT_EQ(second.width, 360);
    ASSERT_EQ(second.height, 270);
    EXPECT_EQ(pixel(first, ax, ay), robot) << "round " << round;
    EXPECT_EQ(pixel(first, a_other_x, a_other_y), background) << "round " << round;
    EXPECT_EQ(pixel(second, bx, by), robot) << "round " << round;
    EXPECT_EQ(pixel(second, b_other_x, b_other_y), background) << "round " << round;
  }
}

TEST_F(RendererTest, RejectsBadSizes) {
  EXPECT_THROW(Renderer(0, 10), std::invalid_argument);
  Renderer r(32, 32);
  EXPECT_THROW(r.renderScene(buildScene(Snapshot{}, Layout{}, 64, 64)), std::invalid_argument);
}

}  // namespace
}  // namespace swarm::render
