#include "chart.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

#include "raster.hpp"
#include "swarm/common/types.hpp"

namespace swarm::render {
namespace {

constexpr Rgb kSwitch{200, 60, 60};
constexpr Rgb kMarked{150, 150, 150};
constexpr std::array<Rgb, 10> kPalette{{{31, 119, 180}, {255, 127, 14}, {44, 160, 44}, {214, 39, 40}, {148, 103, 189},
                                        {140, 86, 75}, {227, 119, 194}, {127, 127, 127}, {188, 189, 34}, {23, 190, 207}}};

// "10" with a superscript exponent, in the font's own superscript glyphs (U+2070...).
std::string powerOfTen(int exponent) {
  static const char* kDigits[] = {"\u2070", "\u00b9", "\u00b2", "\u00b3", "\u2074",
                                  "\u2075", "\u2076", "\u2077", "\u2078", "\u2079"};
  std::string text = "10";
  if (exponent < 0) text += "\u207b";
  const std::string digits = std::to_string(std::abs(exponent));
  for (const char d : digits) text += kDigits[d - '0'];
  return text;
}

std::string plainTick(double v, double span) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", std::abs(v) < 1e-12 * std::max(span, 1e-300) ? 0.0 : v);
  return buf;
}

float textWidth(const std::string& text, float size) { return Font::shared().measure(text, size); }

}  // namespace

void defaultSeriesStyle(std::size_t k, float line_px, float& dash_px, float& gap_px, MarkerShape& marker) {
  static constexpr float kPatterns[][2] = {{0, 0}, {5.0f, 2.5f}, {1.2f, 2.2f}, {9.0f, 3.0f}, {2.5f, 2.5f}};
  dash_px = kPatterns[k % 5][0] * line_px;
  gap_px = kPatterns[k % 5][1] * line_px;
  marker = seriesMarker(k);
}

Viewport addChart(Scene& scene, const Viewport& area, const std::vector<PlotSeries>& series, const ChartOptions& o) {
  for (const auto& s : series) {
    if (s.x.size() != s.y.size()) throw InputError("chart: series '" + s.label + "' has x and y of different sizes");
    if (!(s.y_low.empty() && s.y_high.empty()) && (s.y_low.size() != s.x.size() || s.y_high.size() != s.x.size()))
      throw InputError("chart: series '" + s.label + "' has a band of the wrong size");
  }
  const Style& st = o.style;
  const float font = st.font_px, line_w = std::max(1.5f, font * 0.13f);

  // Data ranges.
  const auto usable = [&](double v) { return std::isfinite(v) && (!o.log_y || v > 0); };
  double x0d = 0, x1d = 1, lo = 1e300, hi = -1e300;
  bool any_x = false, any_y = false;
  for (const auto& s : series)
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i])) continue;
      x0d = any_x ? std::min(x0d, s.x[i]) : s.x[i];
      x1d = any_x ? std::max(x1d, s.x[i]) : s.x[i];
      any_x = true;
      for (double v : {s.y[i], s.y_low.empty() ? s.y[i] : s.y_low[i], s.y_high.empty() ? s.y[i] : s.y_high[i]})
        if (usable(v)) lo = std::min(lo, v), hi = std::max(hi, v), any_y = true;
    }
  const bool has_data = any_y;  // of this chart's own series ("no data" otherwise, whatever the range)
  if (o.x_data_range && std::isfinite((*o.x_data_range)[0]) && (*o.x_data_range)[1] > (*o.x_data_range)[0])
    x0d = (*o.x_data_range)[0], x1d = (*o.x_data_range)[1];
  if (o.y_data_range && usable((*o.y_data_range)[0]) && usable((*o.y_data_range)[1]) &&
      (*o.y_data_range)[1] >= (*o.y_data_range)[0])
    lo = (*o.y_data_range)[0], hi = (*o.y_data_range)[1], any_y = true;
  if (!(x1d > x0d)) x1d = x0d + 1;
  LogAxis log_axis;
  double y0d = 0, y1d = 1;
  if (o.log_y) {
    log_axis = any_y ? logAxis(lo, hi) : logAxis(1e-3, 1.0);
    y0d = std::log10(log_axis.lo);
    y1d = std::log10(log_axis.hi);
  } else if (any_y) {
    const double pad = hi > lo ? 0.05 * (hi - lo) : std::max(1e-12, std::abs(hi) * 0.1);
    y0d = lo - pad;
    y1d = hi + pad;
  }

  // Y tick labels decide the left margin.
  struct YTick {
    double value;
    bool major;
    std::string label;
  };
  std::vector<YTick> y_ticks;
  if (o.log_y) {
    for (const auto& t : log_axis.ticks)
      y_ticks.push_back({t.value, t.major, t.major ? (t.power_of_ten ? powerOfTen(t.exponent) : t.label) : ""});
  } else {
    for (const double v : niceTicks(y0d, y1d, 5)) y_ticks.push_back({v, true, plainTick(v, y1d - y0d)});
  }
  float label_w = 0;
  for (const auto& t : y_ticks) label_w = std::max(label_w, textWidth(t.label, font));

  // Legend entries right of the plot: a line sample, its marker, the label.
  std::vector<Rgb> colors;
  std::vector<std::array<float, 2>> dashes;
  std::vector<MarkerShape> shapes;
  for (std::size_t k = 0, next = 0; k < series.size(); ++k) {
    colors.push_back(series[k].has_color ? series[k].color : kPalette[next++ % kPalette.size()]);
    float dash = series[k].dash_px, gap = series[k].gap_px;
    MarkerShape shape = series[k].marker;
    if (!series[k].has_style) defaultSeriesStyle(k, line_w, dash, gap, shape);
    dashes.push_back({dash, gap});
    shapes.push_back(shape);
  }
  std::vector<LegendEntry> entries;
  if (o.legend) {
    for (std::size_t k = 0; k < series.size(); ++k)
      if (!series[k].label.empty())
        entries.push_back({series[k].label, colors[k], series[k].lines ? line_w : 0.0f, dashes[k][0], dashes[k][1],
                           series[k].markers, shapes[k]});
    if (!o.switch_times.empty() && !o.label_switches)
      entries.push_back({"target " + o.switch_kind, kSwitch, std::max(1.5f, st.line_px * 1.4f), 6 * st.line_px,
                         4 * st.line_px, false, MarkerShape::Circle});
  }
  const bool legend = !entries.empty();
  const float legend_total = legendWidth(entries, st);

  const int left = static_cast<int>(font * 1.9f + label_w + font * 0.9f);
  const int right = static_cast<int>(std::max(font * 1.2f, legend_total + font * 0.6f));
  const int top = static_cast<int>(font * (o.title.empty() ? 0.9f : 2.6f));
  const int bottom = static_cast<int>(font * 3.4f);
  Viewport plot{area.x + left, area.y + top, std::max(10, area.width - left - right),
                std::max(10, area.height - top - bottom)};
  if (o.plot_left >= 0 && o.plot_right > o.plot_left) {
    plot.x = o.plot_left;
    plot.width = o.plot_right - o.plot_left;
  }
  const float X0 = static_cast<float>(plot.x), X1 = static_cast<float>(plot.x + plot.width);
  const float Y0 = static_cast<float>(plot.y), Y1 = static_cast<float>(plot.y + plot.height);
  const auto px = [&](double x) { return static_cast<float>(plot.x + (x - x0d) / (x1d - x0d) * plot.width); };
  const auto py = [&](double v) {
    const double w = o.log_y ? std::log10(v) : v;
    return static_cast<float>(plot.y + plot.height - (w - y0d) / (y1d - y0d) * plot.height);
  };
  const auto clampY = [&](float y) { return std::clamp(y, Y0, Y1); };
  const float tick = font * 0.45f;

  scene.rects.push_back({plot, kPlotBackground});
  // Grid and ticks.
  for (const auto& t : y_ticks) {
    const float y = py(t.value);
    if (y < Y0 - 0.5f || y > Y1 + 0.5f) continue;
    if (t.major && y > Y0 + 1 && y < Y1 - 1) scene.addLine(X0, y, X1, y, 1, kGridLine);
    scene.addLine(X0 - (t.major ? tick : tick * 0.55f), y, X0, y, t.major ? st.line_px * 1.2f : st.line_px, kInk);
    if (!t.label.empty()) scene.addText(X0 - tick - font * 0.3f, y, font, TextItem::Align::Right, t.label, kInk);
  }
  for (const double t : niceTicks(x0d, x1d, 6)) {
    const float x = px(t);
    if (x < X0 - 0.5f || x > X1 + 0.5f) continue;
    if (x > X0 + 1 && x < X1 - 1) scene.addLine(x, Y0, x, Y1, 1, kGridLine);
    scene.addLine(x, Y1, x, Y1 + tick, st.line_px * 1.2f, kInk);
    scene.addText(x, Y1 + tick + font * 0.8f, font, TextItem::Align::Center, plainTick(t, x1d - x0d), kInk);
  }
  for (const double t : o.marked_times)
    if (std::isfinite(t) && px(t) >= X0 && px(t) <= X1) scene.addLine(px(t), Y0, px(t), Y1, st.line_px, kMarked, 2, 3);
  for (const double t : o.switch_times)
    if (std::isfinite(t) && px(t) >= X0 && px(t) <= X1)
      scene.addLine(px(t), Y0, px(t), Y1, std::max(1.5f, st.line_px * 1.4f), kSwitch, 6 * st.line_px, 4 * st.line_px);
  if (o.label_switches)
    for (const double t : o.switch_times)
      if (std::isfinite(t) && px(t) >= X0 && px(t) <= X1)
        scene.addText(px(t) + font * 0.25f, Y0 + font * 0.8f, font * 0.85f, TextItem::Align::Left, o.switch_kind, kSwitch);

  // Bands, then curves, then markers.
  for (std::size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    if (s.y_low.empty()) continue;
    std::size_t i = 0;
    while (i < s.x.size()) {  // one band per run of usable samples
      while (i < s.x.size() && !(usable(s.y_low[i]) && usable(s.y_high[i]) && std::isfinite(s.x[i]))) ++i;
      Band& band = scene.bands.emplace_back();
      band.first = static_cast<int>(scene.band_samples.size() / 3);
      band.color = colors[k];
      band.alpha = 0.16f;
      for (; i < s.x.size() && usable(s.y_low[i]) && usable(s.y_high[i]) && std::isfinite(s.x[i]); ++i) {
        scene.band_samples.push_back(px(s.x[i]));
        scene.band_samples.push_back(clampY(py(s.y_low[i])));
        scene.band_samples.push_back(clampY(py(s.y_high[i])));
        ++band.count;
      }
      if (band.count < 2) {
        scene.band_samples.resize(scene.band_samples.size() - 3 * static_cast<std::size_t>(band.count));
        scene.bands.pop_back();
      }
    }
  }
  for (std::size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    bool open = false;
    for (std::size_t i = 0; s.lines && i < s.x.size(); ++i) {
      if (!usable(s.y[i]) || !std::isfinite(s.x[i])) {
        open = false;
        continue;
      }
      if (!open) scene.beginPolyline(line_w, colors[k], dashes[k][0], dashes[k][1]);
      open = true;
      scene.addPoint(px(s.x[i]), clampY(py(s.y[i])));
    }
    if (!s.markers || s.x.empty()) continue;
    // About 10 markers, staggered between series so that they do not sit on each other.
    const std::size_t every = s.lines ? std::max<std::size_t>(1, s.x.size() / 10) : 1;  // a scatter: every point
    for (std::size_t i = (k * every / std::max<std::size_t>(1, series.size())) % every; i < s.x.size(); i += every)
      if (usable(s.y[i]) && std::isfinite(s.x[i]))
        scene.markers.push_back({px(s.x[i]), clampY(py(s.y[i])), font * (s.lines ? 0.55f : 0.85f), shapes[k], colors[k]});
  }

  scene.addFrame(plot, st.line_px * 1.2f, kInk);
  scene.addText(plot.x + plot.width * 0.5f, Y1 + tick + font * 2.3f, font, TextItem::Align::Center, o.x_label, kInk);
  scene.addText(static_cast<float>(area.x) + font * 0.9f, plot.y + plot.height * 0.5f, font, TextItem::Align::Center,
                o.y_label + (o.log_y && o.say_log_scale ? " (log scale)" : ""), kInk, 90);
  if (!o.title.empty())
    scene.addText(plot.x + plot.width * 0.5f, static_cast<float>(area.y) + font * 1.2f, st.title_px, TextItem::Align::Center,
                  o.title, kInk);
  if (!has_data)
    scene.addText(plot.x + plot.width * 0.5f, plot.y + plot.height * 0.5f, font, TextItem::Align::Center, "no data",
                  {120, 120, 120});

  if (legend) addLegend(scene, X1 + font * 0.9f, Y0, entries, st);
  return plot;
}

float legendWidth(const std::vector<LegendEntry>& entries, const Style& style) {
  if (entries.empty()) return 0.0f;
  const float font = style.font_px;
  float widest = 0;
  for (const auto& e : entries) widest = std::max(widest, textWidth(e.label, font));
  return font * 0.6f * 2 + font * 2.6f + widest + font * 0.8f;  // pads, swatch, text, margin
}

void addLegend(Scene& scene, float x, float y_top, const std::vector<LegendEntry>& entries, const Style& style) {
  const float font = style.font_px, swatch = font * 2.6f, pad = font * 0.6f, line_h = font * 1.6f;
  float y = y_top + line_h * 0.5f;
  for (const auto& e : entries) {
    if (e.line_px > 0) scene.addLine(x, y, x + swatch, y, e.line_px, e.color, e.dash_px, e.gap_px);
    if (e.marker) scene.markers.push_back({x + swatch * 0.5f, y, font * 0.55f, e.shape, e.color});
    scene.addText(x + swatch + pad, y, font, TextItem::Align::Left, e.label, kInk);
    y += line_h;
  }
}

}  // namespace swarm::render
