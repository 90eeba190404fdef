// Several curves on one chart (log or linear y), each with an optional shaded band and a legend
// entry right of the plot (never over the data); curves differ in colour, dash pattern and marker,
// so they stay distinguishable in grey print. Used by the batch tools (robustness compare.png).
#pragma once

#include <string>
#include <vector>

#include "swarm/render/scene.hpp"
#include "swarm/render/snapshot.hpp"

namespace swarm::render {

struct PlotSeries {
  std::string label;             // legend text; empty = no legend entry
  std::vector<double> x, y;      // the curve (points with non-finite or, on a log axis, non-positive y are gaps)
  std::vector<double> y_low, y_high;  // optional band (both empty, or both the size of x)
  bool has_color = false;        // false: the next colour of a 10-colour palette
  Rgb color;
  bool has_style = false;        // false: the next dash pattern and marker (solid + circle, dashed + square, ...)
  float dash_px = 0, gap_px = 0;  // dashes (both > 0) when has_style
  bool markers = true;           // markers along the curve (about 10), shaped by the series' style
  MarkerShape marker = MarkerShape::Circle;
  bool lines = true;             // false: a scatter, a marker at every point and no line
};

struct LinePlotOptions {
  std::string title, x_label = "x", y_label = "y";
  bool log_y = true;
  std::vector<double> switch_times;  // vertical dashed lines (target switches)
  int width_px = 1280, height_px = 720;
};

// Throws InputError for mismatched sizes or a size below 200x150.
Scene linePlotScene(const std::vector<PlotSeries>& series, const LinePlotOptions& options);
Image drawLinePlot(const std::vector<PlotSeries>& series, const LinePlotOptions& options);
// Writes path (PNG) and the same chart as SVG beside it (path with .svg for .png).
void writeLinePlot(const std::string& path, const std::vector<PlotSeries>& series, const LinePlotOptions& options);

// Small multiples: one chart per panel in a grid, every panel on the same x and y scale (the range
// of all panels' data), one legend right of the grid holding each label once (the style of its
// first series; give a series the same label, colour and style in every panel). A panel without
// data says so. Used by the benchmark's figures (one panel per plant).
struct PlotPanel {
  std::string title;
  std::vector<PlotSeries> series;
};
struct PanelPlotOptions {
  std::string title, x_label = "x", y_label = "y";
  bool log_y = true;
  int columns = 0;  // 0: every panel in one row, up to 4 a row
  int panel_width_px = 620, panel_height_px = 420;
  std::string note;  // a line under the title (what the bands are, what is left out)
  bool pad_x = false;  // 5% of the x range on each side (always for scatters), so that end points keep off the frame
};
// Throws InputError without panels, for mismatched series, or a panel below 200x150.
Scene panelPlotScene(const std::vector<PlotPanel>& panels, const PanelPlotOptions& options);
// Writes path (PNG) and the same figure as SVG beside it.
void writePanelPlot(const std::string& path, const std::vector<PlotPanel>& panels, const PanelPlotOptions& options);

// "dir/name.png" -> "dir/name.svg" (any other name gets ".svg" appended).
std::string svgPathFor(const std::string& png_path);

}  // namespace swarm::render
