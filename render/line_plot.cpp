#include "swarm/render/line_plot.hpp"

#include <algorithm>
#include <cmath>

#include "chart.hpp"
#include "panels.hpp"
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

Scene panelPlotScene(const std::vector<PlotPanel>& panels, const PanelPlotOptions& o) {
  if (panels.empty()) throw InputError("panel plot: no panels");
  if (o.panel_width_px < 200 || o.panel_height_px < 150) throw InputError("panel plot: panels must be at least 200x150");
  const int n = static_cast<int>(panels.size());
  const int columns = o.columns > 0 ? std::min(o.columns, n) : std::min(n, 4);
  const int rows = (n + columns - 1) / columns;
  const Style style = styleForFont(std::max(12.0f, 0.026f * static_cast<float>(o.panel_width_px)));
  const float font = style.font_px, line_w = std::max(1.5f, font * 0.13f);  // addChart's curve width

  // One style per label, in the order labels first appear: the same law looks the same in every panel.
  std::vector<std::string> labels;
  std::vector<PlotPanel> styled = panels;
  std::vector<LegendEntry> legend;
  bool any_x = false, any_y = false;
  double x_lo = 0, x_hi = 0, y_lo = 0, y_hi = 0;
  const auto usable = [&](double v) { return std::isfinite(v) && (!o.log_y || v > 0); };
  for (auto& panel : styled)
    for (auto& s : panel.series) {
      const auto seen = std::find(labels.begin(), labels.end(), s.label);
      const bool first = seen == labels.end();
      const auto index = static_cast<std::size_t>(seen - labels.begin());
      if (first) labels.push_back(s.label);
      if (!s.has_color) s.has_color = true, s.color = paletteColor(index);
      if (!s.has_style) s.has_style = true, defaultSeriesStyle(index, line_w, s.dash_px, s.gap_px, s.marker);
      if (first && !s.label.empty())
        legend.push_back({s.label, s.color, s.lines ? line_w : 0.0f, s.dash_px, s.gap_px, s.markers, s.marker});
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        if (!std::isfinite(s.x[i])) continue;
        x_lo = any_x ? std::min(x_lo, s.x[i]) : s.x[i];
        x_hi = any_x ? std::max(x_hi, s.x[i]) : s.x[i];
        any_x = true;
        const bool band = s.y_low.size() == s.x.size() && s.y_high.size() == s.x.size();
        for (const double v : {i < s.y.size() ? s.y[i] : NAN, band ? s.y_low[i] : NAN, band ? s.y_high[i] : NAN})
          if (usable(v)) {
            y_lo = any_y ? std::min(y_lo, v) : v;
            y_hi = any_y ? std::max(y_hi, v) : v;
            any_y = true;
          }
      }
    }

  const int header = static_cast<int>(font * ((o.title.empty() ? 0.4f : 2.2f) + (o.note.empty() ? 0.0f : 1.5f)));
  const float legend_w = legendWidth(legend, style);
  Scene scene;
  scene.width = columns * o.panel_width_px + static_cast<int>(legend_w > 0 ? legend_w + font * 0.6f : 0.0f);
  scene.height = header + rows * o.panel_height_px;
  scene.width += scene.width % 2;
  scene.height += scene.height % 2;
  ChartOptions chart;
  chart.x_label = o.x_label;
  chart.y_label = o.y_label;
  chart.log_y = o.log_y;
  chart.legend = false;
  chart.style = style;
  // A scatter's points keep off the frame: 5% of the range on each side (curves start at their first x).
  const bool scatter = std::any_of(styled.begin(), styled.end(), [](const PlotPanel& p) {
    return std::any_of(p.series.begin(), p.series.end(), [](const PlotSeries& s) { return !s.lines && !s.x.empty(); });
  });
  const double x_pad = scatter || o.pad_x ? 0.05 * std::max(x_hi - x_lo, 1e-12 + 0.1 * std::abs(x_hi)) : 0.0;
  if (any_x) chart.x_data_range = std::array<double, 2>{x_lo - x_pad, x_hi + x_pad};
  if (any_y) chart.y_data_range = std::array<double, 2>{y_lo, y_hi};
  for (int k = 0; k < n; ++k) {
    chart.title = styled[static_cast<std::size_t>(k)].title;
    const Viewport area{(k % columns) * o.panel_width_px, header + (k / columns) * o.panel_height_px, o.panel_width_px,
                        o.panel_height_px};
    addChart(scene, area, styled[static_cast<std::size_t>(k)].series, chart);
  }
  if (!o.title.empty())
    scene.addText(static_cast<float>(scene.width) * 0.5f, font * 1.3f, style.title_px, TextItem::Align::Center, o.title,
                  kInk);
  if (!o.note.empty())
    scene.addText(static_cast<float>(scene.width) * 0.5f, static_cast<float>(header) - font * 0.7f, font * 0.9f,
                  TextItem::Align::Center, o.note, {90, 90, 90});
  addLegend(scene, static_cast<float>(columns * o.panel_width_px) + font * 0.3f,
            static_cast<float>(header) + font * 2.6f, legend, style);
  return scene;
}

void writePanelPlot(const std::string& path, const std::vector<PlotPanel>& panels, const PanelPlotOptions& options) {
  const Scene scene = panelPlotScene(panels, options);
  writePng(path, rasterizeScene(scene));
  writeSvg(svgPathFor(path), scene);
}

}  // namespace swarm::render
