#include "swarm/render/scene.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <iterator>

#include "panels.hpp"
#include "raster.hpp"

namespace swarm::render {
namespace {

// Viridis (matplotlib), 17 samples; linear interpolation between them is visually indistinguishable.
constexpr std::array<std::array<float, 3>, 17> kViridis{{
    {0.267004f, 0.004874f, 0.329415f}, {0.282327f, 0.094955f, 0.417331f}, {0.278826f, 0.175490f, 0.483397f},
    {0.258965f, 0.251537f, 0.524736f}, {0.229739f, 0.322361f, 0.545706f}, {0.199430f, 0.387607f, 0.554642f},
    {0.172719f, 0.448791f, 0.557885f}, {0.149039f, 0.508051f, 0.557250f}, {0.127568f, 0.566949f, 0.550556f},
    {0.120638f, 0.625828f, 0.533488f}, {0.157851f, 0.683765f, 0.501686f}, {0.246070f, 0.738910f, 0.452024f},
    {0.369214f, 0.788888f, 0.382914f}, {0.515992f, 0.831158f, 0.294279f}, {0.678489f, 0.863742f, 0.189503f},
    {0.845561f, 0.887322f, 0.099702f}, {0.993248f, 0.906157f, 0.143936f},
}};

// Type scales with the frame: 2.2% of its smaller side (24 px at 1080p, 12 px at 960x540), and never
// below 9 px.
float frameFont(int width_px, int height_px) {
  return std::clamp(0.022f * static_cast<float>(std::min(width_px, height_px)), 9.0f, 64.0f);
}
int bannerHeight(const Layout& layout, float font) { return layout.overlay ? static_cast<int>(std::lround(font * 1.9f)) : 0; }

// What a panel's cell holds around its plot: the title above, tick numbers and the caption below,
// tick numbers left, the colour bar (or the arrow legend) and its numbers right.
struct Margins {
  int left = 0, right = 0, top = 0, bottom = 0;
};
Margins cellMargins(const Style& s) {
  Margins m;
  m.top = static_cast<int>(s.title_px * 1.7f);
  m.bottom = static_cast<int>(s.font_px * 3.3f);
  m.left = static_cast<int>(s.font_px * 2.9f);
  m.right = static_cast<int>(s.font_px * 5.4f);
  return m;
}
Viewport plotArea(const Viewport& cell, const Margins& m) {
  return {cell.x + m.left, cell.y + m.top, std::max(0, cell.width - m.left - m.right),
          std::max(0, cell.height - m.top - m.bottom)};
}

// --- arrangements ---------------------------------------------------------------------------------

std::vector<Viewport> gridCells(const Viewport& area, int count, int columns) {
  columns = std::max(1, columns);
  const int rows = std::max(1, (count + columns - 1) / columns);
  std::vector<Viewport> cells;
  for (int i = 0; i < count; ++i) {
    const int r = i / columns, c = i % columns;
    Viewport cell{area.x + c * area.width / columns, area.y + r * area.height / rows, 0, 0};
    cell.width = area.x + (c + 1) * area.width / columns - cell.x;
    cell.height = area.y + (r + 1) * area.height / rows - cell.y;
    cells.push_back(cell);
  }
  return cells;
}

// Total plot area of the cells, or -1 when a plot would be too small to read (side < 4 fonts).
double arrangementScore(const std::vector<Viewport>& cells, const Style& style, double aspect) {
  const Margins m = cellMargins(style);
  double score = 0;
  for (const auto& cell : cells) {
    const Viewport a = plotArea(cell, m);
    const double scale = std::min(a.width / aspect, static_cast<double>(a.height));
    if (scale * std::min(aspect, 1.0) < 4.0 * style.font_px) return -1;
    score += scale * scale * aspect;
  }
  return score;
}

// The first panel large, the others in a grid of `columns` columns beside it (right in a wide area,
// below in a tall one), the large cell taking `split` of the width (or height).
std::vector<Viewport> focusCells(const Viewport& area, int count, int columns, double split) {
  std::vector<Viewport> cells;
  const bool wide = area.width >= area.height;
  Viewport big = area, rest = area;
  if (wide) {
    big.width = static_cast<int>(std::lround(area.width * split));
    rest.x = area.x + big.width;
    rest.width = area.width - big.width;
  } else {
    big.height = static_cast<int>(std::lround(area.height * split));
    rest.y = area.y + big.height;
    rest.height = area.height - big.height;
  }
  cells.push_back(big);
  for (const auto& cell : gridCells(rest, count - 1, columns)) cells.push_back(cell);
  return cells;
}

// The cell a plot of this area needs: its plot (the largest with the arena's aspect) and margins.
Viewport contentOf(const Viewport& cell, const Margins& m, double aspect) {
  const Viewport a = plotArea(cell, m);
  const double scale = std::min(a.width / aspect, static_cast<double>(a.height));
  const int w = static_cast<int>(std::lround(scale * aspect)), h = static_cast<int>(std::lround(scale));
  return {0, 0, w + m.left + m.right, h + m.top + m.bottom};
}

// A focus arrangement with its slack moved out of the cells: the large panel and the grid beside it
// each as tight as their plots, the free space shared evenly before, between and after them.
std::vector<Viewport> packFocus(const std::vector<Viewport>& cells, const Viewport& area, const Style& style, double aspect) {
  if (cells.size() < 2) return cells;
  const Margins m = cellMargins(style);
  const bool wide = cells[1].x > cells[0].x;
  const Viewport big = contentOf(cells[0], m, aspect);
  int small_w = 0, small_h = 0;
  for (std::size_t i = 1; i < cells.size(); ++i) {
    const Viewport c = contentOf(cells[i], m, aspect);
    small_w = std::max(small_w, c.width);
    small_h = std::max(small_h, c.height);
  }
  // The small cells' grid: as many columns as the arrangement had.
  int columns = 0;
  for (std::size_t i = 1; i < cells.size() && cells[i].y == cells[1].y; ++i) ++columns;
  columns = std::max(1, columns);
  const int count = static_cast<int>(cells.size()) - 1, rows = (count + columns - 1) / columns;
  const int grid_w = columns * small_w, grid_h = rows * small_h;
  std::vector<Viewport> out(cells.size());
  if (wide) {
    const int pad = std::max(0, (area.width - big.width - grid_w) / 3);
    out[0] = {area.x + pad, area.y + (area.height - big.height) / 2, big.width, big.height};
    const int gx = out[0].x + big.width + pad, gy = area.y + (area.height - grid_h) / 2;
    for (int i = 0; i < count; ++i)
      out[static_cast<std::size_t>(i) + 1] = {gx + (i % columns) * small_w, gy + (i / columns) * small_h, small_w, small_h};
  } else {
    // Tall: an incomplete last row of the grid is centred under the others.
    const int pad = std::max(0, (area.height - big.height - grid_h) / 3);
    out[0] = {area.x + (area.width - big.width) / 2, area.y + pad, big.width, big.height};
    const int gx = area.x + (area.width - grid_w) / 2, gy = out[0].y + big.height + pad;
    for (int i = 0; i < count; ++i) {
      const int in_row = std::min(columns, count - (i / columns) * columns);
      out[static_cast<std::size_t>(i) + 1] = {gx + (columns - in_row) * small_w / 2 + (i % columns) * small_w,
                                              gy + (i / columns) * small_h, small_w, small_h};
    }
  }
  return out;
}

std::vector<Viewport> arrangeIn(const Layout& layout, const Viewport& area, const Style& style, double aspect) {
  const int count = static_cast<int>(layout.panels.size());
  if (layout.arrangement == Layout::Arrangement::Grid || count <= 1) return gridCells(area, count, layout.columns);
  std::vector<Viewport> best;
  double best_score = -2;
  if (layout.arrangement == Layout::Arrangement::Auto)
    for (int c = 1; c <= count; ++c) {
      auto cells = gridCells(area, count, c);
      const double score = arrangementScore(cells, style, aspect);
      if (score > best_score) best_score = score, best = std::move(cells);
    }
  // A focus arrangement must do clearly better than the best grid (5%) to be chosen by auto.
  const double grid_score = layout.arrangement == Layout::Arrangement::Auto ? best_score * 1.05 : -2;
  std::vector<Viewport> best_focus;
  double best_focus_score = -2;
  for (int c = 1; c < count; ++c)
    for (double split = 0.34; split <= 0.86; split += 0.02) {
      auto cells = focusCells(area, count, c, split);
      const double score = arrangementScore(cells, style, aspect);
      if (score > best_focus_score) best_focus_score = score, best_focus = std::move(cells);
    }
  if (layout.arrangement == Layout::Arrangement::Focus || best_focus_score > grid_score)
    return packFocus(best_focus, area, style, aspect);
  return best;
}

class SceneBuilder {
 public:
  SceneBuilder(const Snapshot& s, const Layout& l, Scene& out) : snap_(s), layout_(l), scene_(out) {}

  void build(int width, int height) {
    scene_.clear();
    scene_.width = width;
    scene_.height = height;
    style_ = styleForFont(frameFont(width, height));
    const int banner = bannerHeight(layout_, style_.font_px);
    if (layout_.overlay) addBanner(width, banner);
    density_max_ = layout_.scales.density_max_per_m2 > 0 ? layout_.scales.density_max_per_m2
                                                         : std::max(maxOf(snap_.p_hat), maxOf(snap_.p_star));
    speed_max_ = layout_.scales.speed_max_m_per_s > 0 ? layout_.scales.speed_max_m_per_s : maxTargetSpeed(snap_);
    arrow_speed_ = layout_.scales.arrow_speed_m_per_s > 0 ? layout_.scales.arrow_speed_m_per_s
                                                          : arrowReferenceSpeed(snap_.vx, snap_.vy) / 0.9;
    const std::vector<Viewport> cells = arrangePanels(layout_, width, height, snap_.arena_width_m / snap_.arena_height_m);
    for (std::size_t i = 0; i < cells.size(); ++i) addPanel(layout_.panels[i], cells[i]);
  }

 private:
  static double maxOf(const GridField& g) { return g.size() ? g.maxCoeff() : 0.0; }

  void addBanner(int width, int banner) {
    scene_.rects.push_back({{0, 0, width, banner}, kBanner});
    scene_.addText(banner * 0.4f, banner * 0.5f, style_.font_px, TextItem::Align::Left,
                   "t = " + formatValue("%.2f s", snap_.time_s) + "      L2 error \u2016p\u0302 \u2212 p*\u2016 = " +
                       formatValue("%.4g", snap_.l2_error) + " 1/m      N = " + std::to_string(snap_.positions_m.rows()),
                   kInk);
  }

  void addPanel(Panel panel, const Viewport& cell) {
    const Margins m = cellMargins(style_);
    const ArenaMap map = fitArena(plotArea(cell, m), snap_.arena_width_m, snap_.arena_height_m);
    PanelView& view = scene_.panels.emplace_back();
    view.panel = panel;
    view.cell = cell;
    view.plot = map.plot;
    view.meters_to_px = map.scale;

    static constexpr const char* kTitles[] = {"Swarm", "Estimate p\u0302", "Target p*", "Field v",
                                              "Robot's own estimate"};
    const std::string title = panel == Panel::Local && snap_.local_robot >= 0
                                  ? "Robot " + std::to_string(snap_.local_robot) + "'s own estimate"
                                  : kTitles[static_cast<int>(panel)];
    const float centre_x = map.plot.x + map.plot.width * 0.5f;
    // Title right above the plot (not at the cell's top) so it stays with its panel in tall cells.
    scene_.addText(centre_x, map.plot.y - style_.title_px * 0.85f, style_.title_px, TextItem::Align::Center, title, kInk);
    const float caption_y = map.plot.y + map.plot.height + style_.font_px * 2.45f;
    const Viewport bar{map.plot.x + map.plot.width + static_cast<int>(style_.font_px * 0.6f), map.plot.y,
                       static_cast<int>(std::max(6.0f, style_.font_px * 0.8f)), map.plot.height};

    std::string caption;
    switch (panel) {
      case Panel::Swarm: {
        addSwarm(scene_, snap_, map, style_, layout_.coloring, speed_max_);
        const bool by_speed = layout_.coloring == Layout::RobotColoring::Speed &&
                              snap_.velocity_targets_m_per_s.rows() == snap_.positions_m.rows() && speed_max_ > 0;
        if (by_speed) colorBar(bar, speed_max_, "|v target| (m/s)", &speedColor);
        caption = "N = " + std::to_string(snap_.positions_m.rows()) + (by_speed ? ", colour = |velocity target|" : "");
        break;
      }
      case Panel::Density: caption = heat(snap_.p_hat, map, bar, view); break;
      case Panel::Target: caption = heat(snap_.p_star, map, bar, view); break;
      case Panel::Local: caption = heat(snap_.local_estimate, map, bar, view); break;
      case Panel::Field: {
        scene_.rects.push_back({map.plot, kPlotBackground});
        addObstacles(scene_, snap_, map, style_);
        view.has_data = addArrows(scene_, snap_, map, style_, arrow_speed_);
        if (view.has_data) {
          const double step_m = arrowStep_m(static_cast<int>(snap_.vx.cols()), static_cast<int>(snap_.vx.rows()),
                                            snap_.arena_width_m, snap_.arena_height_m);
          addArrowLegend(scene_, static_cast<float>(bar.x), map.plot.y + style_.font_px * 0.8f,
                         static_cast<float>(step_m * map.scale), formatValue("%.3g m/s", arrow_speed_), style_);
          caption = "arrow step " + formatValue("%.3g m", step_m) + " = " + formatValue("%.3g m/s", arrow_speed_) +
                    " (cap 1.3 steps)";
        }
        break;
      }
    }
    if (!view.has_data) {
      scene_.rects.push_back({map.plot, kNoDataColor});
      scene_.addText(centre_x, map.plot.y + map.plot.height * 0.5f, style_.title_px, TextItem::Align::Center, "no data",
                     Rgb{120, 120, 120});
    }
    scene_.addFrame(map.plot, style_.line_px * 1.5f, kBorder);
    addArenaTicks(scene_, map, style_, true, true);
    if (!caption.empty()) scene_.addText(centre_x, caption_y, style_.font_px, TextItem::Align::Center, caption, kInk);
  }

  std::string heat(const GridField& field, const ArenaMap& map, const Viewport& bar, PanelView& view) {
    if (field.size() == 0 || !(density_max_ > 0)) {
      view.has_data = false;
      return "";
    }
    addHeatMap(scene_, field, map, density_max_);
    addObstacles(scene_, snap_, map, style_);
    colorBar(bar, density_max_, "density (1/m\u00b2)", &viridis);
    return "max " + formatValue("%.3g", field.maxCoeff()) + " 1/m\u00b2 (shared scale)";
  }

  // The bar with its unit written along it, right of the numbers.
  void colorBar(const Viewport& bar, double vmax, const std::string& unit, Rgb (*colormap)(double)) {
    addColorBar(scene_, bar, vmax, "", colormap, style_);
    scene_.addText(static_cast<float>(bar.x + bar.width) + style_.font_px * 3.4f, bar.y + bar.height * 0.5f,
                   style_.font_px, TextItem::Align::Center, unit, kInk, 90);
  }

  const Snapshot& snap_;
  const Layout& layout_;
  Scene& scene_;
  Style style_;
  double density_max_ = 0, speed_max_ = 0, arrow_speed_ = 0;
};

}  // namespace

std::vector<Viewport> arrangePanels(const Layout& layout, int width_px, int height_px, double arena_aspect) {
  const Style style = styleForFont(frameFont(width_px, height_px));
  const int banner = bannerHeight(layout, style.font_px);
  const double aspect = std::isfinite(arena_aspect) && arena_aspect > 0 ? arena_aspect : 1.0;
  return arrangeIn(layout, Viewport{0, banner, width_px, height_px - banner}, style, aspect);
}

void Scene::clear() {
  panels.clear();
  rects.clear();
  heat_maps.clear();
  bands.clear();
  band_samples.clear();
  triangles.clear();
  polygons.clear();
  polygon_points.clear();
  polylines.clear();
  points.clear();
  discs.clear();
  markers.clear();
  texts.clear();
}

void Scene::addLine(float x0, float y0, float x1, float y1, float width, Rgb color, float dash_px, float gap_px) {
  beginPolyline(width, color, dash_px, gap_px);
  addPoint(x0, y0);
  addPoint(x1, y1);
}

Polyline& Scene::beginPolyline(float width, Rgb color, float dash_px, float gap_px) {
  Polyline& line = polylines.emplace_back();
  line.first = static_cast<int>(points.size() / 2);
  line.count = 0;
  line.width = width;
  line.color = color;
  line.dash_px = dash_px;
  line.gap_px = gap_px;
  return line;
}

void Scene::addPoint(float x, float y) {
  points.push_back(x);
  points.push_back(y);
  ++polylines.back().count;
}

void Scene::addPolygon(const float* xy, int count, Rgb color) {
  polygons.push_back({static_cast<int>(polygon_points.size() / 2), count, color});
  polygon_points.insert(polygon_points.end(), xy, xy + 2 * count);
}

void Scene::addText(float x, float y, float size_px, TextItem::Align align, std::string text, Rgb color, int rotation_deg) {
  TextItem& t = texts.emplace_back();
  t.x = x;
  t.y = y;
  t.size_px = size_px;
  t.align = align;
  t.color = color;
  t.text = std::move(text);
  t.rotation_deg = rotation_deg;
}

void Scene::addFrame(const Viewport& v, float w, Rgb color) {
  const float x0 = v.x - w * 0.5f, y0 = v.y - w * 0.5f;
  const float x1 = v.x + v.width + w * 0.5f, y1 = v.y + v.height + w * 0.5f;
  beginPolyline(w, color);
  addPoint(x0, y0);
  addPoint(x1, y0);
  addPoint(x1, y1);
  addPoint(x0, y1);
  addPoint(x0, y0);
}

Rgb viridis(double t) {
  t = std::clamp(std::isfinite(t) ? t : 0.0, 0.0, 1.0) * (kViridis.size() - 1);
  const auto i = std::min(static_cast<std::size_t>(t), kViridis.size() - 2);
  const double f = t - static_cast<double>(i);
  Rgb out;
  std::uint8_t* dst[3] = {&out.r, &out.g, &out.b};
  for (int k = 0; k < 3; ++k)
    *dst[k] = static_cast<std::uint8_t>(std::lround(255.0 * (kViridis[i][k] * (1 - f) + kViridis[i + 1][k] * f)));
  return out;
}

MarkerShape seriesMarker(std::size_t index) {
  static constexpr MarkerShape kShapes[] = {MarkerShape::Circle,  MarkerShape::Square,       MarkerShape::TriangleUp,
                                            MarkerShape::Diamond, MarkerShape::TriangleDown, MarkerShape::Plus};
  return kShapes[index % std::size(kShapes)];
}

Rgb paletteColor(std::size_t index) {
  static constexpr Rgb kTab10[] = {{31, 119, 180}, {255, 127, 14}, {44, 160, 44},  {214, 39, 40},
                                   {148, 103, 189}, {140, 86, 75},  {227, 119, 194}, {127, 127, 127},
                                   {188, 189, 34},  {23, 190, 207}};
  return kTab10[index % 10];
}

void buildScene(const Snapshot& snapshot, const Layout& layout, int width_px, int height_px, Scene& out) {
  SceneBuilder(snapshot, layout, out).build(width_px, height_px);
}

Scene buildScene(const Snapshot& snapshot, const Layout& layout, int width_px, int height_px) {
  Scene scene;
  buildScene(snapshot, layout, width_px, height_px, scene);
  return scene;
}

}  // namespace swarm::render
