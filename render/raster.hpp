// CPU drawing into an Image: text (stb_truetype), anti-aliased lines, triangles and discs,
// rectangles. Used for the text composited over GL frames and by rasterizeScene (plots, figures).
#pragma once

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "swarm/render/scene.hpp"
#include "swarm/render/snapshot.hpp"

namespace swarm::render {

// UTF-8 to code points (invalid bytes become U+FFFD, drawn as '?').
std::vector<int> decodeUtf8(const std::string& text);

// Glyphs baked once per pixel size: printable ASCII and the symbols plots use (the DejaVu glyphs of
// p-hat's combining circumflex U+0302, the norm bars U+2016, the minus U+2212, sub- and superscript
// digits, a few Greek letters); thread-safe, shared by every renderer.
class Font {
 public:
  static const Font& shared();  // DejaVuSans (or $SWARM_FONT); throws std::runtime_error if unreadable

  // y is the vertical middle of the line (between baseline and cap height); rotation 0 or 90.
  void draw(Image& image, const TextItem& item) const;
  float measure(const std::string& text, float size_px) const;
  // The code points it can draw (others are drawn as '?').
  static const std::vector<int>& codepoints();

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
// Anti-aliased segment of the given width with round ends (pixel centres at +0.5).
void drawLine(Image& image, float x0, float y0, float x1, float y1, float width, Rgb color);
// Anti-aliased filled triangle (4 x 4 samples a pixel).
void fillTriangle(Image& image, const float x[3], const float y[3], Rgb color, float alpha = 1.0f);
// Anti-aliased filled convex polygon (xy pairs).
void fillConvexPolygon(Image& image, const float* xy, int count, Rgb color);
// Anti-aliased filled disc.
void fillDisc(Image& image, float cx, float cy, float radius, Rgb color);
void drawText(Image& image, const TextItem& item);
// Plot text: a string at (x, y) px of the given size and alignment.
void drawLabel(Image& image, float x, float y, float size_px, TextItem::Align align, const std::string& text,
               Rgb color);

// The dashes of a polyline: calls segment(x0, y0, x1, y1) for every drawn piece.
template <class Segment>
void forEachDash(const float* xy, int count, float dash_px, float gap_px, Segment&& segment);

// Round tick values in [lo, hi]: a step of {1, 2, 5} x 10^k giving about `target` intervals.
std::vector<double> niceTicks(double lo, double hi, int target = 4);

// Ticks of a log axis over [lo, hi] (lo > 0): decades labelled 10^k with minor ticks at 2..9 x 10^k
// when the range spans two decades or more; otherwise ticks between decades (1, 2, 5 x 10^k, or
// every 1..9, or finer) labelled as plain numbers, so that any range shows several labels.
struct LogTick {
  double value = 0;
  bool major = true;   // labelled
  int exponent = 0;    // for decade labels (power_of_ten)
  bool power_of_ten = false;
  std::string label;   // plain label when !power_of_ten
};
struct LogAxis {
  double lo = 1, hi = 10;  // the axis range (decades when power_of_ten labels are used)
  std::vector<LogTick> ticks;
};
LogAxis logAxis(double data_lo, double data_hi);

// --- template definitions ------------------------------------------------------------------------

template <class Segment>
void forEachDash(const float* xy, int count, float dash_px, float gap_px, Segment&& segment) {
  const bool dashed = dash_px > 0 && gap_px > 0;
  float phase = 0;  // position in the dash + gap period
  for (int i = 0; i + 1 < count; ++i) {
    const float x0 = xy[2 * i], y0 = xy[2 * i + 1], x1 = xy[2 * i + 2], y1 = xy[2 * i + 3];
    if (!dashed) {
      segment(x0, y0, x1, y1);
      continue;
    }
    const float dx = x1 - x0, dy = y1 - y0, length = std::sqrt(dx * dx + dy * dy);
    float at = 0;
    while (at < length) {
      const float period = dash_px + gap_px;
      const bool on = phase < dash_px;
      const float step = std::min(length - at, on ? dash_px - phase : period - phase);
      if (on) {
        const float a = at / length, b = (at + step) / length;
        segment(x0 + a * dx, y0 + a * dy, x0 + b * dx, y0 + b * dy);
      }
      at += step;
      phase += step;
      if (phase >= period - 1e-4f) phase = 0;
    }
  }
}

}  // namespace swarm::render
