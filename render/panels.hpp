// What the frames (scene.cpp) and the paper figure (figure.cpp) draw alike inside a panel: the
// swarm, heat maps, the field's arrows, obstacles, axis ticks in metres, colour bars and the arrow
// legend. Private to render/.
#pragma once

#include <string>

#include "swarm/render/layout.hpp"
#include "swarm/render/scene.hpp"
#include "swarm/render/snapshot.hpp"

namespace swarm::render {

inline constexpr Rgb kInk{30, 30, 30};
inline constexpr Rgb kBorder{60, 60, 60};
inline constexpr Rgb kGridLine{225, 225, 225};
inline constexpr Rgb kPlotBackground{255, 255, 255};
inline constexpr Rgb kObstacle{150, 150, 150};
inline constexpr Rgb kObstacleEdge{90, 90, 90};
inline constexpr Rgb kLink{205, 215, 230};  // communication links
inline constexpr Rgb kChosen{220, 40, 40};  // the robot of the local-estimate panel
inline constexpr Rgb kHeading{20, 20, 20};  // heading ticks
inline constexpr Rgb kArrow{25, 35, 110};
inline constexpr Rgb kBanner{242, 242, 242};

// Sizes of one picture's type and lines (px); everything else scales with font_px.
struct Style {
  float font_px = 12;   // labels, ticks, captions
  float title_px = 14;  // panel titles
  float line_px = 1;    // frames, ticks
  int tick_target = 4;  // about this many tick intervals along an arena side
};
Style styleForFont(float font_px);

// Maps arena metres into a plot viewport (y up in metres, down in pixels).
struct ArenaMap {
  Viewport plot;
  double scale = 1;  // px per metre
  double width_m = 1, height_m = 1;
  float x(double xm) const { return static_cast<float>(plot.x + xm * scale); }
  float y(double ym) const { return static_cast<float>(plot.y + plot.height - ym * scale); }
};
// The largest viewport with the arena's aspect ratio inside `area`, centred.
ArenaMap fitArena(const Viewport& area, double width_m, double height_m);

std::string formatValue(const char* format, double value);

Rgb speedColor(double t);  // viridis without its palest yellow (robots on white)

// Obstacles as grey shapes with a dark edge (over heat maps too).
void addObstacles(Scene& scene, const Snapshot& snapshot, const ArenaMap& map, const Style& style);
// Robots as discs to scale (never thinner than ~1.5 px), coloured by |velocity target| on
// [0, speed_max] (or by a palette); the communication links under them; the local robot marked.
void addSwarm(Scene& scene, const Snapshot& snapshot, const ArenaMap& map, const Style& style,
              Layout::RobotColoring coloring, double speed_max_m_per_s);
// A grid field as a heat map on [0, vmax] (viridis), row ny-1 at the top.
void addHeatMap(Scene& scene, const GridField& field, const ArenaMap& map, double vmax);

// The field's arrows on a subsampled grid (about 20 across, at cell centres): arrow_speed_m_per_s is
// drawn one arrow step long, longer arrows are capped at 1.3 steps and shortened where they would
// leave the arena. Returns false (drawing nothing) when the field is missing.
bool addArrows(Scene& scene, const Snapshot& snapshot, const ArenaMap& map, const Style& style,
               double arrow_speed_m_per_s);
// The arrow step (m) of a field of nx x ny cells on this arena.
double arrowStep_m(int nx, int ny, double width_m, double height_m);
// The 95th percentile of the speeds at the arrow positions (m/s), 0 without a field: the scale a
// single frame would choose for itself.
double arrowReferenceSpeed(const GridField& vx, const GridField& vy);
// The largest |velocity target| of the snapshot (m/s).
double maxTargetSpeed(const Snapshot& snapshot);

// Tick marks around the plot every nice step in metres; numbers on the bottom (label_x) and left
// (label_y) sides.
void addArenaTicks(Scene& scene, const ArenaMap& map, const Style& style, bool label_x, bool label_y);
// A vertical colour bar over `bar` (0 at the bottom), numbered ticks at its right, a unit above it.
void addColorBar(Scene& scene, const Viewport& bar, double vmax, const std::string& unit, Rgb (*colormap)(double),
                 const Style& style);
// The field's legend: a reference arrow of length_px from (x, y) to the right, with its speed under it.
void addArrowLegend(Scene& scene, float x, float y, float length_px, const std::string& label, const Style& style);
// One arrow from (x0, y0) in direction (ux, uy) (unit, pixels) of length len (px), head of head px.
void addArrow(Scene& scene, float x0, float y0, float ux, float uy, float len, float head, float width, Rgb color);

}  // namespace swarm::render
