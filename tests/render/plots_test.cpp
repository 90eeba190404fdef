#include "swarm/render/plots.hpp"

#include <gtest/gtest.h>
#include <stb_image.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "demo_snapshot.hpp"
#include "swarm/common/types.hpp"
#include "swarm/render/layout.hpp"
#include "swarm/render/png_writer.hpp"
#include "swarm/render/renderer.hpp"

namespace swarm::render {
namespace {

int countColor(const Image& img, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  int n = 0;
  for (std::size_t i = 0; i < img.rgb.size(); i += 3)
    n += img.rgb[i] == r && img.rgb[i + 1] == g && img.rgb[i + 2] == b;
  return n;
}

std::vector<double> times(int n, double dt) {
  std::vector<double> t(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) t[static_cast<std::size_t>(i)] = i * dt;
  return t;
}

std::vector<double> decay(const std::vector<double>& t) {
  std::vector<double> e;
  for (double x : t) e.push_back(1.5 * std::exp(-x / 4) + 0.02 + 0.005 * std::sin(7 * x));
  return e;
}

TEST(ErrorPlot, DrawsTheCurveOnAxes) {
  const auto t = times(1500, 0.02);
  const Image img = drawErrorPlot(t, decay(t), "Convergence", 960, 540);
  EXPECT_EQ(img.width, 960);
  EXPECT_EQ(img.height, 540);
  EXPECT_GT(countColor(img, 31, 119, 180), 300);  // the curve
  EXPECT_GT(countColor(img, 30, 30, 30), 300);    // axes, ticks, labels
  const Image empty = drawErrorPlot({}, {}, "", 400, 300);
  EXPECT_EQ(countColor(empty, 31, 119, 180), 0);
}

TEST(ErrorPlot, RejectsMismatchedSeries) {
  EXPECT_THROW(drawErrorPlot({0, 1}, {1}, ""), InputError);
}

TEST(ErrorPlot, WritesAPng) {
  const auto path = std::filesystem::temp_directory_path() / ("swarm_plot_" + std::to_string(::getpid()) + ".png");
  const auto t = times(100, 0.1);
  writeErrorPlot(path.string(), t, decay(t), "x");
  int w, h, n;
  unsigned char* data = stbi_load(path.c_str(), &w, &h, &n, 3);
  ASSERT_NE(data, nullptr);
  EXPECT_EQ(w, 960);
  stbi_image_free(data);
  std::filesystem::remove(path);
}

TEST(SnapshotFigure, OneColumnPerSnapshot) {
  std::vector<Snapshot> snaps;
  for (double t : {0.0, 2.0, 8.0}) snaps.push_back(testing::makeDemoSnapshot(300, t, false, 32));
  const Image fig = drawSnapshotFigure(snaps, 128);
  EXPECT_EQ(fig.width, 3 * 128);
  EXPECT_GT(fig.height, 3 * 128);
  EXPECT_THROW(drawSnapshotFigure({}, 128), InputError);
}

// Regenerates the images in docs/: SWARM_RENDER_DOC_DIR=docs/images ./render_tests --gtest_filter=*Docs*
}  // namespace
}  // namespace swarm::render
