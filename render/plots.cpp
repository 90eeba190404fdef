#include "swarm/render/plots.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "raster.hpp"
#include "swarm/common/types.hpp"
#include "swarm/render/png_writer.hpp"
#include "swarm/render/renderer.hpp"

namespace swarm::render {
namespace {

constexpr Rgb kInk{30, 30, 30}, kGrid{225, 225, 225}, kCurve{31, 119, 180};

void label(Image& img, float x, float y, float size, TextItem::Align align, const std::string& s, Rgb c = kInk) {
  drawLabel(img, x, y, size, align, s, c);
}


}  // namespace

Image drawErrorPlot(const std::vector<double>& t_s, const std::vector<double>& l2_error, const std::string& title,
                    int width_px, int height_px) {
  if (t_s.size() != l2_error.size())
    throw InputError("error plot: " + std::to_string(t_s.size()) + " times but " +
                     std::to_string(l2_error.size()) + " error values");
  if (width_px < 200 || height_px < 150) throw InputError("error plot: size must be at least 200x150");
  Image img;
  img.resize(width_px, height_px);
  fillImage(img, {255, 255, 255});

  const float u = static_cast<float>(std::min(width_px, height_px * 16 / 9));
  const float font = std::max(11.0f, u * 0.019f), small = font * 0.85f;
  const int left = static_cast<int>(font * 5.5f), right = static_cast<int>(font * 2);
  const int top = static_cast<int>(font * (title.empty() ? 2.2f : 3.2f)), bottom = static_cast<int>(font * 4);
  const Viewport plot{left, top, width_px - left - right, height_px - top - bottom};

  // Data ranges: x linear, y in whole decades around the positive finite values.
  double t0 = 0, t1 = 1, lo = 1e300, hi = 0;
  bool any = false;
  for (std::size_t i = 0; i < t_s.size(); ++i) {
    if (!std::isfinite(t_s[i])) continue;
    t0 = any ? std::min(t0, t_s[i]) : t_s[i];
    t1 = any ? std::max(t1, t_s[i]) : t_s[i];
    any = true;
    if (l2_error[i] > 0 && std::isfinite(l2_error[i])) {
      lo = std::min(lo, l2_error[i]);
      hi = std::max(hi, l2_error[i]);
    }
  }
  if (!(t1 > t0)) t1 = t0 + 1;
  int k0 = -3, k1 = 0;
  if (hi > 0) {
    k0 = static_cast<int>(std::floor(std::log10(lo) + 1e-9));
    k1 = static_cast<int>(std::ceil(std::log10(hi) - 1e-9));
    if (k1 <= k0) k1 = k0 + 1;
  }
  const auto px = [&](double t) { return static_cast<float>(plot.x + (t - t0) / (t1 - t0) * plot.width); };
  const auto py = [&](double v) {
    return static_cast<float>(plot.y + plot.height - (std::log10(v) - k0) / (k1 - k0) * plot.height);
  };
  const float x0 = static_cast<float>(plot.x), x1 = static_cast<float>(plot.x + plot.width);
  const float y0 = static_cast<float>(plot.y), y1 = static_cast<float>(plot.y + plot.height);
  const float tick = font * 0.5f;

  // Grid and ticks: decades labelled 10^k, minor ticks at 2..9 x 10^k.
  drawLogYAxis(img, k0, k1, x0, x1, py, font, false, kInk, kGrid);
  const auto ticks = niceTicks(t0, t1, 6);
  for (double t : ticks) {
    const float x = px(t);
    if (x > x0 + 1 && x < x1 - 1) drawLine(img, x, y0, x, y1, 1, kGrid);
    drawLine(img, x, y1, x, y1 + tick, 1.5f, kInk);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", std::abs(t) < 1e-12 ? 0.0 : t);
    label(img, x, y1 + tick + font * 0.9f, small * 1.1f, TextItem::Align::Center, buf);
  }

  // Curve (gaps where the error is not positive, as a log axis cannot show it).
  bool pen = false;
  float lx = 0, ly = 0;
  for (std::size_t i = 0; i < t_s.size(); ++i) {
    if (!(l2_error[i] > 0) || !std::isfinite(l2_error[i]) || !std::isfinite(t_s[i])) {
      pen = false;
      continue;
    }
    const float x = px(t_s[i]), y = py(l2_error[i]);
    if (pen) drawLine(img, lx, ly, x, y, std::max(1.5f, font * 0.15f), kCurve);
    lx = x;
    ly = y;
    pen = true;
  }

  for (const auto& [a, b, c, d] : {std::array{x0, y0, x1, y0}, {x0, y1, x1, y1}, {x0, y0, x0, y1}, {x1, y0, x1, y1}})
    drawLine(img, a, b, c, d, 1.5f, kInk);
  label(img, plot.x + plot.width * 0.5f, height_px - font * 1.3f, font, TextItem::Align::Center, "time t (s)");
  label(img, x0, y0 - font * 0.9f, font, TextItem::Align::Left, "L2 error ||p_hat - p*||  (log scale)");
  if (!title.empty()) label(img, width_px * 0.5f, font * 1.1f, font * 1.2f, TextItem::Align::Center, title);
  if (!any) label(img, plot.x + plot.width * 0.5f, plot.y + plot.height * 0.5f, font, TextItem::Align::Center,
                  "no data", {120, 120, 120});
  return img;
}

void writeErrorPlot(const std::string& path, const std::vector<double>& t_s, const std::vector<double>& l2_error,
                    const std::string& title) {
  writePng(path, drawErrorPlot(t_s, l2_error, title));
}

Image drawSnapshotFigure(const std::vector<Snapshot>& snapshots, int panel_px) {
  if (snapshots.empty()) throw InputError("snapshot figure: no snapshots given");
  if (panel_px < 64 || panel_px > 4096) throw InputError("snapshot figure: panel_px must be in 64..4096");
  // One renderer draws each column (swarm / estimate / field); the columns are pasted side by side.
  Layout layout;
  layout.panels = {Panel::Swarm, Panel::Density, Panel::Field};
  layout.columns = 1;
  layout.overlay = false;
  const int header = std::max(20, panel_px / 12);
  Renderer renderer(panel_px, 3 * panel_px, 4);  // a figure is drawn once: smooth edges are worth it
  Image fig;
  fig.resize(panel_px * static_cast<int>(snapshots.size()), header + 3 * panel_px);
  fillImage(fig, {255, 255, 255});
  const std::size_t row_bytes = static_cast<std::size_t>(panel_px) * 3;
  for (std::size_t c = 0; c < snapshots.size(); ++c) {
    const Image& col = renderer.renderFrame(snapshots[c], layout);
    for (int y = 0; y < col.height; ++y)
      std::copy_n(col.rgb.data() + y * row_bytes, row_bytes,
                  fig.rgb.data() + (static_cast<std::size_t>(y + header) * fig.width + c * panel_px) * 3);
    char buf[64];
    std::snprintf(buf, sizeof buf, "t = %.2f s", snapshots[c].time_s);
    label(fig, (c + 0.5f) * panel_px, header * 0.55f, header * 0.6f, TextItem::Align::Center, buf);
  }
  return fig;
}

void writeSnapshotFigure(const std::string& path, const std::vector<Snapshot>& snapshots, int panel_px) {
  writePng(path, drawSnapshotFigure(snapshots, panel_px));
}

}  // namespace swarm::render
