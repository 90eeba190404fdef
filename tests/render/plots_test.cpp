#include "swarm/render/plots.hpp"

#include <gtest/gtest.h>
#include <stb_image.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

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

bool dark(const Image& img, int x, int y) {
  const std::uint8_t* p = &img.rgb[(static_cast<std::size_t>(y) * img.width + x) * 3];
  return p[0] + p[1] + p[2] < 3 * 128;
}

// The plot frame found from the picture alone: the rows and columns that are dark over more than
// half the image's width or height are the frame's lines (1.5 px wide, anti-aliased).
Viewport findFrame(const Image& img) {
  std::vector<int> rows, cols;
  for (int y = 0; y < img.height; ++y) {
    int n = 0;
    for (int x = 0; x < img.width; ++x) n += dark(img, x, y);
    if (n > img.width / 2) rows.push_back(y);
  }
  for (int x = 0; x < img.width; ++x) {
    int n = 0;
    for (int y = 0; y < img.height; ++y) n += dark(img, x, y);
    if (n > img.height / 2) cols.push_back(x);
  }
  if (rows.empty() || cols.empty()) return {};
  // Each line covers two pixel rows (or columns) that meet at its integer position.
  return {cols.front() + 1, rows.front() + 1, cols.back() - cols.front() - 1, rows.back() - rows.front() - 1};
}

// Where the axes put values, read from the pixels: an error falling from 1 to 0.01 as 10^(-2 t / 10)
// over t in [0, 10] s is a straight line on the log axis from the frame's top-left corner to its
// bottom-right corner (whole decades 10^-2 .. 10^0 span the height), so every curve pixel lies on
// that diagonal, and the time ticks 2, 4, 6, 8 s sit at 1/5 .. 4/5 of the width. Tolerance 2 px:
// the curve is 2.7 px wide and the frame is found to a pixel. A linear y axis, an extra decade,
// a flipped axis or shifted ticks each move pixels by tens of pixels.
TEST(ErrorPlot, AxesPlaceValuesWhereTheyBelong) {
  std::vector<double> t, e;
  for (int i = 0; i <= 500; ++i) {
    t.push_back(i * 0.02);
    e.push_back(std::pow(10.0, -2.0 * t.back() / 10.0));
  }
  const Image img = drawErrorPlot(t, e, "", 960, 540);
  const Viewport frame = findFrame(img);
  ASSERT_GT(frame.width, 480);
  ASSERT_GT(frame.height, 270);
  int curve = 0, off = 0, leftmost = img.width, rightmost = 0;
  for (int y = frame.y + 2; y < frame.y + frame.height - 2; ++y)
    for (int x = frame.x + 2; x < frame.x + frame.width - 2; ++x) {
      const std::uint8_t* p = &img.rgb[(static_cast<std::size_t>(y) * img.width + x) * 3];
      if (!(p[0] == 31 && p[1] == 119 && p[2] == 180)) continue;
      ++curve;
      leftmost = std::min(leftmost, x);
      rightmost = std::max(rightmost, x);
      const double expected_y = frame.y + (x + 0.5 - frame.x) / frame.width * frame.height;
      if (std::abs(y + 0.5 - expected_y) > 2.0) ++off;
    }
  EXPECT_GT(curve, frame.width) << "the curve is missing";
  EXPECT_EQ(off, 0) << off << " of " << curve << " curve pixels are off the diagonal";
  EXPECT_LT(leftmost - frame.x, 6);
  EXPECT_LT(frame.x + frame.width - rightmost, 6);
  // Time ticks: dark pixels just below the frame at x = frame.x + (t / 10) width.
  for (const int tick : {2, 4, 6, 8}) {
    const int x = frame.x + static_cast<int>(std::lround(tick / 10.0 * frame.width));
    const int y = frame.y + frame.height + 4;
    EXPECT_TRUE(dark(img, x, y) || dark(img, x - 1, y)) << "no tick for t = " << tick << " s at x = " << x;
    EXPECT_FALSE(dark(img, x + 6, y)) << "tick for t = " << tick << " s is wider or elsewhere";
  }
}

// The dashed lines are named by what they are: a relay's switches, or an interpolated sequence's knots,
// in the error plot's legend and on the figure's error row.
TEST(ErrorPlot, NamesTheMarkedTimesByTheirKind) {
  const auto t = times(101, 0.1);
  const auto texts = [](const Scene& scene) {
    std::vector<std::string> all;
    for (const auto& item : scene.texts) all.push_back(item.text);
    return all;
  };
  const auto has = [](const std::vector<std::string>& all, const std::string& text) {
    return std::find(all.begin(), all.end(), text) != all.end();
  };
  ErrorPlotOptions o;
  o.switch_times_s = {3.0, 6.0};
  const auto switches = texts(errorPlotScene(t, decay(t), o));
  EXPECT_TRUE(has(switches, "target switch"));
  EXPECT_FALSE(has(switches, "target knot"));
  o.switch_kind = "knot";
  const auto knots = texts(errorPlotScene(t, decay(t), o));
  EXPECT_TRUE(has(knots, "target knot"));
  EXPECT_FALSE(has(knots, "target switch"));
  FigureOptions f;
  f.rows = {FigureRow::Error};
  f.error_t_s = t;
  f.error_values = decay(t);
  f.switch_times_s = {3.0, 6.0};
  f.switch_kind = "knot";
  const auto figure = texts(figureScene({testing::makeDemoSnapshot(16, 2.0, false, 16)}, f));
  EXPECT_EQ(std::count(figure.begin(), figure.end(), std::string("knot")), 2);
  EXPECT_FALSE(has(figure, "switch"));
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

// Each column shows its own snapshot, in order: one robot per snapshot at a different place; in the
// swarm panel (the top row) of column c, the robot's pixels are centred where the figure's scene puts
// that panel's arena (row labels, ticks and colour bars shift the panels, so the scene says where).
// Tolerance 1.5 px: the disc is ~20 px across and its edge is anti-aliased.
TEST(SnapshotFigure, ColumnsShowTheirSnapshotsInOrder) {
  const double where[3][2] = {{0.2, 0.8}, {0.5, 0.5}, {0.8, 0.25}};
  std::vector<Snapshot> snaps;
  for (int c = 0; c < 3; ++c) {
    Snapshot s;
    s.time_s = c;
    s.positions_m.resize(1, 2);
    s.positions_m << where[c][0], where[c][1];
    s.radii_m = ScalarArray::Constant(1, 0.06);
    snaps.push_back(s);
  }
  FigureOptions options;
  options.panel_px = 192;
  const Image fig = drawSnapshotFigure(snaps, options);
  const Scene scene = figureScene(snaps, options);
  std::vector<PanelView> swarm;
  for (const PanelView& view : scene.panels)
    if (view.panel == Panel::Swarm) swarm.push_back(view);
  ASSERT_EQ(swarm.size(), 3u);
  std::sort(swarm.begin(), swarm.end(), [](const PanelView& a, const PanelView& b) { return a.plot.x < b.plot.x; });
  const Rgb robot = viridis(0.0);  // no velocity targets: the slowest colour
  for (int c = 0; c < 3; ++c) {
    const PanelView& view = swarm[static_cast<std::size_t>(c)];
    const double ex = view.plot.x + where[c][0] * view.meters_to_px;
    const double ey = view.plot.y + view.plot.height - where[c][1] * view.meters_to_px;
    double sx = 0, sy = 0;
    int n = 0;
    for (int y = static_cast<int>(view.plot.y); y < static_cast<int>(view.plot.y + view.plot.height); ++y)
      for (int x = static_cast<int>(view.plot.x); x < static_cast<int>(view.plot.x + view.plot.width); ++x) {
        const std::uint8_t* p = &fig.rgb[(static_cast<std::size_t>(y) * fig.width + x) * 3];
        if (p[0] == robot.r && p[1] == robot.g && p[2] == robot.b) sx += x + 0.5, sy += y + 0.5, ++n;
      }
    ASSERT_GT(n, 50) << "column " << c << " shows no robot";
    EXPECT_NEAR(sx / n, ex, 1.5) << "column " << c;
    EXPECT_NEAR(sy / n, ey, 1.5) << "column " << c;
  }
}

// Regenerates the images in docs/: SWARM_RENDER_DOC_DIR=docs/images ./render_tests --gtest_filter=*Docs*

// Small multiples: every panel gets the same axes (the range of all panels' data), so a panel whose
// own data spans 0.01..0.1 shows the same tick labels as one spanning 1..10; one legend names each
// label once, whichever panels it appears in; a panel without data says so.
TEST(PanelPlot, PanelsShareTheirScalesAndOneLegend) {
  const auto series = [](const std::string& label, double y_from, double y_to, double x_to) {
    PlotSeries s;
    s.label = label;
    for (int i = 0; i <= 20; ++i) {
      s.x.push_back(x_to * i / 20.0);
      s.y.push_back(y_from * std::pow(y_to / y_from, i / 20.0));
    }
    return s;
  };
  PlotSeries empty_series;
  empty_series.label = "b";
  const std::vector<PlotPanel> panels = {{"high", {series("a", 10, 1, 5), series("b", 2, 1, 5)}},
                                         {"low", {series("a", 0.1, 0.01, 10)}},
                                         {"empty", {empty_series}}};
  PanelPlotOptions o;
  o.title = "three panels";
  const Scene scene = panelPlotScene(panels, o);
  ASSERT_GE(scene.width, 3 * o.panel_width_px);
  // The texts inside each panel's column, but its title, in drawing order.
  const auto panelTexts = [&](int k) {
    std::vector<std::string> texts;
    for (const auto& item : scene.texts)
      if (item.x >= k * o.panel_width_px && item.x < (k + 1) * o.panel_width_px && item.text != panels[k].title &&
          item.text != o.title && item.text != "no data")
        texts.push_back(item.text);
    std::sort(texts.begin(), texts.end());
    return texts;
  };
  const auto high = panelTexts(0), low = panelTexts(1), empty = panelTexts(2);
  EXPECT_EQ(high, low);
  EXPECT_EQ(high, empty);
  // The shared y axis runs over the decades 10^-2 .. 10^1 and the x axis to 10: each panel has
  // those tick labels (alone, the high panel's would start at 10^0, the low panel's end at 10^-1).
  for (const char* tick : {"10⁻²", "10¹", "10"}) {
    std::string all;
    for (const auto& t : high) all += t + " ";
    EXPECT_NE(std::find(high.begin(), high.end(), tick), high.end()) << tick << " not in " << all;
  }
  const auto count = [&](const std::string& text) {
    return std::count_if(scene.texts.begin(), scene.texts.end(), [&](const TextItem& t) { return t.text == text; });
  };
  EXPECT_EQ(count("a"), 1);  // the legend, once
  EXPECT_EQ(count("b"), 1);
  EXPECT_EQ(count("no data"), 1);
  EXPECT_THROW(panelPlotScene({}, o), InputError);
  o.panel_width_px = 100;
  EXPECT_THROW(panelPlotScene(panels, o), InputError);
}

}  // namespace
}  // namespace swarm::render
