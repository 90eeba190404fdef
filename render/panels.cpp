#include "panels.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "raster.hpp"

namespace swarm::render {

Style styleForFont(float font_px) {
  Style s;
  s.font_px = font_px;
  s.title_px = font_px * 1.2f;
  s.line_px = std::max(1.0f, font_px / 14.0f);
  return s;
}

ArenaMap fitArena(const Viewport& area, double width_m, double height_m) {
  ArenaMap map;
  map.width_m = std::max(width_m, 1e-12);
  map.height_m = std::max(height_m, 1e-12);
  map.scale = std::max(0.0, std::min(area.width / map.width_m, area.height / map.height_m));
  map.plot.width = static_cast<int>(std::lround(map.width_m * map.scale));
  map.plot.height = static_cast<int>(std::lround(map.height_m * map.scale));
  map.plot.x = area.x + (area.width - map.plot.width) / 2;
  map.plot.y = area.y + (area.height - map.plot.height) / 2;
  return map;
}

std::string formatValue(const char* format, double value) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, std::abs(value) < 1e-300 ? 0.0 : value);
  return buf;
}

Rgb speedColor(double t) { return viridis(0.9 * t); }

void addObstacles(Scene& scene, const Snapshot& snapshot, const ArenaMap& map, const Style& style) {
  const float edge = std::max(1.0f, style.line_px);
  for (const auto& o : snapshot.obstacles) {
    if (o.is_circle) {
      const float r = static_cast<float>(o.radius_m * map.scale);
      // The edge as a slightly larger disc underneath (discs are drawn in push order).
      scene.discs.push_back({map.x(o.center_m.x()), map.y(o.center_m.y()), r, kObstacleEdge});
      scene.discs.push_back({map.x(o.center_m.x()), map.y(o.center_m.y()), std::max(0.0f, r - edge), kObstacle});
      continue;
    }
    const auto& v = o.vertices_m;
    if (v.size() >= 3) {
      float xy[16];
      const int count = static_cast<int>(std::min<std::size_t>(v.size(), 8));
      for (int k = 0; k < count; ++k) xy[2 * k] = map.x(v[static_cast<std::size_t>(k)].x()), xy[2 * k + 1] = map.y(v[static_cast<std::size_t>(k)].y());
      scene.addPolygon(xy, count, kObstacle);
      scene.beginPolyline(edge, kObstacleEdge);
      for (std::size_t k = 0; k <= v.size(); ++k) scene.addPoint(map.x(v[k % v.size()].x()), map.y(v[k % v.size()].y()));
    }
  }
}

double maxTargetSpeed(const Snapshot& snapshot) {
  const PointArray& v = snapshot.velocity_targets_m_per_s;
  if (v.rows() == 0) return 0.0;
  return v.rowwise().norm().maxCoeff();
}

void addSwarm(Scene& scene, const Snapshot& snap, const ArenaMap& map, const Style& style,
              Layout::RobotColoring coloring, double speed_max_m_per_s) {
  scene.rects.push_back({map.plot, kPlotBackground});
  addObstacles(scene, snap, map, style);
  const Eigen::Index n = snap.positions_m.rows();
  // The communication graph under the robots, thin and pale so the swarm stays readable.
  const float link_w = std::max(0.5f, style.line_px * 0.6f);
  for (const auto& [a, b] : snap.links)
    if (a >= 0 && b >= 0 && a < n && b < n)
      scene.addLine(map.x(snap.positions_m(a, 0)), map.y(snap.positions_m(a, 1)), map.x(snap.positions_m(b, 0)),
                    map.y(snap.positions_m(b, 1)), link_w, kLink);
  const bool by_speed = coloring == Layout::RobotColoring::Speed && snap.velocity_targets_m_per_s.rows() == n && n > 0;
  constexpr double kDefaultRadius = 0.005;
  const bool with_headings = snap.headings_rad.size() == n;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double r_m = i < snap.radii_m.size() ? snap.radii_m[i] : kDefaultRadius;
    Rgb color = paletteColor(static_cast<std::size_t>(i));
    if (coloring == Layout::RobotColoring::Speed)
      color = speedColor(by_speed && speed_max_m_per_s > 0
                             ? snap.velocity_targets_m_per_s.row(i).norm() / speed_max_m_per_s
                             : 0.0);
    // To scale, but never thinner than ~1.5 px so every robot stays visible.
    const float r_px = std::max(0.75f, static_cast<float>(r_m * map.scale));
    scene.discs.push_back({map.x(snap.positions_m(i, 0)), map.y(snap.positions_m(i, 1)), r_px, color});
    if (with_headings) {
      // Heading: a dark tick from the rim outward (lines are drawn under discs) and a dark nose dot
      // on the front half, so a 2-3 px robot still shows which way it faces.
      const double c = std::cos(snap.headings_rad[i]), sn = std::sin(snap.headings_rad[i]);
      const double x = snap.positions_m(i, 0), y = snap.positions_m(i, 1);
      const double tick_m = std::max(r_m * 2.0, 2.2 / map.scale);
      scene.addLine(map.x(x), map.y(y), map.x(x + c * tick_m), map.y(y + sn * tick_m), std::max(1.0f, style.line_px),
                    kHeading);
      const double nose_m = 0.55 * r_px / map.scale;
      scene.discs.push_back({map.x(x + c * nose_m), map.y(y + sn * nose_m), std::max(0.6f, 0.42f * r_px), kHeading});
    }
  }
  if (snap.local_robot >= 0 && snap.local_robot < n) {  // the robot whose estimate the local panel shows
    const double r_m = snap.local_robot < snap.radii_m.size() ? snap.radii_m[snap.local_robot] : kDefaultRadius;
    scene.discs.push_back({map.x(snap.positions_m(snap.local_robot, 0)), map.y(snap.positions_m(snap.local_robot, 1)),
                           std::max(4.0f, static_cast<float>(3 * r_m * map.scale)), kChosen});
  }
}

void addHeatMap(Scene& scene, const GridField& field, const ArenaMap& map, double vmax) {
  HeatMap& hm = scene.heat_maps.emplace_back();
  hm.rect = map.plot;
  hm.nx = static_cast<int>(field.cols());
  hm.ny = static_cast<int>(field.rows());
  hm.cells.resize(static_cast<std::size_t>(hm.nx) * static_cast<std::size_t>(hm.ny));
  for (int r = 0; r < hm.ny; ++r)  // screen row r shows grid row ny-1-r: y points up
    for (int c = 0; c < hm.nx; ++c)
      hm.cells[static_cast<std::size_t>(r) * hm.nx + c] = viridis(vmax > 0 ? field(hm.ny - 1 - r, c) / vmax : 0.0);
}

double arrowStep_m(int nx, int ny, double width_m, double height_m) {
  const int stride = std::max(1, (std::max(nx, ny) + 19) / 20);
  return stride * std::min(width_m / nx, height_m / ny);
}

double arrowReferenceSpeed(const GridField& vx, const GridField& vy) {
  if (vx.size() == 0 || vx.rows() != vy.rows() || vx.cols() != vy.cols()) return 0.0;
  const int nx = static_cast<int>(vx.cols()), ny = static_cast<int>(vx.rows());
  const int stride = std::max(1, (std::max(nx, ny) + 19) / 20);
  thread_local std::vector<double> speeds;  // reused across frames
  speeds.clear();
  for (int r = stride / 2; r < ny; r += stride)
    for (int c = stride / 2; c < nx; c += stride) speeds.push_back(std::hypot(vx(r, c), vy(r, c)));
  if (speeds.empty()) return 0.0;
  // The 95th percentile: a few huge speeds where p_hat ~ 0 would otherwise flatten the rest.
  auto p95 = speeds.begin() + static_cast<std::ptrdiff_t>(0.95 * static_cast<double>(speeds.size() - 1));
  std::nth_element(speeds.begin(), p95, speeds.end());
  return std::isfinite(*p95) ? *p95 : 0.0;
}

void addArrow(Scene& scene, float x0, float y0, float ux, float uy, float len, float head, float width, Rgb color) {
  const float x1 = x0 + ux * len, y1 = y0 + uy * len;
  scene.addLine(x0, y0, x1 - ux * head * 0.8f, y1 - uy * head * 0.8f, width, color);
  const float hw = head * 0.35f;
  scene.triangles.push_back({{x1, x1 - ux * head - uy * hw, x1 - ux * head + uy * hw},
                             {y1, y1 - uy * head + ux * hw, y1 - uy * head - ux * hw}, color});
}

bool addArrows(Scene& scene, const Snapshot& snap, const ArenaMap& map, const Style& style, double arrow_speed_m_per_s) {
  const GridField &vx = snap.vx, &vy = snap.vy;
  if (vx.size() == 0 || vx.rows() != vy.rows() || vx.cols() != vy.cols()) return false;
  const int nx = static_cast<int>(vx.cols()), ny = static_cast<int>(vx.rows());
  const int stride = std::max(1, (std::max(nx, ny) + 19) / 20);
  const double cw = snap.arena_width_m / nx, ch = snap.arena_height_m / ny;
  const double step_m = arrowStep_m(nx, ny, snap.arena_width_m, snap.arena_height_m);
  const double vref = arrow_speed_m_per_s > 0 ? arrow_speed_m_per_s : 1.0;
  const double m_per_speed = step_m / vref, cap_m = 1.3 * step_m;
  const float w = std::max(1.0f, style.line_px * 1.1f);
  const float px0 = static_cast<float>(map.plot.x), px1 = static_cast<float>(map.plot.x + map.plot.width);
  const float py0 = static_cast<float>(map.plot.y), py1 = static_cast<float>(map.plot.y + map.plot.height);
  for (int r = stride / 2; r < ny; r += stride)
    for (int c = stride / 2; c < nx; c += stride) {
      const double speed = std::hypot(vx(r, c), vy(r, c));
      if (!(speed > 0) || !std::isfinite(speed)) continue;
      const double len_m = std::min(speed * m_per_speed, cap_m);
      const float x0 = map.x((c + 0.5) * cw), y0 = map.y((r + 0.5) * ch);
      const float ux = static_cast<float>(vx(r, c) / speed), uy = static_cast<float>(-vy(r, c) / speed);
      // Shortened where it would leave the arena, so arrows never cross the frame.
      float len = static_cast<float>(len_m * map.scale);
      if (ux > 0) len = std::min(len, (px1 - x0) / ux);
      if (ux < 0) len = std::min(len, (px0 - x0) / ux);
      if (uy > 0) len = std::min(len, (py1 - y0) / uy);
      if (uy < 0) len = std::min(len, (py0 - y0) / uy);
      if (len < 1.0f) continue;
      const float head = std::min(len * 0.4f, static_cast<float>(step_m * map.scale * 0.35));
      addArrow(scene, x0, y0, ux, uy, len, head, w, kArrow);
    }
  return true;
}

void addArenaTicks(Scene& scene, const ArenaMap& map, const Style& style, bool label_x, bool label_y) {
  const float tick = style.font_px * 0.35f, lw = style.line_px;
  const auto ticks = [&](double extent) { return niceTicks(0.0, extent, style.tick_target); };
  for (const double t : ticks(map.width_m)) {
    const float x = map.x(t), y = static_cast<float>(map.plot.y + map.plot.height) + lw;
    scene.addLine(x, y, x, y + tick, lw, kBorder);
    if (label_x)
      scene.addText(x, y + tick + style.font_px * 0.75f, style.font_px, TextItem::Align::Center, formatValue("%g", t), kInk);
  }
  for (const double t : ticks(map.height_m)) {
    const float y = map.y(t), x = static_cast<float>(map.plot.x) - lw;
    scene.addLine(x - tick, y, x, y, lw, kBorder);
    if (label_y)
      scene.addText(x - tick - style.font_px * 0.25f, y, style.font_px, TextItem::Align::Right, formatValue("%g", t), kInk);
  }
}

void addColorBar(Scene& scene, const Viewport& bar, double vmax, const std::string& unit, Rgb (*colormap)(double),
                 const Style& style) {
  HeatMap& hm = scene.heat_maps.emplace_back();
  hm.rect = bar;
  hm.nx = 1;
  hm.ny = 128;
  hm.cells.resize(128);
  for (int i = 0; i < 128; ++i) hm.cells[static_cast<std::size_t>(i)] = colormap(1.0 - (i + 0.5) / 128.0);
  scene.addFrame(bar, style.line_px, kBorder);
  const float x_tick = static_cast<float>(bar.x + bar.width) + style.line_px;
  if (vmax > 0)
    for (const double t : niceTicks(0, vmax, 4)) {
      const float y = static_cast<float>(bar.y + bar.height * (1.0 - t / vmax));
      scene.addLine(x_tick, y, x_tick + style.font_px * 0.3f, y, style.line_px, kBorder);
      scene.addText(x_tick + style.font_px * 0.45f, y, style.font_px, TextItem::Align::Left, formatValue("%.3g", t), kInk);
    }
  if (!unit.empty())
    scene.addText(bar.x + bar.width * 0.5f, bar.y - style.font_px * 0.9f, style.font_px, TextItem::Align::Center, unit, kInk);
}

void addArrowLegend(Scene& scene, float x, float y, float length_px, const std::string& label, const Style& style) {
  const float head = std::min(length_px * 0.4f, style.font_px * 0.6f);
  addArrow(scene, x, y, 1.0f, 0.0f, length_px, head, std::max(1.0f, style.line_px * 1.1f), kArrow);
  scene.addText(x, y + style.font_px * 1.0f, style.font_px, TextItem::Align::Left, label, kInk);
}

}  // namespace swarm::render
