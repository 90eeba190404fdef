// Plain-data description of one frame, in pixels; built without GL so it can be tested directly.
// Pixel coordinates: x right, y DOWN, origin at the top-left corner of the image (like Image rows).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "swarm/render/layout.hpp"
#include "swarm/render/snapshot.hpp"

namespace swarm::render {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb&) const = default;
};

struct Viewport {
  int x = 0, y = 0, width = 0, height = 0;  // top-left corner and size, pixels
  bool overlaps(const Viewport& o) const {
    return x < o.x + o.width && o.x < x + width && y < o.y + o.height && o.y < y + height;
  }
};

struct PanelView {
  Panel panel = Panel::Swarm;
  Viewport cell;  // the grid cell the panel owns (title, plot, colour bar)
  Viewport plot;  // where the arena is drawn; keeps the arena's aspect ratio
  bool has_data = true;
  double meters_to_px = 1;  // plot scale (same in x and y)
};

struct FilledRect {
  Viewport rect;
  Rgb color;
};

struct Disc {
  float cx = 0, cy = 0, radius = 0;  // pixels
  Rgb color;
};

// Cell colours of a grid, drawn over `rect` with nearest-neighbour sampling.
struct HeatMap {
  Viewport rect;
  int nx = 0, ny = 0;
  std::vector<Rgb> cells;  // ny x nx, row 0 = TOP row on screen (= largest y of the grid)
};

struct Triangle {
  float x[3] = {0, 0, 0}, y[3] = {0, 0, 0};
  Rgb color;
};

struct TextItem {
  float x = 0, y = 0;  // anchor point, pixels
  float size_px = 12;  // pixel height of the font
  enum class Align { Left, Center, Right } align = Align::Left;
  Rgb color;
  std::string text;
};

// Drawn in this order: rects, heat maps, triangles (lines, arrows, polygons), discs, text.
struct Scene {
  int width = 0, height = 0;
  Rgb background{255, 255, 255};
  std::vector<PanelView> panels;
  std::vector<FilledRect> rects;
  std::vector<HeatMap> heat_maps;
  std::vector<Triangle> triangles;
  std::vector<Disc> discs;
  std::vector<TextItem> texts;

  void clear();  // keeps capacity, so a reused Scene does not reallocate per frame
};

Scene buildScene(const Snapshot& snapshot, const Layout& layout, int width_px, int height_px);
// Same, into an existing scene (reuses its buffers).
void buildScene(const Snapshot& snapshot, const Layout& layout, int width_px, int height_px, Scene& out);

// Colour maps (exposed for tests and legends).
Rgb viridis(double t);                 // t in [0, 1], clamped
Rgb paletteColor(std::size_t index);   // fixed categorical palette (tab10)
inline const Rgb kNoDataColor{235, 235, 235};

}  // namespace swarm::render
