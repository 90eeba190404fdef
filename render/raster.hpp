// CPU drawing into an Image: text (stb_truetype), anti-aliased lines, rectangles. Used for the text
// composited over GL frames and for the software-drawn plots.
#pragma once

#include <functional>

#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "swarm/render/scene.hpp"
#include "swarm/render/snapshot.hpp"

namespace swarm::render {

// Glyphs of printable ASCII baked once per pixel size; thread-safe, shared by every renderer.
class Font {
 public:
  static const Font& shared();  // DejaVuSans (or $SWARM_FONT); throws std::runtime_error if unreadable

  // y is the vertical middle of the line (between baseline and cap height).
  void draw(Image& image, const TextItem& item) const;
  float measure(const std::string& text, float size_px) const;

 private:
  struct Atlas;
  explicit Font(std::vector<unsigned char> ttf);
  const Atlas& atlas(float size_px) const;

  std::vector<unsigned char> ttf_;
  mutable std::mutex mutex_;
  mutable std::map<int, Atlas> atlases_;
};

void fillImage(Image& image, Rgb color);
void fillRect(Image& image, const Viewport& rect, Rgb color);
// Blends `color` into the pixel with coverage alpha in [0, 1].
void blendPixel(Image& image, int x, int y, Rgb color, float alpha);
// Anti-aliased segment of the given width (pixel centres at +0.5).
void drawLine(Image& image, float x0, float y0, float x1, float y1, float width, Rgb color);
void drawText(Image& image, const TextItem& item);
// Plot text: a string at (x, y) px of the given size and alignment.
void drawLabel(Image& image, float x, float y, float size_px, TextItem::Align align, const std::string& text,
               Rgb color);
// "10" with a raised, smaller exponent, right-aligned at x (log-axis tick labels).
void drawPowerOfTen(Image& image, float x, float y, float size_px, int exponent, Rgb color);

// Log-scale y axis of a plot: decades k0..k1 labelled 10^k with a major grid line, minor ticks at
// 2..9 x 10^k (and faint minor grid lines if minor_grid). y_of maps a value to its pixel row.
void drawLogYAxis(Image& image, int k0, int k1, float x0, float x1, const std::function<float(double)>& y_of,
                  float font_px, bool minor_grid, Rgb ink, Rgb grid);

// Round tick values in [lo, hi]: a step of {1, 2, 5} x 10^k giving about `target` intervals.
std::vector<double> niceTicks(double lo, double hi, int target = 4);

}  // namespace swarm::render
