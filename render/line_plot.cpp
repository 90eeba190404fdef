#include "swarm/render/line_plot.hpp"

#include <algorithm>

#include "chart.hpp"
#include "swarm/common/types.hpp"
#include "swarm/render/png_writer.hpp"
#include "swarm/render/svg.hpp"

namespace swarm::render {

std::string svgPathFor(const std::string& png_path) {
  if (png_path.size() > 4 && png_path.compare(png_path.size() - 4, 4, ".png") == 0)
    return png_path.substr(0, png_path.size() - 4) + ".svg";
  return png_path + ".svg";
}

Scene linePlotScene(const std::vector<PlotSeries>& series, const LinePlotOptions& o) {
  if (o.width_px < 200 || o.height_px < 150) throw InputError("line plot: size must be at least 200x150");
  Scene scene;
  scene.width = o.width_px;
  scene.height = o.height_px;
  ChartOptions chart;
  chart.title = o.title;
  chart.x_label = o.x_label;
  chart.y_label = o.y_label;
  chart.log_y = o.log_y;
  chart.switch_times = o.switch_times;
  // Type scales with the picture: 1.7% of its width at 16:9 (22 px at 1280 x 720).
  chart.style = styleForFont(std::max(11.0f, 0.017f * static_cast<float>(std::min(o.width_px, o.height_px * 16 / 9))));
  addChart(scene, {0, 0, o.width_px, o.height_px}, series, chart);
  return scene;
}

Image drawLinePlot(const std::vector<PlotSeries>& series, const LinePlotOptions& options) {
  return rasterizeScene(linePlotScene(series, options));
}

void writeLinePlot(const std::string& path, const std::vector<PlotSeries>& series, const LinePlotOptions& options) {
  const Scene scene = linePlotScene(series, options);
  writePng(path, rasterizeScene(scene));
  writeSvg(svgPathFor(path), scene);
}

}  // namespace swarm::render
