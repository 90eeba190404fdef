// Pieces the scenario suite (issue 5) shares: obstacle layouts, the failure-recovery report and
// reading numbers back from a run's summary.json.
#pragma once

#include <swarm/engine/world_description.hpp>
#include <swarm/scenario/config.hpp>

#include <cstddef>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace swarm::scenario {

// The obstacles of config.obstacle_layout, sized relative to the arena (W x H):
//   none:     nothing;
//   gap-wall: a wall of boxes 0.04 W thick across x = W/2, cut by 3 gaps of gap-width each,
//             centred at y = H/4, H/2, 3H/4;
//   pillars:  discs of radius 0.06 min(W, H) in 3 staggered columns at x = 0.35 W, 0.5 W, 0.65 W
//             (4, 3, 4 discs), so every path across passes between pillars.
std::vector<engine::Obstacle> makeLayoutObstacles(const ScenarioConfig& config);
// Obstacles from a TOML file (obstacle-file PATH): arrays of tables `circle` (center = [x, y], radius),
// `box` (center, half_extents = [hx, hy], angle = rad, optional) and `polygon` (vertices = [[x, y], ...]),
// in metres; each validated like the built-in layouts inside `arena`. InputError names the file,
// the element (`box[1]`), the key and the rule.
std::vector<engine::Obstacle> readObstacleFile(const std::string& path, const engine::Arena& arena);

// Obstacles from an image mask (obstacle-file image:PATH): the image is read as image: targets read it
// (control::readImageLuminance) and stretched over the arena, row 0 at the top (largest y): pixel
// (row r, column c) of a w x h image covers x in [c W/w, (c+1) W/w], y in [H - (r+1) H/h, H - r H/h].
// A pixel whose luminance is below kMaskDarkLuminance is an obstacle. Each row's dark pixels form runs,
// and runs spanning the same columns in consecutive rows merge into one axis-aligned box (a dark
// rectangle gives one box); the boxes are disjoint, ordered by top row then left column, and validated
// like readObstacleFile's. An all-light mask gives none. InputError names the file and the rule for
// a missing, unreadable or non-image file, a mask with no light pixel (no free space), or more than
// kMaxMaskBoxes boxes.
inline constexpr float kMaskDarkLuminance = 0.5f;
inline constexpr std::size_t kMaxMaskBoxes = 10000;
std::vector<engine::Obstacle> readObstacleMask(const std::string& path, const engine::Arena& arena);

// How the error recovers from a failure at fail_time_s, from sampled (t, l2_error).
struct RecoveryReport {
  double l2_before = 0.0;       // last sample before fail_time
  // Largest sample at or after fail_time, and its time; NaN (null in JSON) when there is none.
  double l2_peak_after = std::numeric_limits<double>::quiet_NaN();
  double l2_final = 0.0;        // last sample
  double peak_time_s = std::numeric_limits<double>::quiet_NaN();
  std::optional<double> recovery_time_s;  // from fail_time to the first sample after the peak
                                          // within factor * l2_before; 0 if the error never left
                                          // that band, empty if it never came back
};
RecoveryReport measureRecovery(const std::vector<double>& times_s, const std::vector<double>& l2_error,
                               double fail_time_s, double factor = 1.2);

// The number at "key" in a JSON text (readJsonScalars, jsonNumber): top level first, else nested;
// empty if absent, null or the text is not JSON.
std::optional<double> findJsonNumber(const std::string& json, const std::string& key);

}  // namespace swarm::scenario
