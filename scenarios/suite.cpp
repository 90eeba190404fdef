#include <swarm/scenario/suite.hpp>

#include <swarm/scenario/outputs.hpp>

#include <swarm/common/files.hpp>
#include <swarm/engine/world_description.hpp>

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <optional>

namespace swarm::scenario {

std::vector<engine::Obstacle> makeLayoutObstacles(const ScenarioConfig& c) {
  const double w = c.arena_width_m, h = c.arena_height_m;
  std::vector<engine::Obstacle> obstacles;
  if (c.obstacle_layout == "gap-wall") {
    const double half_thickness = 0.02 * w;
    // Solid pieces between the gaps centred at H/4, H/2, 3H/4 (and the walls).
    std::vector<double> edges = {0.0};
    for (const double centre : {0.25 * h, 0.5 * h, 0.75 * h}) {
      edges.push_back(centre - 0.5 * c.gap_width_m);
      edges.push_back(centre + 0.5 * c.gap_width_m);
    }
    edges.push_back(h);
    for (std::size_t k = 0; k + 1 < edges.size(); k += 2) {
      const double y0 = edges[k], y1 = edges[k + 1];
      if (y1 - y0 <= 0.0) continue;
      obstacles.push_back(engine::BoxObstacle{Vec2(0.5 * w, 0.5 * (y0 + y1)), Vec2(half_thickness, 0.5 * (y1 - y0)), 0.0});
    }
  } else if (c.obstacle_layout == "pillars") {
    const double radius = 0.06 * std::min(w, h);
    const double xs[3] = {0.35 * w, 0.5 * w, 0.65 * w};
    for (int column = 0; column < 3; ++column) {
      const bool staggered = column == 1;
      const int count = staggered ? 3 : 4;
      for (int i = 0; i < count; ++i) {
        const double y = staggered ? h * (i + 1) / 4.0 : h * (i + 0.5) / 4.0;
        obstacles.push_back(engine::CircleObstacle{Vec2(xs[column], y), radius});
      }
    }
  }
  if (!c.obstacle_file.empty()) {
    std::vector<engine::Obstacle> more = readObstacleFile(c.obstacle_file, engine::Arena{w, h});
    obstacles.insert(obstacles.end(), more.begin(), more.end());
  }
  return obstacles;
}

std::vector<engine::Obstacle> readObstacleFile(const std::string& path, const engine::Arena& arena) {
  const std::string what = "obstacle file '" + path + "'";
  const std::string text = readRegularFileOrThrow(path, "obstacle file", 16u << 20);
  toml::table table;
  try {
    table = toml::parse(text, path);
  } catch (const toml::parse_error& error) {
    throw InputError(what + ": line " + std::to_string(error.source().begin.line) + ": " +
                     std::string(error.description()));
  }
  const auto number = [&](const toml::node* node, const std::string& where) {
    const std::optional<double> v = node ? node->value<double>() : std::nullopt;
    if (!v || !std::isfinite(*v)) throw InputError(what + ": " + where + " must be a finite number");
    return *v;
  };
  const auto point = [&](const toml::node* node, const std::string& where) {
    const toml::array* a = node ? node->as_array() : nullptr;
    if (!a || a->size() != 2) throw InputError(what + ": " + where + " must be [x, y] in metres");
    return Vec2(number(a->get(0), where + "[0]"), number(a->get(1), where + "[1]"));
  };
  const auto checkKeys = [&](const toml::table& t, const std::string& element, std::initializer_list<const char*> keys) {
    for (const auto& [key, value] : t) {
      bool known = false;
      for (const char* k : keys) known = known || key.str() == k;
      if (!known) {
        std::string list;
        for (const char* k : keys) list += std::string(list.empty() ? "" : ", ") + k;
        throw InputError(what + ": " + element + ": unknown key '" + std::string(key.str()) + "'; allowed: " + list);
      }
    }
  };
  std::vector<engine::Obstacle> obstacles;
  std::vector<std::string> names;
  for (const auto& [key, value] : table) {
    const std::string kind(key.str());
    if (kind != "circle" && kind != "box" && kind != "polygon")
      throw InputError(what + ": unknown obstacle kind '" + kind + "'; allowed: circle, box, polygon");
    const toml::array* list = value.as_array();
    if (!list) throw InputError(what + ": '" + kind + "' must be a list of tables ([[" + kind + "]])");
    for (std::size_t i = 0; i < list->size(); ++i) {
      const std::string element = kind + "[" + std::to_string(i) + "]";
      const toml::table* t = list->get(i)->as_table();
      if (!t) throw InputError(what + ": " + element + " must be a table");
      if (kind == "circle") {
        checkKeys(*t, element, {"center", "radius"});
        obstacles.push_back(engine::CircleObstacle{point(t->get("center"), element + ".center"),
                                                   number(t->get("radius"), element + ".radius")});
      } else if (kind == "box") {
        checkKeys(*t, element, {"center", "half_extents", "angle"});
        obstacles.push_back(engine::BoxObstacle{point(t->get("center"), element + ".center"),
                                                point(t->get("half_extents"), element + ".half_extents"),
                                                t->get("angle") ? number(t->get("angle"), element + ".angle") : 0.0});
      } else {
        checkKeys(*t, element, {"vertices"});
        const toml::array* v = t->get("vertices") ? t->get("vertices")->as_array() : nullptr;
        if (!v) throw InputError(what + ": " + element + ".vertices must be a list of [x, y]");
        engine::PolygonObstacle polygon;
        for (std::size_t k = 0; k < v->size(); ++k)
          polygon.vertices_m.push_back(point(v->get(k), element + ".vertices[" + std::to_string(k) + "]"));
        obstacles.push_back(std::move(polygon));
      }
      names.push_back(element);
    }
  }
  if (obstacles.empty()) throw InputError(what + ": no obstacles (expected [[circle]], [[box]] or [[polygon]] tables)");
  // Each checked alone by the engine's rules (inside the arena, sizes, convexity).
  for (std::size_t k = 0; k < obstacles.size(); ++k) {
    engine::WorldDescription alone;
    alone.arena = arena;
    alone.obstacles = {obstacles[k]};
    alone.robots = {engine::RobotBody{}};
    try {
      engine::validateDescription(alone);
    } catch (const InputError& e) {
      std::string message = e.what();
      if (const auto at = message.find("obstacles[0]"); at != std::string::npos) message.replace(at, 12, names[k]);
      throw InputError(what + ": " + message);
    }
  }
  return obstacles;
}

RecoveryReport measureRecovery(const std::vector<double>& t, const std::vector<double>& e, double fail_time_s,
                               double factor) {
  RecoveryReport report;
  if (t.empty()) return report;
  const double eps = 1e-9;
  std::size_t first_after = 0;
  while (first_after < t.size() && t[first_after] < fail_time_s - eps) ++first_after;
  report.l2_before = first_after > 0 ? e[first_after - 1] : e.front();
  report.l2_final = e.back();
  std::size_t peak = first_after;
  for (std::size_t k = first_after; k < t.size(); ++k)
    if (e[k] > e[peak]) peak = k;
  if (peak >= t.size()) return report;  // no sample after the failure
  report.l2_peak_after = e[peak];
  report.peak_time_s = t[peak];
  if (report.l2_peak_after <= factor * report.l2_before) {
    report.recovery_time_s = 0.0;  // never left the band
    return report;
  }
  for (std::size_t k = peak; k < t.size(); ++k)
    if (e[k] <= factor * report.l2_before) {
      report.recovery_time_s = t[k] - fail_time_s;
      break;
    }
  return report;
}

std::optional<double> findJsonNumber(const std::string& json, const std::string& key) {
  const auto scalars = readJsonScalars(json);
  if (!scalars) return std::nullopt;
  return jsonNumber(*scalars, key);
}

}  // namespace swarm::scenario
