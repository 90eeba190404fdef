#include "swarm/render/line_plot.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

#include "raster.hpp"
#include "swarm/common/types.hpp"
#include "swarm/render/png_writer.hpp"

namespace swarm::render {
namespace {

constexpr Rgb kInk{30, 30, 30}, kGrid{225, 225, 225};
constexpr std::array<Rgb, 10> kPalette{{{31, 119, 180}, {255, 127, 14}, {44, 160, 44}, {214, 39, 40}, {148, 103, 189},
                                        {140, 86, 75}, {227, 119, 194}, {127, 127, 127}, {188, 189, 34}, {23, 190, 207}}};

void label(Image& img, float x, float y, float size, TextItem::Align align, const std::string& s, Rgb c = kInk) {
  drawLabel(img, x, y, size, align, s, c);
}


}  // namespace

Image drawLinePlot(const std::vector<PlotSeries>& series, const LinePlotOptions& o) {
  if (o.width_px < 200 || o.height_px < 150) throw InputError("line plot: size must be at least 200x150");
  for (const auto& s : series) {
    if (s.x.size() != s.y.size()) throw InputError("line plot: series '" + s.label + "' has x and y of different sizes");
    if (!(s.y_low.empty() && s.y_high.empty()) && (s.y_low.size() != s.x.size() || s.y_high.size() != s.x.size()))
      throw InputError("line plot: series '" + s.label + "' has a band of the wrong size");
  }
  Image img;
  img.resize(o.width_px, o.height_px);
  fillImage(img, {255, 255, 255});
  const int W = o.width_px, H = o.height_px;
  const float u = static_cast<float>(std::min(W, H * 16 / 9));
  const float font = std::max(11.0f, u * 0.017f), small = font * 0.9f;
  const int left = static_cast<int>(font * 5.5f), right = static_cast<int>(font * 2);
  const int top = static_cast<int>(font * (o.title.empty() ? 2.2f : 3.4f)), bottom = static_cast<int>(font * 4);
  const Viewport plot{left, top, W - left - right, H - top - bottom};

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
  if (!(x1d > x0d)) x1d = x0d + 1;
  double y0d = 0, y1d = 1;
  if (o.log_y) {
    int k0 = -3, k1 = 0;
    if (any_y) {
      k0 = static_cast<int>(std::floor(std::log10(lo) + 1e-9));
      k1 = static_cast<int>(std::ceil(std::log10(hi) - 1e-9));
      if (k1 <= k0) k1 = k0 + 1;
    }
    y0d = k0;
    y1d = k1;
  } else if (any_y) {
    const double pad = hi > lo ? 0.05 * (hi - lo) : std::max(1e-12, std::abs(hi) * 0.1);
    y0d = lo - pad;
    y1d = hi + pad;
  }
  const auto px = [&](double x) { return static_cast<float>(plot.x + (x - x0d) / (x1d - x0d) * plot.width); };
  const auto py = [&](double v) {
    const double w = o.log_y ? std::log10(v) : v;
    return static_cast<float>(plot.y + plot.height - (w - y0d) / (y1d - y0d) * plot.height);
  };
  const float X0 = static_cast<float>(plot.x), X1 = static_cast<float>(plot.x + plot.width);
  const float Y0 = static_cast<float>(plot.y), Y1 = static_cast<float>(plot.y + plot.height);
  const float tick = font * 0.5f;

  // Grid and y ticks.
  if (o.log_y) {
    drawLogYAxis(img, static_cast<int>(y0d), static_cast<int>(y1d), X0, X1, py, font, true, kInk, kGrid);
  } else {
    for (double v : niceTicks(y0d, y1d, 5)) {
      const float y = py(v);
      if (y < Y0 - 0.5f || y > Y1 + 0.5f) continue;
      drawLine(img, X0, y, X1, y, 1, kGrid);
      drawLine(img, X0 - tick, y, X0, y, 1.5f, kInk);
      char buf[32];
      std::snprintf(buf, sizeof buf, "%g", std::abs(v) < 1e-12 * (y1d - y0d) ? 0.0 : v);
      label(img, X0 - tick - 4, y, small, TextItem::Align::Right, buf);
    }
  }
  for (double t : niceTicks(x0d, x1d, 6)) {
    const float x = px(t);
    if (x > X0 + 1 && x < X1 - 1) drawLine(img, x, Y0, x, Y1, 1, kGrid);
    drawLine(img, x, Y1, x, Y1 + tick, 1.5f, kInk);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", std::abs(t) < 1e-12 ? 0.0 : t);
    label(img, x, Y1 + tick + font * 0.9f, small, TextItem::Align::Center, buf);
  }

  // Bands first (translucent, clipped to the plot), then curves on top.
  std::vector<Rgb> colors;
  for (std::size_t k = 0, next = 0; k < series.size(); ++k)
    colors.push_back(series[k].has_color ? series[k].color : kPalette[next++ % kPalette.size()]);
  const auto clampY = [&](float y) { return std::clamp(y, Y0, Y1); };
  for (std::size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    if (s.y_low.empty()) continue;
    for (std::size_t i = 0; i + 1 < s.x.size(); ++i) {
      if (!usable(s.y_low[i]) || !usable(s.y_high[i]) || !usable(s.y_low[i + 1]) || !usable(s.y_high[i + 1]) ||
          !std::isfinite(s.x[i]) || !std::isfinite(s.x[i + 1]))
        continue;
      const float xa = px(s.x[i]), xb = px(s.x[i + 1]);
      const int ia = static_cast<int>(std::floor(xa)), ib = static_cast<int>(std::floor(xb));
      for (int xi = std::max(ia, plot.x); xi < std::min(ib, plot.x + plot.width); ++xi) {
        const float f = xb > xa ? (xi + 0.5f - xa) / (xb - xa) : 0;
        const float ylo = clampY(py(s.y_low[i]) + f * (py(s.y_low[i + 1]) - py(s.y_low[i])));
        const float yhi = clampY(py(s.y_high[i]) + f * (py(s.y_high[i + 1]) - py(s.y_high[i])));
        for (int yi = static_cast<int>(std::floor(std::min(ylo, yhi))); yi <= static_cast<int>(std::ceil(std::max(ylo, yhi))); ++yi)
          if (yi >= plot.y && yi < plot.y + plot.height) blendPixel(img, xi, yi, colors[k], 0.16f);
      }
    }
  }
  const float width = std::max(1.8f, font * 0.16f);
  for (std::size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    bool pen = false;
    float lx = 0, ly = 0;
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!usable(s.y[i]) || !std::isfinite(s.x[i])) {
        pen = false;
        continue;
      }
      const float x = px(s.x[i]), y = clampY(py(s.y[i]));
      if (pen) drawLine(img, lx, ly, x, y, width, colors[k]);
      lx = x;
      ly = y;
      pen = true;
    }
  }

  for (const auto& [a, b, c, d] : {std::array{X0, Y0, X1, Y0}, {X0, Y1, X1, Y1}, {X0, Y0, X0, Y1}, {X1, Y0, X1, Y1}})
    drawLine(img, a, b, c, d, 1.5f, kInk);
  label(img, plot.x + plot.width * 0.5f, H - font * 1.3f, font, TextItem::Align::Center, o.x_label);
  label(img, X0, Y0 - font * 0.9f, font, TextItem::Align::Left, o.y_label + (o.log_y ? "  (log scale)" : ""));
  if (!o.title.empty()) label(img, W * 0.5f, font * 1.2f, font * 1.2f, TextItem::Align::Center, o.title);
  if (!any_y) label(img, plot.x + plot.width * 0.5f, plot.y + plot.height * 0.5f, font, TextItem::Align::Center, "no data",
                    {120, 120, 120});

  // Legend: top right inside the plot, on a white box.
  float text_w = 0;
  int entries = 0;
  for (const auto& s : series)
    if (!s.label.empty()) text_w = std::max(text_w, Font::shared().measure(s.label, small)), ++entries;
  if (entries > 0) {
    const float line_h = small * 1.5f, swatch = font * 2.0f, pad = font * 0.6f;
    const int bw = static_cast<int>(pad * 3 + swatch + text_w), bh = static_cast<int>(pad * 2 + line_h * entries);
    const Viewport box{plot.x + plot.width - bw - static_cast<int>(pad), plot.y + static_cast<int>(pad), bw, bh};
    fillRect(img, box, {255, 255, 255});
    const float bx0 = static_cast<float>(box.x), by0 = static_cast<float>(box.y);
    const float bx1 = bx0 + static_cast<float>(bw), by1 = by0 + static_cast<float>(bh);
    for (const auto& [a, b, c, d] : {std::array{bx0, by0, bx1, by0}, {bx0, by1, bx1, by1}, {bx0, by0, bx0, by1}, {bx1, by0, bx1, by1}})
      drawLine(img, a, b, c, d, 1, {160, 160, 160});
    int row = 0;
    for (std::size_t k = 0; k < series.size(); ++k) {
      if (series[k].label.empty()) continue;
      const float y = by0 + pad + line_h * (static_cast<float>(row++) + 0.5f);
      drawLine(img, bx0 + pad, y, bx0 + pad + swatch, y, width * 1.3f, colors[k]);
      label(img, bx0 + pad * 2 + swatch, y, small, TextItem::Align::Left, series[k].label);
    }
  }
  return img;
}

void writeLinePlot(const std::string& path, const std::vector<PlotSeries>& series, const LinePlotOptions& options) {
  writePng(path, drawLinePlot(series, options));
}

}  // namespace swarm::render
