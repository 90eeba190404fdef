#include <swarm/scenario/config.hpp>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include <toml++/toml.h>

namespace swarm::scenario {
namespace {

std::string formatDouble(double value) {
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.17g", value);
  std::string text = buffer;
  // Shortest representation that round-trips, for readable TOML.
  for (int precision = 1; precision < 17; ++precision) {
    std::snprintf(buffer, sizeof buffer, "%.*g", precision, value);
    const bool plain_range = std::abs(value) >= 1e-5 && std::abs(value) < 1e15;
    if (plain_range && std::strchr(buffer, 'e') != nullptr) continue;  // 30, not 3e+01
    if (std::strtod(buffer, nullptr) == value) {
      text = buffer;
      break;
    }
  }
  if (text.find_first_of(".eE") == std::string::npos) text += ".0";
  return text;
}

// For messages: 0 rather than 0.0.
std::string formatShort(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", value);
  return buffer;
}

std::string quoteToml(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    const auto byte = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (byte < 0x20 || byte == 0x7F) {  // control characters are not allowed raw in a TOML string
      char escape[8];
      std::snprintf(escape, sizeof escape, "\\u%04X", byte);
      out += escape;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

std::string trim(const std::string& text) {
  const auto begin = text.find_first_not_of(" \t");
  if (begin == std::string::npos) return "";
  const auto end = text.find_last_not_of(" \t");
  return text.substr(begin, end - begin + 1);
}

double parseDoubleText(const std::string& raw, bool allow_inf, const std::string& allowed) {
  const std::string text = trim(raw);
  if (text == "inf" || text == "+inf" || text == "infinity") {
    if (allow_inf) return std::numeric_limits<double>::infinity();
    throw InputError("infinity is not allowed; allowed: " + allowed);
  }
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE)
    throw InputError("not a number; allowed: " + allowed);
  if (!std::isfinite(value)) throw InputError("not a finite number; allowed: " + allowed);
  return value;
}

long long parseIntegerText(const std::string& raw, const std::string& allowed) {
  const std::string text = trim(raw);
  long long value = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc() || ptr != text.data() + text.size())
    throw InputError("not an integer; allowed: " + allowed);
  return value;
}

// Range over [lo, hi]; lo_open / hi_open exclude the end.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;
  bool allow_inf = false;

  std::string describe() const {
    std::string lo_text = std::isinf(lo) ? "" : (lo_open ? "> " : ">= ") + formatShort(lo);
    std::string hi_text = std::isinf(hi) ? "" : (hi_open ? "< " : "<= ") + formatShort(hi);
    std::string text = lo_text;
    if (!hi_text.empty()) text += (text.empty() ? "" : " and ") + hi_text;
    if (allow_inf) text += (text.empty() ? "" : ", ") + std::string("or inf");
    return text.empty() ? "any finite number" : text;
  }
  bool contains(double v) const {
    if (std::isinf(v)) return allow_inf && v > 0;
    if (lo_open ? v <= lo : v < lo) return false;
    if (hi_open ? v >= hi : v > hi) return false;
    return true;
  }
};

Range positive(bool allow_inf = false) { return Range{0, std::numeric_limits<double>::infinity(), true, false, allow_inf}; }
Range nonNegative() { return Range{0, std::numeric_limits<double>::infinity(), false, false, false}; }
Range between(double lo, double hi) { return Range{lo, hi, false, false, false}; }

ParameterSpec doubleParam(std::string name, std::string unit, std::string help,
                          double ScenarioConfig::*member, Range range) {
  ParameterSpec spec;
  spec.name = std::move(name);
  spec.unit = std::move(unit);
  spec.help = std::move(help);
  spec.allowed = range.describe();
  spec.parse = [member, range, allowed = spec.allowed](ScenarioConfig& c, const std::string& text) {
    const double value = parseDoubleText(text, range.allow_inf, allowed);
    if (!range.contains(value)) throw InputError("out of range; allowed: " + allowed);
    c.*member = value;
  };
  spec.format = [member](const ScenarioConfig& c) { return formatDouble(c.*member); };
  return spec;
}

template <class Int>
ParameterSpec intParam(std::string name, std::string unit, std::string help, Int ScenarioConfig::*member,
                       long long lo, long long hi) {
  ParameterSpec spec;
  spec.name = std::move(name);
  spec.unit = std::move(unit);
  spec.help = std::move(help);
  spec.allowed = "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  spec.parse = [member, lo, hi, allowed = spec.allowed](ScenarioConfig& c, const std::string& text) {
    const long long value = parseIntegerText(text, allowed);
    if (value < lo || value > hi) throw InputError("out of range; allowed: " + allowed);
    c.*member = static_cast<Int>(value);
  };
  spec.format = [member](const ScenarioConfig& c) { return std::to_string(c.*member); };
  return spec;
}

ParameterSpec stringParam(std::string name, std::string help, std::string ScenarioConfig::*member,
                          std::string allowed, bool may_be_empty) {
  ParameterSpec spec;
  spec.name = std::move(name);
  spec.help = std::move(help);
  spec.allowed = std::move(allowed);
  spec.parse = [member, may_be_empty, allowed = spec.allowed](ScenarioConfig& c, const std::string& text) {
    if (!may_be_empty && trim(text).empty()) throw InputError("empty; allowed: " + allowed);
    c.*member = trim(text);
  };
  spec.format = [member](const ScenarioConfig& c) { return quoteToml(c.*member); };
  return spec;
}

ParameterSpec switchParam(std::string name, std::string help, bool ScenarioConfig::*member) {
  ParameterSpec spec;
  spec.name = std::move(name);
  spec.help = std::move(help);
  spec.allowed = "true or false";
  spec.is_switch = true;
  spec.parse = [member](ScenarioConfig& c, const std::string& text) {
    const std::string t = trim(text);
    if (t == "true" || t == "1" || t == "on" || t == "yes") c.*member = true;
    else if (t == "false" || t == "0" || t == "off" || t == "no") c.*member = false;
    else throw InputError("not a boolean; allowed: true or false");
  };
  spec.format = [member](const ScenarioConfig& c) { return std::string(c.*member ? "true" : "false"); };
  return spec;
}

// An enum parameter spelled by names; `noun` words the error ("unknown mode; allowed: a or b").
template <class Enum>
ParameterSpec enumParam(std::string name, std::string help, Enum ScenarioConfig::*member, std::string noun,
                        std::vector<std::pair<std::string, Enum>> names) {
  ParameterSpec spec;
  spec.name = std::move(name);
  spec.help = std::move(help);
  for (std::size_t i = 0; i < names.size(); ++i)
    spec.allowed += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i].first;
  spec.parse = [member, names, noun = std::move(noun), allowed = spec.allowed](ScenarioConfig& c,
                                                                                const std::string& text) {
    for (const auto& [spelling, value] : names)
      if (trim(text) == spelling) {
        c.*member = value;
        return;
      }
    throw InputError("unknown " + noun + "; allowed: " + allowed);
  };
  spec.format = [member, names](const ScenarioConfig& c) {
    for (const auto& [spelling, value] : names)
      if (c.*member == value) return quoteToml(spelling);
    return quoteToml("?");
  };
  return spec;
}

// A string parameter with a fixed set of values.
ParameterSpec choiceParam(std::string name, std::string help, std::string ScenarioConfig::*member,
                          std::vector<std::string> choices) {
  std::string allowed;
  for (const auto& choice : choices) allowed += (allowed.empty() ? "" : " | ") + choice;
  ParameterSpec spec = stringParam(std::move(name), std::move(help), member, allowed, false);
  spec.parse = [member, choices, allowed](ScenarioConfig& c, const std::string& text) {
    const std::string value = trim(text);
    if (std::find(choices.begin(), choices.end(), value) == choices.end())
      throw InputError("unknown value; allowed: " + allowed);
    c.*member = value;
  };
  return spec;
}

// "AxB" or "A" (square), both positive integers within [lo, hi].
std::pair<int, int> parsePairText(const std::string& raw, long long lo, long long hi, const std::string& allowed) {
  const std::string text = trim(raw);
  const auto x = text.find_first_of("xX");
  const long long a = parseIntegerText(x == std::string::npos ? text : text.substr(0, x), allowed);
  const long long b = x == std::string::npos ? a : parseIntegerText(text.substr(x + 1), allowed);
  if (a < lo || a > hi || b < lo || b > hi) throw InputError("out of range; allowed: " + allowed);
  return {static_cast<int>(a), static_cast<int>(b)};
}

std::vector<ParameterSpec> buildSpecs() {
  using C = ScenarioConfig;
  std::vector<ParameterSpec> specs;
  specs.push_back(intParam("robots", "", "number of robots N", &C::robots, 1, 2'000'000'000));
  specs.push_back(doubleParam("radius", "m", "robot disc radius", &C::radius_m, positive()));
  specs.push_back(doubleParam("mass", "kg", "robot mass", &C::mass_kg, positive()));
  specs.push_back(doubleParam("friction", "", "Coulomb friction coefficient", &C::friction, between(0, 10)));
  specs.push_back(doubleParam("restitution", "", "coefficient of restitution", &C::restitution, between(0, 1)));
  specs.push_back(stringParam("initial", "initial distribution (target-spec grammar)", &C::initial,
                              "a target spec such as uniform, two-blobs, ring, image:PATH", false));
  specs.push_back(doubleParam("radius-b", "m", "radius of the second robot type (mixed swarms)", &C::radius_b_m,
                              positive()));
  specs.push_back(doubleParam("mass-b", "kg", "mass of the second robot type", &C::mass_b_kg, positive()));
  specs.push_back(doubleParam("fraction-b", "", "fraction of robots of the second type (0 = one type)",
                              &C::fraction_b, between(0, 1)));
  specs.push_back(doubleParam("arena-width", "m", "arena extent in x", &C::arena_width_m, positive()));
  specs.push_back(doubleParam("arena-height", "m", "arena extent in y", &C::arena_height_m, positive()));
  specs.push_back(choiceParam("obstacle-layout",
                              "static obstacles: none, gap-wall (a wall of boxes across x = W/2 with 3 gaps), "
                              "pillars (3 staggered columns of discs)",
                              &C::obstacle_layout, {"none", "gap-wall", "pillars"}));
  specs.push_back(doubleParam("gap-width", "m", "width of each gap of the gap-wall", &C::gap_width_m, positive()));
  specs.push_back(doubleParam("duration", "s", "simulated time", &C::duration_s, positive()));
  specs.push_back(doubleParam("dt", "s", "control period", &C::dt_s, positive()));
  specs.push_back(intParam("substeps", "", "physics substeps per control period", &C::substeps, 1, 1000));
  specs.push_back(doubleParam("sample-interval", "s", "metrics/trajectory/fields sampling period",
                              &C::sample_interval_s, positive()));
  specs.push_back(intParam("seed", "", "random seed (same seed, same run)", &C::seed, 0,
                           std::numeric_limits<long long>::max()));

  specs.push_back(enumParam("physics", "box2d: disc robots with collisions; ideal: the paper's point-robot model",
                            &C::physics, "mode", {{"box2d", PhysicsMode::Box2d}, {"ideal", PhysicsMode::Ideal}}));
  specs.push_back(enumParam("controller", "feedback: the paper's law; none: zero velocity targets (open loop)",
                            &C::controller, "controller",
                            {{"feedback", ControllerMode::Feedback}, {"none", ControllerMode::None}}));

  specs.push_back(doubleParam("alpha", "m^2/s", "feedback diffusivity alpha", &C::alpha_m2_per_s, positive()));
  specs.push_back(doubleParam("sigma", "m^2/s", "robot diffusion sigma (actuator noise)", &C::sigma_m2_per_s,
                              nonNegative()));
  specs.push_back(doubleParam("bandwidth", "m", "KDE bandwidth h", &C::bandwidth_m, positive()));

  ParameterSpec grid;
  grid.name = "grid";
  grid.help = "density grid, G (square) or GxH cells";
  grid.allowed = "G or GxH with integers in [2, 4096]";
  grid.parse = [allowed = grid.allowed](C& c, const std::string& text) {
    std::tie(c.grid_nx, c.grid_ny) = parsePairText(text, 2, 4096, allowed);
  };
  grid.format = [](const C& c) { return quoteToml(std::to_string(c.grid_nx) + "x" + std::to_string(c.grid_ny)); };
  specs.push_back(grid);

  specs.push_back(doubleParam("max-speed", "m/s", "speed limit on velocity targets", &C::max_speed_m_per_s,
                              positive(true)));
  specs.push_back(stringParam("target", "target density p_star spec", &C::target,
                              "uniform, two-blobs, ring, cosine:KX,KY,AMP, image:PATH, text:WORD, ...", false));
  specs.push_back(doubleParam("target-smoothing", "m", "Gaussian blur std applied to the target",
                              &C::target_smoothing_m, nonNegative()));
  specs.push_back(doubleParam("target-floor", "", "target floor, as a fraction of the uniform density",
                              &C::target_floor, Range{0, 1, true, false, false}));
  specs.push_back(switchParam("feasible-target",
                              "cap p_star at the hexagonal packing limit 0.9069 / (N pi r^2), excess mass "
                              "water-filled into the other cells",
                              &C::feasible_target));
  ParameterSpec targets = stringParam("targets", "relay: target sequence SPEC@T,SPEC@T,... (T in s, first 0); "
                                      "empty = the fixed `target`", &C::targets,
                                      "empty or SPEC@T,... with T ascending from 0, e.g. two-blobs@0,ring@10", true);
  targets.parse = [](C& c, const std::string& text) {
    if (!trim(text).empty()) parseTargetSequence(text);
    c.targets = trim(text);
  };
  specs.push_back(targets);
  specs.push_back(doubleParam("moving-blob-period", "s",
                              "> 0: the target is a Gaussian blob circling the arena centre once per period "
                              "(radius 0.3 min(W, H)); 0 = off", &C::moving_blob_period_s, nonNegative()));
  specs.push_back(doubleParam("moving-blob-std", "m", "standard deviation of the moving blob", &C::moving_blob_std_m,
                              positive()));
  specs.push_back(doubleParam("kp", "1/s", "PD tracker proportional gain", &C::kp_per_s, positive()));
  specs.push_back(doubleParam("kd", "", "PD tracker derivative gain", &C::kd, between(0, 0.99)));
  specs.push_back(doubleParam("max-accel", "m/s^2", "tracker force limit per unit mass", &C::max_accel_m_per_s2,
                              positive(true)));
  specs.push_back(intParam("velocity-iterations", "", "Box2D velocity iterations", &C::velocity_iterations, 1, 100));
  specs.push_back(intParam("position-iterations", "", "Box2D position iterations", &C::position_iterations, 1, 100));

  specs.push_back(doubleParam("fail-fraction", "", "fraction of robots that stop responding at fail-time",
                              &C::fail_fraction, between(0, 1)));
  specs.push_back(doubleParam("fail-time", "s", "time at which the failing robots stop", &C::fail_time_s,
                              nonNegative()));
  specs.push_back(enumParam("fail-mode",
                            "obstacle: failed robots become static and still count in the estimate; vanish: static and "
                            "left out of the estimate",
                            &C::fail_mode, "mode", {{"obstacle", FailMode::Obstacle}, {"vanish", FailMode::Vanish}}));

  specs.push_back(stringParam("out", "output directory (default out/<scenario>)", &C::out_dir, "a directory path",
                              true));
  specs.push_back(switchParam("trajectory", "write trajectory.csv (t,id,x,y,vx,vy)", &C::trajectory));
  specs.push_back(switchParam("fields", "write fields/*.npy (p_hat, p_star, vx, vy)", &C::fields));
  specs.push_back(switchParam("frames", "write frames/frame_%06d.png", &C::frames));
  specs.push_back(switchParam("video", "write video.mp4 (needs ffmpeg)", &C::video));
  specs.push_back(doubleParam("fps", "1/s", "frames per simulated second", &C::fps, Range{0, 1000, true, false, false}));

  ParameterSpec size;
  size.name = "size";
  size.unit = "px";
  size.help = "frame size WxH";
  size.allowed = "WxH with even integers in [16, 7680]";
  size.parse = [allowed = size.allowed](C& c, const std::string& text) {
    const auto [w, h] = parsePairText(text, 16, 7680, allowed);
    if (w % 2 != 0 || h % 2 != 0) throw InputError("odd size (H.264 needs even); allowed: " + allowed);
    c.frame_width_px = w;
    c.frame_height_px = h;
  };
  size.format = [](const C& c) {
    return quoteToml(std::to_string(c.frame_width_px) + "x" + std::to_string(c.frame_height_px));
  };
  specs.push_back(size);

  specs.push_back(stringParam("layout", "frame panels: swarm,density,target,field ('/' starts a row)", &C::layout,
                              "comma-separated panels swarm, density, target, field", false));

  ParameterSpec figure;
  figure.name = "figure-times";
  figure.unit = "s";
  figure.help = "times of the Fig. 2-style snapshot figure, e.g. 0,2,5,20";
  figure.allowed = "comma-separated non-negative times";
  figure.parse = [allowed = figure.allowed](C& c, const std::string& text) {
    std::vector<double> times;
    std::stringstream stream(text);
    std::string item;
    while (std::getline(stream, item, ',')) {
      if (trim(item).empty()) continue;
      const double t = parseDoubleText(item, false, allowed);
      if (t < 0) throw InputError("negative time; allowed: " + allowed);
      times.push_back(t);
    }
    std::sort(times.begin(), times.end());
    c.figure_times_s = times;
  };
  figure.format = [](const C& c) {
    std::string text;
    for (double t : c.figure_times_s) text += (text.empty() ? "" : ",") + formatDouble(t);
    return quoteToml(text);
  };
  specs.push_back(figure);

  specs.push_back(switchParam("quiet", "no progress line", &C::quiet));
  return specs;
}

double physicalMemoryBytes() {
  return static_cast<double>(::sysconf(_SC_PHYS_PAGES)) * static_cast<double>(::sysconf(_SC_PAGE_SIZE));
}

std::string formatGib(double bytes) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.1f", bytes / (1024.0 * 1024.0 * 1024.0));
  return buffer;
}

std::string normaliseName(std::string name) {
  std::replace(name.begin(), name.end(), '_', '-');
  return name;
}

std::size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

std::string tomlNodeText(const toml::node& node, const std::string& where) {
  if (auto s = node.as_string()) return s->get();
  if (auto i = node.as_integer()) return std::to_string(i->get());
  if (auto f = node.as_floating_point()) return formatDouble(f->get());
  if (auto b = node.as_boolean()) return b->get() ? "true" : "false";
  if (auto a = node.as_array()) {
    std::string text;
    for (const auto& item : *a) text += (text.empty() ? "" : ",") + tomlNodeText(item, where);
    return text;
  }
  throw InputError(where + ": unsupported value type (tables are not parameters)");
}

}  // namespace

std::vector<TargetSwitch> parseTargetSequence(const std::string& text) {
  const auto fail = [&](const std::string& why) {
    return InputError("target sequence '" + text + "': " + why +
                      " (expected SPEC@T,SPEC@T,... with times in s, the first 0, strictly ascending)");
  };
  std::vector<TargetSwitch> sequence;
  std::string pending;  // spec pieces up to the next '@' (specs may hold commas)
  std::stringstream stream(text);
  for (std::string item; std::getline(stream, item, ',');) {
    pending += (pending.empty() ? "" : ",") + item;
    const auto at = pending.rfind('@');
    if (at == std::string::npos) continue;
    TargetSwitch entry;
    entry.spec = trim(pending.substr(0, at));
    const std::string time_text = trim(pending.substr(at + 1));
    pending.clear();
    if (entry.spec.empty()) throw fail("empty spec before '@" + time_text + "'");
    try {
      entry.time_s = parseDoubleText(time_text, false, "a time >= 0");
    } catch (const InputError&) {
      throw fail("time '" + time_text + "' of '" + entry.spec + "' is not a number");
    }
    if (entry.time_s < 0) throw fail("negative time " + time_text);
    if (sequence.empty() && entry.time_s != 0.0) throw fail("the first target must start at 0, not " + time_text);
    if (!sequence.empty() && entry.time_s <= sequence.back().time_s)
      throw fail("time " + time_text + " of '" + entry.spec + "' is not after " + formatShort(sequence.back().time_s));
    sequence.push_back(entry);
  }
  if (!trim(pending).empty()) throw fail("'" + trim(pending) + "' has no '@TIME'");
  if (sequence.empty()) throw fail("no targets");
  return sequence;
}

bool isRobotTypeB(int index, double fraction_b) {
  return std::floor((index + 1) * fraction_b + 0.5) > std::floor(index * fraction_b + 0.5);
}

int robotsOfTypeB(int robots, double fraction_b) {
  return static_cast<int>(std::floor(robots * fraction_b + 0.5));
}

const std::vector<ParameterSpec>& parameterSpecs() {
  static const std::vector<ParameterSpec> specs = buildSpecs();
  return specs;
}

const ParameterSpec* findParameter(const std::string& name) {
  const std::string key = normaliseName(name);
  for (const auto& spec : parameterSpecs())
    if (spec.name == key) return &spec;
  return nullptr;
}

std::string suggestParameter(const std::string& unknown_name) {
  const std::string key = normaliseName(unknown_name);
  std::size_t best = std::string::npos;
  std::string best_name;
  for (const auto& spec : parameterSpecs()) {
    const std::size_t d = editDistance(key, spec.name);
    if (d < best) {
      best = d;
      best_name = spec.name;
    }
  }
  if (best_name.empty() || best > std::max<std::size_t>(2, key.size() / 3)) return "";
  return "did you mean '" + best_name + "'?";
}

void setParameter(ScenarioConfig& config, const std::string& name, const std::string& value,
                  const std::string& source) {
  const ParameterSpec* spec = findParameter(name);
  if (spec == nullptr) {
    const std::string hint = suggestParameter(name);
    throw InputError(source + ": unknown parameter '" + name + "'" + (hint.empty() ? "" : " (" + hint + ")"));
  }
  try {
    spec->parse(config, value);
  } catch (const InputError& error) {
    throw InputError(source + ": " + spec->name + " = '" + value + "'" +
                     (spec->unit.empty() ? "" : " " + spec->unit) + ": " + error.what());
  }
}

void applyConfigFile(ScenarioConfig& config, const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw InputError("config file '" + path + "': cannot be opened");
  std::ostringstream text;
  text << file.rdbuf();
  applyConfigText(config, text.str(), path);
}

void applyConfigText(ScenarioConfig& config, const std::string& text, const std::string& source_name) {
  toml::table table;
  try {
    table = toml::parse(text, source_name);
  } catch (const toml::parse_error& error) {
    const auto& where = error.source().begin;
    throw InputError("config file '" + source_name + "', line " + std::to_string(where.line) + ", column " +
                     std::to_string(where.column) + ": " + std::string(error.description()));
  }
  for (const auto& [key, node] : table) {
    const std::string name(key.str());
    const std::string where = "config file '" + source_name + "'";
    setParameter(config, name, tomlNodeText(node, where + ": key '" + name + "'"), where);
  }
}

std::string formatConfigToml(const ScenarioConfig& config) {
  std::string text = "# swarmfield scenario '" + config.scenario + "': every parameter, resolved\n";
  for (const auto& spec : parameterSpecs()) {
    std::string line = spec.name + " = " + spec.format(config);
    line.resize(std::max<std::size_t>(line.size(), 40), ' ');
    text += line + " # " + spec.help + (spec.unit.empty() ? "" : " [" + spec.unit + "]") + "\n";
  }
  return text;
}

std::vector<std::string> validateConfig(const ScenarioConfig& c) {
  std::vector<std::string> warnings;
  const double min_extent = std::min(c.arena_width_m, c.arena_height_m);
  if (2.0 * c.radius_m >= min_extent)
    throw InputError("radius = " + formatDouble(c.radius_m) + " m: a robot's diameter must be smaller than the arena (" +
                     formatDouble(min_extent) + " m)");
  if (c.fraction_b > 0.0 && 2.0 * c.radius_b_m >= min_extent)
    throw InputError("radius-b = " + formatDouble(c.radius_b_m) + " m: a robot's diameter must be smaller than the arena (" +
                     formatDouble(min_extent) + " m)");
  if (c.obstacle_layout == "gap-wall" && c.gap_width_m <= 2.0 * std::max(c.radius_m, c.fraction_b > 0 ? c.radius_b_m : 0.0))
    warnings.push_back("gap-width = " + formatDouble(c.gap_width_m) +
                       " m is not wider than a robot: no robot can pass the wall");
  if (c.obstacle_layout == "gap-wall" && 3.0 * c.gap_width_m >= c.arena_height_m)
    throw InputError("gap-width = " + formatDouble(c.gap_width_m) + " m: three gaps must fit in arena-height = " +
                     formatDouble(c.arena_height_m) + " m");
  if (!c.targets.empty()) {
    const auto sequence = parseTargetSequence(c.targets);
    if (c.moving_blob_period_s > 0.0)
      throw InputError("targets and moving-blob-period are both set: choose a target sequence or a moving blob");
    if (sequence.back().time_s >= c.duration_s)
      warnings.push_back("targets: the switch at " + formatDouble(sequence.back().time_s) +
                         " s is not before the end of the run (duration = " + formatDouble(c.duration_s) + " s)");
  }
  if (c.fail_fraction > 0.0 && c.fail_time_s >= c.duration_s)
    warnings.push_back("fail-time = " + formatDouble(c.fail_time_s) + " s is not before the end of the run (duration = " +
                       formatDouble(c.duration_s) + " s): no robot fails");
  if (c.dt_s > c.duration_s)
    throw InputError("dt = " + formatDouble(c.dt_s) + " s is longer than duration = " + formatDouble(c.duration_s) +
                     " s");
  const double cell = std::min(c.arena_width_m / c.grid_nx, c.arena_height_m / c.grid_ny);
  if (c.bandwidth_m < cell)
    warnings.push_back("bandwidth = " + formatDouble(c.bandwidth_m) + " m is smaller than one grid cell (" +
                       formatDouble(cell) + " m): the density estimate will be spiky");
  // Memory before allocation: the loop's state holds ~25 doubles a robot; a Box2D body with its
  // fixture, broad-phase proxy and contacts takes about 1 kB more.
  const double bytes_per_robot = c.physics == PhysicsMode::Box2d ? 1200.0 : 200.0;
  const double needed_bytes = bytes_per_robot * c.robots;
  const double budget_bytes = 0.8 * physicalMemoryBytes();
  if (needed_bytes > budget_bytes)
    throw InputError("robots = " + std::to_string(c.robots) + " would need about " +
                     formatGib(needed_bytes) + " GiB, more than 80% of this machine's " +
                     formatGib(physicalMemoryBytes()) + " GiB");
  if (c.trajectory && static_cast<double>(c.robots) * c.duration_s / c.sample_interval_s > 2e9)
    warnings.push_back("trajectory.csv will hold more than 2e9 rows");
  return warnings;
}

}  // namespace swarm::scenario
