#include "swarm/render/plots.hpp"

#include <gtest/gtest.h>
#include <stb_image.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "demo_snapshot.hpp"
#include "swarm/common/types.hpp"
#include "swarm/render/layout.hpp"
#include "swarm/render/line_plot.hpp"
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
  const Image three = drawSnapshotFigure(snaps, 128);
  snaps.pop_back();
  const Image two = drawSnapshotFigure(snaps, 128);
  // A column is a panel and a gap; the margins (row names, ticks, colour bars) are there once.
  EXPECT_GT(three.width - two.width, 128);
  EXPECT_LT(three.width - two.width, 128 + 20);
  EXPECT_GT(three.height, 3 * 128);
  EXPECT_THROW(drawSnapshotFigure({}, 128), InputError);
}

// Writes the pictures these tests draw, to look at: SWARM_RENDER_PREVIEW_DIR=/tmp/p ./render_tests --gtest_filter=*Preview*
TEST(Preview, WritesPicturesToLookAt) {
  const char* dir = std::getenv("SWARM_RENDER_PREVIEW_DIR");
  if (dir == nullptr || *dir == 0) GTEST_SKIP() << "SWARM_RENDER_PREVIEW_DIR not set";
  const std::string out = dir;
  std::filesystem::create_directories(out);
  // A narrow range (1.4 .. 2.7) with switches, and a wide one.
  std::vector<double> t, narrow, wide;
  for (int i = 0; i <= 300; ++i) {
    t.push_back(i * 0.1);
    narrow.push_back(1.4 + 1.3 * std::exp(-i * 0.02) + (i > 100 && i < 200 ? 0.5 * std::exp(-(i - 100) * 0.05) : 0.0));
    wide.push_back(1.7 * std::exp(-i * 0.05) + 0.05 + (i >= 100 ? 1.5 * std::exp(-(i - 100) * 0.08) : 0.0));
  }
  ErrorPlotOptions e;
  e.title = "relay: L2 error";
  e.switch_times_s = {10.0, 20.0};
  writeErrorPlot(out + "/error_narrow.png", t, narrow, e);
  writeErrorPlot(out + "/error_wide.png", t, wide, e);
  std::vector<Snapshot> snaps;
  for (double time : {0.0, 2.0, 5.0, 20.0}) snaps.push_back(testing::makeDemoSnapshot(1024, time, true, 64));
  FigureOptions f;
  f.rows = {FigureRow::Swarm, FigureRow::Density, FigureRow::Target, FigureRow::Field, FigureRow::Error};
  f.error_t_s = t;
  f.error_values = wide;
  f.switch_times_s = {10.0};
  writeSnapshotFigure(out + "/figure.png", snaps, f);
  Layout layout = parseLayout("auto");
  layout.scales.speed_max_m_per_s = 0.5;
  layout.scales.arrow_speed_m_per_s = 0.5;
  for (const auto& [w, h] : {std::pair{1920, 1080}, {960, 540}, {1080, 1920}, {1080, 1080}}) {
    Renderer renderer(w, h);
    writePng(out + "/frame_" + std::to_string(w) + "x" + std::to_string(h) + ".png", renderer.renderFrame(snaps[2], layout));
    writePng(out + "/frame_cpu_" + std::to_string(w) + "x" + std::to_string(h) + ".png",
             rasterizeScene(buildScene(snaps[2], layout, w, h)));
  }
  std::vector<PlotSeries> series;
  for (int k = 0; k < 5; ++k) {
    PlotSeries p;
    p.label = "setting " + std::to_string(k) + " (" + std::to_string(8 * k) + "%)";
    for (std::size_t i = 0; i < t.size(); ++i) {
      p.x.push_back(t[i]);
      const double v = (0.05 + 0.3 * k) + 1.6 * std::exp(-t[i] * (0.8 - 0.15 * k));
      p.y.push_back(v);
      p.y_low.push_back(v * 0.9);
      p.y_high.push_back(v * 1.1);
    }
    series.push_back(p);
  }
  LinePlotOptions lo;
  lo.title = "transport: L2 error by setting";
  lo.x_label = "time t (s)";
  lo.y_label = "L2 error";
  writeLinePlot(out + "/compare.png", series, lo);
}

// Regenerates the images in docs/: SWARM_RENDER_DOC_DIR=docs/images ./render_tests --gtest_filter=*Docs*
}  // namespace
}  // namespace swarm::render
