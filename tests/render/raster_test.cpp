#include "raster.hpp"

#include <gtest/gtest.h>

namespace swarm::render {
namespace {

TEST(Raster, NiceTicks) {
  EXPECT_EQ(niceTicks(0, 1, 4), (std::vector<double>{0, 0.2, 0.4, 0.6000000000000001, 0.8, 1}));
  EXPECT_EQ(niceTicks(0, 9.3, 4).back(), 8);
  EXPECT_EQ(niceTicks(3, 3).size(), 1u);
}

TEST(Raster, LineCoversItsPixelsOnly) {
  Image img;
  img.resize(20, 20);
  fillImage(img, {255, 255, 255});
  drawLine(img, 2, 10, 18, 10, 2, {0, 0, 0});
  EXPECT_EQ(img.rgb[(10 * 20 + 10) * 3], 0);
  EXPECT_EQ(img.rgb[(3 * 20 + 10) * 3], 255);
}

TEST(Raster, TextLeavesInk) {
  Image img;
  img.resize(120, 40);
  fillImage(img, {255, 255, 255});
  TextItem t;
  t.x = 5;
  t.y = 20;
  t.size_px = 20;
  t.text = "t = 1.0 s";
  drawText(img, t);
  int dark = 0;
  for (std::size_t i = 0; i < img.rgb.size(); i += 3) dark += img.rgb[i] < 128;
  EXPECT_GT(dark, 40);
  EXPECT_GT(Font::shared().measure("abc", 20), 20.0f);
}

}  // namespace
}  // namespace swarm::render
