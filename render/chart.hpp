// A 2-D chart drawn into a region of a Scene: log or linear y, ticks and grid, rotated y label,
// curves with optional min..max bands, dash patterns and markers (told apart without colour),
// vertical lines at given times (target switches, figure columns), a legend outside the data.
// Used by error.png, compare.png and the figure's error row. Private to render/.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "panels.hpp"
#include "swarm/render/line_plot.hpp"
#include "swarm/render/scene.hpp"

namespace swarm::render {

struct ChartOptions {
  std::string title, x_label = "x", y_label = "y";
  bool log_y = true;
  bool say_log_scale = true;         // " (log scale)" after the y label
  std::vector<double> switch_times;  // dashed vertical lines, in the legend as "target <switch_kind>"
  std::string switch_kind = "switch";  // what they are: "switch" (p* jumps) or "knot" (p* moves through a target)
  std::vector<double> marked_times;  // thin dotted vertical lines (the figure's columns)
  bool legend = true;                // entries right of the plot, never over the data
  bool label_switches = false;       // switch_kind written at the top of each switch line (no legend)
  int plot_left = -1, plot_right = -1;  // when >= 0: the plot's x extent (px), to align with panels
  // When set (lo < hi, finite; lo > 0 on a log axis): the data range the axes are built for, in place
  // of the series' own, so that several charts share one scale (panels of a figure).
  std::optional<std::array<double, 2>> x_data_range, y_data_range;
  Style style;
};

// One legend row: a line sample (where line_px > 0), its marker, the label.
struct LegendEntry {
  std::string label;
  Rgb color;
  float line_px = 1, dash_px = 0, gap_px = 0;
  bool marker = true;
  MarkerShape shape = MarkerShape::Circle;
};
// The width (px) the legend's column takes beside a plot, margins included (0 without entries).
float legendWidth(const std::vector<LegendEntry>& entries, const Style& style);
// Draws the entries top to bottom from (x, y_top), x the column's left edge.
void addLegend(Scene& scene, float x, float y_top, const std::vector<LegendEntry>& entries, const Style& style);

// Draws the chart into `area`; returns the plot rectangle. Throws InputError for a series whose
// sizes disagree.
Viewport addChart(Scene& scene, const Viewport& area, const std::vector<PlotSeries>& series, const ChartOptions& options);

// The line style of the k-th series when it sets none: solid, dashed, dotted, dash-dot... and a
// marker shape, so that curves stay distinguishable in grey print.
void defaultSeriesStyle(std::size_t k, float line_px, float& dash_px, float& gap_px, MarkerShape& marker);

}  // namespace swarm::render
