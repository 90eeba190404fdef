// Several curves on one chart (log or linear y), each with an optional shaded band and a legend
// entry. Software-drawn like the error plot; used by the batch tools (robustness compare.png).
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
};

struct LinePlotOptions {
  std::string title, x_label = "x", y_label = "y";
  bool log_y = true;
  int width_px = 1280, height_px = 720;
};

// Throws InputError for mismatched sizes or a size below 200x150.
Image drawLinePlot(const std::vector<PlotSeries>& series, const LinePlotOptions& options);
void writeLinePlot(const std::string& path, const std::vector<PlotSeries>& series, const LinePlotOptions& options);

}  // namespace swarm::render
