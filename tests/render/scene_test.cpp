#include "swarm/render/scene.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "demo_snapshot.hpp"

namespace swarm::render {
namespace {

Layout twoPanels() {
  Layout l;
  l.panels = {Panel::Swarm, Panel::Density};
  l.columns = 2;
  return l;
}

Snapshot oneRobot(double x, double y, double w = 1, double h = 1) {
  Snapshot s;
  s.arena_width_m = w;
  s.arena_height_m = h;
  s.positions_m.resize(1, 2);
  s.positions_m << x, y;
  s.radii_m = ScalarArray::Constant(1, 0.05);
  return s;
}

TEST(BuildScene, TwoPanelViewportsDoNotOverlapAndKeepAspect) {
  Snapshot s = oneRobot(0.5, 0.5, 2.0, 1.0);
  s.p_hat = GridField::Constant(4, 8, 1.0);
  const Scene scene = buildScene(s, twoPanels(), 900, 400);
  ASSERT_EQ(scene.panels.size(), 2u);
  const auto &a = scene.panels[0], &b = scene.panels[1];
  EXPECT_FALSE(a.cell.overlaps(b.cell));
  EXPECT_FALSE(a.plot.overlaps(b.plot));
  for (const auto& p : scene.panels) {
    EXPECT_GT(p.plot.width, 100);
    EXPECT_NEAR(static_cast<double>(p.plot.width) / p.plot.height, 2.0, 2.0 / p.plot.height);
    EXPECT_GE(p.plot.x, p.cell.x);
    EXPECT_GE(p.plot.y, p.cell.y);
    EXPECT_LE(p.plot.x + p.plot.width, p.cell.x + p.cell.width);
    EXPECT_LE(p.plot.y + p.plot.height, p.cell.y + p.cell.height);
  }
}

TEST(BuildScene, RobotAtOriginMapsToBottomLeftOfThePanel) {
  const Scene scene = buildScene(oneRobot(0, 0), twoPanels(), 800, 400);
  ASSERT_FALSE(scene.discs.empty());
  const Viewport& plot = scene.panels[0].plot;
  EXPECT_FLOAT_EQ(scene.discs[0].cx, static_cast<float>(plot.x));
  EXPECT_FLOAT_EQ(scene.discs[0].cy, static_cast<float>(plot.y + plot.height));
  EXPECT_NEAR(scene.discs[0].radius, 0.05 * scene.panels[0].meters_to_px, 1e-3);
}

TEST(BuildScene, HeatMapPutsTheLastGridRowAtTheTop) {
  Snapshot s = oneRobot(0.5, 0.5);
  s.p_hat = GridField::Constant(6, 5, 0.25);
  s.p_hat(5, 3) = 1.0;  // largest y
  const Scene scene = buildScene(s, twoPanels(), 800, 400);
  ASSERT_FALSE(scene.heat_maps.empty());
  const HeatMap& hm = scene.heat_maps[0];
  EXPECT_EQ(hm.rect.x, scene.panels[1].plot.x);
  EXPECT_EQ(hm.cells[0 * 5 + 3], viridis(1.0));
  EXPECT_EQ(hm.cells[5 * 5 + 3], viridis(0.25));
}

TEST(BuildScene, TargetAndEstimateShareOneScale) {
  Snapshot s = oneRobot(0.5, 0.5);
  s.p_hat = GridField::Constant(4, 4, 1.0);
  s.p_star = GridField::Constant(4, 4, 2.0);
  Layout l;
  l.panels = {Panel::Density, Panel::Target};
  l.columns = 2;
  const Scene scene = buildScene(s, l, 800, 400);
  // heat maps: density, its colour bar, target, its colour bar
  ASSERT_EQ(scene.heat_maps.size(), 4u);
  EXPECT_EQ(scene.heat_maps[0].cells[0], viridis(0.5));
  EXPECT_EQ(scene.heat_maps[2].cells[0], viridis(1.0));
}

TEST(BuildScene, MissingFieldsSayNoData) {
  Layout l;
  l.panels = {Panel::Density, Panel::Field};
  l.columns = 2;
  const Scene scene = buildScene(oneRobot(0.5, 0.5), l, 800, 400);
  EXPECT_FALSE(scene.panels[0].has_data);
  EXPECT_FALSE(scene.panels[1].has_data);
  int notes = 0;
  for (const auto& t : scene.texts) notes += t.text == "no data";
  EXPECT_EQ(notes, 2);
}

TEST(BuildScene, FieldArrowsAndScaleText) {
  const Snapshot s = testing::makeDemoSnapshot(200, 1.0);
  Layout l;
  l.panels = {Panel::Field};
  l.columns = 1;
  const Scene scene = buildScene(s, l, 600, 600);
  EXPECT_GT(scene.triangles.size(), 100u);  // 3 triangles per arrow
  bool stated = false;
  for (const auto& t : scene.texts) stated |= t.text.find("m/s") != std::string::npos;
  EXPECT_TRUE(stated);
}

TEST(BuildScene, OverlayShowsTimeAndError) {
  Snapshot s = oneRobot(0.5, 0.5);
  s.time_s = 12.5;
  s.l2_error = 0.0123;
  const Scene scene = buildScene(s, twoPanels(), 800, 400);
  ASSERT_FALSE(scene.texts.empty());
  EXPECT_NE(scene.texts[0].text.find("t = 12.50 s"), std::string::npos);
  EXPECT_NE(scene.texts[0].text.find("0.0123"), std::string::npos);
}

TEST(Colormaps, ViridisEndsAndPalette) {
  EXPECT_EQ(viridis(0.0), (Rgb{68, 1, 84}));
  EXPECT_EQ(viridis(1.0), (Rgb{253, 231, 37}));
  EXPECT_EQ(viridis(2.0), viridis(1.0));
  EXPECT_EQ(viridis(NAN), viridis(0.0));
  EXPECT_EQ(paletteColor(10), paletteColor(0));
}

// Series k and k + 5 share a dash pattern (and, from 10 on, a colour): their markers must differ,
// and so must those of any six series in a row.
TEST(Colormaps, SeriesMarkersDifferSixInARowAndFiveApart) {
  for (std::size_t k = 0; k < 30; ++k) {
    EXPECT_NE(seriesMarker(k), seriesMarker(k + 5)) << k;
    for (std::size_t j = k + 1; j < k + 6; ++j) EXPECT_NE(seriesMarker(k), seriesMarker(j)) << k << " " << j;
  }
}

}  // namespace
}  // namespace swarm::render
