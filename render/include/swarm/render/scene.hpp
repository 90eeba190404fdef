// Plain-data description of one picture, in pixels: a display list built without GL so it can be
// tested directly, and drawn by three backends alike: the GL renderer (frames, renderer.hpp), the
// CPU rasteriser (plots and figures, rasterizeScene) and the SVG writer (svg.hpp).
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

// A filled convex polygon (obstacles): vertices polygon_points[first .. first + count) (x, y pairs),
// drawn with the triangles; one shape, so no seams between its pieces in any backend.
struct ConvexPolygon {
  int first = 0, count = 0;
  Rgb color;
};

// A line through points[first .. first + count) of Scene::points (x, y pairs), round joins.
struct Polyline {
  int first = 0, count = 0;
  float width = 1;
  Rgb color;
  float dash_px = 0, gap_px = 0;  // dashed when both > 0
};

// A translucent area between two curves over x (an x-monotone shape: a min..max band of a plot):
// samples band_samples[first .. first + count) of (x, y_low, y_high).
struct Band {
  int first = 0, count = 0;
  Rgb color;
  float alpha = 0.16f;
};

enum class MarkerShape { Circle, Square, TriangleUp, Diamond, TriangleDown, Plus };  // Plus: arms r / 3 thick

// A plot marker (curves told apart without colour), centred at (cx, cy), size = its width.
struct Marker {
  float cx = 0, cy = 0, size = 6;
  MarkerShape shape = MarkerShape::Circle;
  Rgb color;
};

struct TextItem {
  float x = 0, y = 0;  // anchor point, pixels
  float size_px = 12;  // pixel height of the font (ascent to descent)
  enum class Align { Left, Center, Right } align = Align::Left;
  Rgb color;
  std::string text;   // UTF-8
  // 0, or 90: the text reads bottom to top (a y-axis label); (x, y) is then the anchor on the
  // rotated baseline's middle line, and Align runs along the text (Left = starts at y, going up).
  int rotation_deg = 0;
};

// Drawn in this order: rects, heat maps, bands, triangles and polygons, polylines, discs, markers, text.
struct Scene {
  int width = 0, height = 0;
  Rgb background{255, 255, 255};
  std::vector<PanelView> panels;
  std::vector<FilledRect> rects;
  std::vector<HeatMap> heat_maps;
  std::vector<Band> bands;
  std::vector<float> band_samples;
  std::vector<Triangle> triangles;
  std::vector<ConvexPolygon> polygons;
  std::vector<float> polygon_points;
  std::vector<Polyline> polylines;
  std::vector<float> points;
  std::vector<Disc> discs;
  std::vector<Marker> markers;
  std::vector<TextItem> texts;

  void clear();  // keeps capacity, so a reused Scene does not reallocate per frame

  // Builders.
  void addLine(float x0, float y0, float x1, float y1, float width, Rgb color, float dash_px = 0, float gap_px = 0);
  // Starts a polyline; append its points with addPoint.
  Polyline& beginPolyline(float width, Rgb color, float dash_px = 0, float gap_px = 0);
  void addPoint(float x, float y);
  void addPolygon(const float* xy, int count, Rgb color);
  void addText(float x, float y, float size_px, TextItem::Align align, std::string text, Rgb color,
               int rotation_deg = 0);
  // A rectangle's outline, drawn just outside it so that it never covers what it frames.
  void addFrame(const Viewport& v, float width, Rgb color);
};

Scene buildScene(const Snapshot& snapshot, const Layout& layout, int width_px, int height_px);
// Same, into an existing scene (reuses its buffers).
void buildScene(const Snapshot& snapshot, const Layout& layout, int width_px, int height_px, Scene& out);

// The cells (pixels) the panels of `layout` take in a frame of this size: the grid as given, or for
// auto and focus layouts the arrangement chosen for the frame's aspect ratio (layout.hpp).
std::vector<Viewport> arrangePanels(const Layout& layout, int width_px, int height_px, double arena_aspect);

// Draws a scene on the CPU (no GL): anti-aliased lines, triangles and discs, text. out is resized.
void rasterizeScene(const Scene& scene, Image& out);
Image rasterizeScene(const Scene& scene);

// Colour maps (exposed for tests and legends).
Rgb viridis(double t);                 // t in [0, 1], clamped
Rgb paletteColor(std::size_t index);   // fixed categorical palette (tab10)
// The index-th series' marker: the six shapes in turn, so that six series in a row, and series five
// apart (which share a dash pattern), differ in shape.
MarkerShape seriesMarker(std::size_t index);
inline const Rgb kNoDataColor{235, 235, 235};

}  // namespace swarm::render
