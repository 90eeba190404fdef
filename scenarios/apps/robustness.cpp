// robustness: one scenario across physics settings (ideal point robots; Box2D discs at three
// radii of increasing area fraction, each on the target as given and on the target capped at the
// packing limit; optionally each without noise) and controllers, x K seeds, on
// the sweep machinery. Answers "how much do collisions cost this controller?" and "feedback vs the
// alternative, ideal vs box2d" with DIR/report.csv, DIR/report.md and DIR/compare.png.
// See docs/sweeps.md.
#include <swarm/common/format.hpp>
#include <swarm/common/text.hpp>
#include <swarm/common/types.hpp>
#include <swarm/render/line_plot.hpp>
#include <swarm/scenario/batch.hpp>
#include <swarm/scenario/config.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/run.hpp>
#include <swarm/scenario/run_directory.hpp>

#include <chrono>
#include <iterator>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <algorithm>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

namespace sc = swarm::scenario;
namespace b = swarm::scenario::batch;

namespace {

// The radius multipliers of the three Box2D settings. r1 = 0.005 m * sqrt(1024 * area / N) gives the
// paper's 0.005 m at N = 1024 on 1 m^2 (8%); 2 r1 gives 32%; 2.4 r1 gives 46%. Denser is not
// reachable: random placement jams near 55% (3 r1 = 72% fails to place).
constexpr double kRadiusMultipliers[] = {1.0, 2.0, 2.4};

struct Options {
  std::string scenario = "transport", out_dir, duration, controllers;
  int seeds = 3, jobs = 0;
  bool no_noise = false, plants = false, help = false;
  std::vector<b::Assignment> sets;
};

std::vector<b::ToolOption> toolOptions(Options& o) {
  std::vector<b::ToolOption> options;
  options.push_back(b::textOption("scenario", "NAME",
                                  "scenario executable next to robustness, or a path to a program of one's own "
                                  "(default transport)",
                                  o.scenario));
  options.push_back(b::integerOption("seeds", "seeds per setting: 1..K (default 3)", o.seeds, 1, 1000));
  b::ToolOption duration{"duration", "S", "simulated time of every run (the scenario's duration parameter)", nullptr};
  duration.apply = [&o](const std::string& value) {
    sc::ScenarioConfig probe;
    sc::setParameter(probe, "duration", value, "--duration");
    o.duration = value;
  };
  options.push_back(duration);
  options.push_back(b::switchOption("no-noise", "add every physics setting again with sigma = 0", o.no_noise));
  options.push_back(b::switchOption("plants",
                                    "compare the robot dynamics instead of the radii: ideal points, Box2D holonomic "
                                    "discs, diff-drive discs (offset, turn and kilobot laws), double integrator",
                                    o.plants));
  b::ToolOption controllers{"controllers", "A,B",
                            "compare these controllers, the scenario's own included (each physics setting with each)",
                            nullptr};
  controllers.apply = [&o](const std::string& value) {
    std::vector<std::string> seen;
    std::stringstream list(value);
    for (std::string name; std::getline(list, name, ',');) {
      name = swarm::trim(name);
      if (name.empty()) throw swarm::InputError("an empty name; allowed: controller names A,B,...");
      if (std::find(seen.begin(), seen.end(), name) != seen.end())
        throw swarm::InputError("'" + name + "' is listed twice; give each controller once");
      seen.push_back(name);
    }
    if (seen.empty()) throw swarm::InputError("empty; allowed: controller names A,B,...");
    o.controllers = value;
  };
  options.push_back(controllers);
  options.push_back(b::textOption("out", "DIR", "output directory (default out/robustness_<scenario>)", o.out_dir));
  options.push_back(b::integerOption("jobs", "runs at once (default: all cores)", o.jobs, 1, 4096));
  options.push_back(b::setOption(o.sets));
  return options;
}

// --set checked against the scenario's own parameters: a program's own parts and parameters too.
std::vector<b::Assignment> checkedSets(const b::ScenarioProgram& program, const Options& o) {
  return b::checkAssignments(
      program.catalog, o.sets,
      {"plant", "radius", "seed", "out", "quiet", "config", "duration", "controller", "feasible-target"},
      [](const std::string& key) {
        return std::string("set by robustness itself") +
               (key == "duration"          ? " (use --duration)"
                : key == "seed"            ? " (use --seeds K: seeds 1..K)"
                : key == "controller"      ? " (use --controllers)"
                : key == "feasible-target" ? " (every radius runs with the target as given and capped)"
                                           : "");
      });
}

std::string usage(const std::vector<b::ToolOption>& options) {
  return "usage: robustness [options]\n\n"
         "Runs the scenario as: ideal point robots, and Box2D discs at three radii (area fractions about\n"
         "8%, 32%, 46% whatever N and the arena), each radius on the target as given and on the target capped\n"
         "at the packing limit (--feasible-target: settings ..._capped), each with K seeds (default 3); --no-noise adds each of\n"
         "those with sigma = 0 (which also removes the controller's sigma term); --controllers runs every\n"
         "setting with each controller. --plants compares the robot dynamics at the paper's radius instead\n"
         "(ideal, box2d, diff-drive with each tracking law, double-integrator). --set is passed to every run.\n"
         "Writes DIR/report.csv, DIR/report.md, DIR/compare.png and the runs in DIR/runs/. Finished runs are\n"
         "skipped on restart. See docs/sweeps.md.\n\n" +
         b::toolOptionsHelp(options) +
         "\nexit codes: 0 all runs ok, 1 some run failed, 2 bad input, 130/143 interrupted (restart to resume)\n";
}

using b::ScenarioFacts;

struct Setting {
  std::string name, physics, controller;
  double radius_m = 0, area_fraction = 0, sigma = 0;
  bool capped_target = false;  // --feasible-target: the target capped at the packing limit
  int curve_color = 0;         // palette index of its curve: a radius and its capped twin share one
  std::vector<b::Assignment> varied;
};

// Physics settings (x noise) x controllers; without --controllers the scenario's own law, unnamed.
std::vector<Setting> buildSettings(const ScenarioFacts& facts, const Options& opt) {
  std::vector<std::string> controllers;
  std::stringstream list(opt.controllers);
  for (std::string name; std::getline(list, name, ',');) controllers.push_back(swarm::trim(name));
  if (controllers.empty()) controllers.push_back("");
  const double r1 = 0.005 * std::sqrt(1024.0 * facts.area_m2 / facts.robots);
  std::vector<Setting> settings;
  int color = 0;
  for (const std::string& controller : controllers)
    for (const bool quiet_noise : {false, true}) {
      if (quiet_noise && !opt.no_noise) break;
      const auto finish = [&](Setting s) {
        s.sigma = quiet_noise ? 0.0 : facts.sigma;
        s.controller = controller;
        if (quiet_noise) {
          s.name += "_sigma=0";
          s.varied.emplace_back("sigma", "0");
        }
        if (!controller.empty()) {
          s.name += "_controller=" + controller;
          s.varied.emplace_back("controller", controller);
        }
        settings.push_back(s);
      };
      Setting ideal;
      ideal.name = "ideal";
      ideal.physics = "ideal";
      ideal.varied = {{"physics", "ideal"}};
      ideal.curve_color = color++;
      finish(ideal);
      if (opt.plants) {  // the dynamics at the paper's radius (r1, 8%)
        const double r = std::stod(swarm::formatWith("%.3g", r1));
        const auto disc = [&](const std::string& name, const std::string& plant, std::vector<b::Assignment> more) {
          Setting s;
          s.physics = plant;
          s.radius_m = r;
          s.area_fraction = facts.robots * std::numbers::pi * r * r / facts.area_m2;
          s.name = name;
          s.varied = {{"physics", plant}, {"radius", b::formatNumber(r)}};
          s.varied.insert(s.varied.end(), more.begin(), more.end());
          s.curve_color = color++;
          finish(s);
        };
        disc("box2d", "box2d", {});
        disc("diff-drive_offset", "diff-drive", {{"dd-law", "offset"}});
        disc("diff-drive_turn", "diff-drive", {{"dd-law", "turn"}});
        disc("diff-drive_kilobot", "diff-drive", {{"dd-law", "kilobot"}});
        Setting di;
        di.name = "double-integrator";
        di.physics = "double-integrator";
        di.varied = {{"physics", "double-integrator"}};
        di.curve_color = color++;
        finish(di);
        continue;
      }
      for (const double m : kRadiusMultipliers) {
        Setting s;
        s.physics = "box2d";
        s.radius_m = std::stod(swarm::formatWith("%.3g", r1 * m));
        s.area_fraction = facts.robots * std::numbers::pi * s.radius_m * s.radius_m / facts.area_m2;
        s.name = "box2d_r=" + b::formatNumber(s.radius_m);
        s.varied = {{"physics", "box2d"}, {"radius", b::formatNumber(s.radius_m)}};
        s.curve_color = color++;
        finish(s);
        // The same discs on a reachable target: the denser radii's targets ask for more than packing allows.
        s.name += "_capped";
        s.capped_target = true;
        s.varied.emplace_back("feasible-target", "true");
        finish(s);
      }
    }
  return settings;
}

std::vector<b::RunSpec> buildRuns(const std::vector<Setting>& settings, const std::vector<b::Assignment>& fixed, int seeds) {
  std::vector<b::RunSpec> runs;
  for (const auto& s : settings)
    for (int seed = 1; seed <= seeds; ++seed) {
      b::RunSpec r;
      r.varied = s.varied;
      r.fixed = fixed;
      r.seed = static_cast<std::uint64_t>(seed);
      r.label = s.name;
      r.name = b::runDirectoryName(r.varied, r.seed);
      runs.push_back(r);
    }
  b::makeNamesUnique(runs);
  return runs;
}

// --- statistics over the seeds of each setting ---------------------------------------------------

const std::vector<std::string> kStats = {"final_l2",    "time_to_2x_plateau", "plateau",
                                         "mean_contacts", "max_overlap",      "max_overlap_over_radius",
                                         "mean_limited_fraction", "mean_heading_error"};

struct SettingStats {
  const Setting* setting = nullptr;
  int ok = 0;
  double required_area_fraction = std::nan("");  // of the target as given (summary.json's packing), first run
  bool capped = false;                           // the cap lowered the target (summary.json's packing), first run
  std::string version;                           // of the runs' executable
  bool never_falls = false;                      // every run within 2x its plateau from t = 0 (jammed)
  std::map<std::string, std::pair<double, double>> mean_std;  // per kStats entry
  swarm::render::PlotSeries curve;                             // mean over seeds, band = min..max
};

SettingStats aggregate(const Setting& s, const std::vector<b::RunSpec>& runs, const std::vector<b::RunFigures>& figures) {
  SettingStats stats;
  stats.setting = &s;
  std::map<std::string, std::vector<double>> v;
  std::vector<const b::RunFigures*> curves;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (runs[i].label != s.name || figures[i].status != "ok") continue;
    const auto& f = figures[i];
    ++stats.ok;
    curves.push_back(&f);
    if (!std::isfinite(stats.required_area_fraction)) {
      stats.required_area_fraction = f.summary.required_area_fraction;
      stats.capped = f.summary.capped;
    }
    if (stats.version.empty()) stats.version = f.summary.version;
    v["final_l2"].push_back(f.summary.l2_error_final);
    v["time_to_2x_plateau"].push_back(f.time_to_2x);
    v["plateau"].push_back(f.plateau);
    v["mean_contacts"].push_back(f.mean_contacts);
    v["max_overlap"].push_back(f.max_overlap);
    v["max_overlap_over_radius"].push_back(s.radius_m > 0 ? f.max_overlap / s.radius_m : std::nan(""));
    v["mean_limited_fraction"].push_back(f.mean_limited_fraction);
    v["mean_heading_error"].push_back(f.mean_heading_error);
  }
  for (const auto& key : kStats) stats.mean_std[key] = b::meanStd(v[key]);
  // t to 2x plateau = 0 in every run: the error starts within twice where it ends, it never falls.
  const auto& t2 = v["time_to_2x_plateau"];
  stats.never_falls = !t2.empty() && std::all_of(t2.begin(), t2.end(), [](double t) { return t == 0.0; });
  // Rows aligned by index: every run of a setting shares the sample times.
  if (!curves.empty()) {
    std::size_t rows = curves[0]->t.size();
    for (const auto* c : curves) rows = std::min(rows, c->t.size());
    swarm::render::PlotSeries& p = stats.curve;
    p.label = s.name + " (" + (s.radius_m > 0 ? swarm::formatWith("%.0f%%", 100 * s.area_fraction) : std::string("points")) +
              (s.capped_target ? ", target capped)" : ")");
    // A radius and its capped twin: one colour and marker, solid and dashed (told apart in grey too).
    p.has_color = true;
    p.color = swarm::render::paletteColor(static_cast<std::size_t>(s.curve_color));
    p.has_style = true;
    p.dash_px = s.capped_target ? 14.0f : 0.0f;  // 5 x 2.5 line widths at the default 1280 x 720
    p.gap_px = s.capped_target ? 7.0f : 0.0f;
    p.marker = swarm::render::seriesMarker(static_cast<std::size_t>(s.curve_color));
    for (std::size_t i = 0; i < rows; ++i) {
      double sum = 0, lo = INFINITY, hi = -INFINITY;
      for (const auto* c : curves) sum += c->l2_error[i], lo = std::min(lo, c->l2_error[i]), hi = std::max(hi, c->l2_error[i]);
      p.x.push_back(curves[0]->t[i]);
      p.y.push_back(sum / static_cast<double>(curves.size()));
      p.y_low.push_back(lo);
      p.y_high.push_back(hi);
    }
  }
  return stats;
}

// --- the report writers -------------------------------------------------------------------------

std::string shown(double v, const char* format = "%.4g") { return std::isfinite(v) ? swarm::formatWith(format, v) : "n/a"; }

// Packing (control/packing.hpp): discs cannot be denser than the hexagonal limit pi / (2 sqrt 3).
constexpr double kPackingLimit = 0.9069;

// The area fraction the target as given asks for with this setting's discs (NaN for points or unknown).
double requiredFraction(const SettingStats& stats) {
  return stats.setting->radius_m > 0 ? stats.required_area_fraction : std::nan("");
}
// Whether the target the runs chase is reachable: as given, if it needs no more than packing allows;
// capped, always (its peak is lowered to the limit where it asked for more).
std::string feasibility(const SettingStats& stats) {
  const double f = requiredFraction(stats);
  return !std::isfinite(f) ? "" : f <= kPackingLimit || stats.setting->capped_target ? "yes" : "no";
}
std::string targetKind(const Setting& s) { return s.capped_target ? "capped" : "given"; }

std::string reportCsv(const std::vector<SettingStats>& all, int seeds) {
  std::string csv = "setting,physics,radius_m,area_fraction,sigma,target,required_area_fraction,feasible,seeds_ok,seeds";
  for (const auto& s : kStats) csv += "," + s + "_mean," + s + "_std";
  csv += "\n";
  for (const auto& stats : all) {
    const Setting& s = *stats.setting;
    csv += b::csvField(s.name) + "," + s.physics + "," + (s.radius_m > 0 ? b::formatNumber(s.radius_m) : "") + "," +
           b::formatNumber(s.area_fraction) + "," + b::formatNumber(s.sigma) + "," + targetKind(s) + "," +
           b::formatNumber(requiredFraction(stats)) + "," + feasibility(stats) + "," + std::to_string(stats.ok) + "," +
           std::to_string(seeds);
    for (const auto& key : kStats) {
      const auto [mean, sd] = stats.mean_std.at(key);
      csv += "," + b::formatNumber(mean) + "," + b::formatNumber(sd);
    }
    csv += "\n";
  }
  return csv;
}

// "ideal vs box2d at r = 0.005, 0.01, 0.012 m; sigma 0.0005 and 0; controllers a, b": the settings run.
std::string settingsTitle(const std::vector<SettingStats>& all) {
  std::vector<std::string> physics, radii, sigmas, controllers;
  const auto addOnce = [](std::vector<std::string>& list, const std::string& v) {
    if (std::find(list.begin(), list.end(), v) == list.end()) list.push_back(v);
  };
  for (const auto& stats : all) {
    const Setting& s = *stats.setting;
    addOnce(physics, s.physics);
    if (s.radius_m > 0) addOnce(radii, shown(s.radius_m));
    addOnce(sigmas, shown(s.sigma));
    if (!s.controller.empty()) addOnce(controllers, s.controller);
  }
  const auto join = [](const std::vector<std::string>& list, const char* sep) {
    std::string text;
    for (const auto& v : list) text += (text.empty() ? "" : sep) + v;
    return text;
  };
  std::string title = join(physics, " vs ");
  if (!radii.empty()) title += " at r = " + join(radii, ", ") + " m";
  if (std::any_of(all.begin(), all.end(), [](const SettingStats& s) { return s.setting->capped_target; }))
    title += ", targets as given and capped";
  title += "; sigma " + join(sigmas, " and ") + " m^2/s";
  if (!controllers.empty()) title += "; controllers " + join(controllers, ", ");
  return title;
}

std::string reportMarkdown(const std::vector<SettingStats>& all, const std::string& scenario, const ScenarioFacts& facts,
                           int seeds, const std::vector<b::Assignment>& fixed) {
  std::string overrides;
  for (const auto& [k, v] : fixed) overrides += (overrides.empty() ? "" : ", ") + ("`" + k + "=" + v + "`");
  std::string version;
  for (const auto& stats : all)
    if (version.empty()) version = stats.version;
  std::string md =
      "# `" + scenario + "`: " + settingsTitle(all) + "\n\n"
      "N = " + shown(facts.robots, "%.0f") + " robots on " + shown(facts.area_m2) + " m^2, " + std::to_string(seeds) +
      (seeds > 1 ? " seeds per setting, mean ± std across seeds (sample std).\n\n" : " seed per setting.\n\n") +
      "Overrides and duration: " + (overrides.empty() ? std::string("none (the scenario's defaults)") : overrides) +
      ". swarmfield " + (version.empty() ? std::string("version unknown (no run finished)") : version) + ".\n\n"
      "| setting | controller | physics | radius [m] | area fraction | sigma [m^2/s] | target | target needs | seeds ok | "
      "final L2 | t to 2x plateau [s] | plateau L2 | mean contacts | max overlap [m] | max overlap / radius | "
      "limited fraction | heading error [rad] |\n"
      "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  bool any_infeasible = false;
  for (const auto& stats : all) {
    const Setting& s = *stats.setting;
    const double required = requiredFraction(stats);
    const bool too_dense = std::isfinite(required) && required > kPackingLimit;
    any_infeasible = any_infeasible || too_dense;
    std::string needs = "-";
    if (std::isfinite(required) && !s.capped_target)
      needs = shown(required, "%.3g") + (too_dense ? " **infeasible**" : "");
    else if (std::isfinite(required))  // the runs say whether the cap lowered their target
      needs = stats.capped ? shown(kPackingLimit, "%.3g") + " (capped from " + shown(required, "%.3g") + ")"
                           : shown(required, "%.3g") + " (unchanged: feasible)";
    md += "| " + s.name + " | " + (s.controller.empty() ? "(scenario's)" : s.controller) + " | " + s.physics + " | " +
          (s.radius_m > 0 ? shown(s.radius_m) : "point") + " | " + shown(100 * s.area_fraction, "%.1f%%") + " | " +
          shown(s.sigma) + " | " + (s.radius_m > 0 ? (s.capped_target ? "**capped**" : "as given") : "as given") + " | " +
          needs + " | " + std::to_string(stats.ok) + "/" + std::to_string(seeds);
    for (const auto& key : kStats) {
      const auto [mean, sd] = stats.mean_std.at(key);
      if (key == "time_to_2x_plateau" && stats.never_falls) {
        md += " | jammed";
        continue;
      }
      // One finished seed has no spread to show.
      md += " | " + (std::isfinite(mean) ? shown(mean) + (stats.ok > 1 ? " ± " + shown(sd, "%.2g") : std::string())
                                          : std::string(key == "time_to_2x_plateau" ? "never" : "n/a"));
    }
    md += " |\n";
  }
  if (any_infeasible)
    md += "\n**Infeasible** rows ask for more than the packing limit 0.9069 (hexagonal discs) at the target's peak: "
          "they measure an unreachable target, not only the cost of collisions. The `_capped` row of each radius runs "
          "the same discs on the target capped at the limit (`--feasible-target`), which they can reach: there the "
          "error is the cost of collisions (its final L2 and plateau are against the capped target).\n";
  md +=
      "\nColumns:\n\n"
      "- **setting**, **physics**, **radius**, **area fraction**, **sigma**: the physics setting. `ideal` is the paper's "
      "point-robot model (no size, no collisions, exact velocity tracking); `box2d` robots are discs of that radius "
      "that collide and track the field through the PD controller. Area fraction = N pi r^2 / arena area. Settings "
      "ending in `_sigma=0` (from `--no-noise`) set sigma = 0, which removes the actuator noise *and* the controller's "
      "own sigma term (the -grad(sigma p_hat) part of the field), so they show the deterministic law, not just a quieter robot.\n"
      "- **controller**: the law of the runs (`--controllers`; otherwise the scenario's own).\n"
      "- **target**: `as given` is the scenario's target; `capped` (settings `..._capped`, one per radius) is that "
      "target capped at the packing limit and refilled elsewhere (`--feasible-target`), so that the discs can reach it.\n"
      "- **target needs**: the disc area fraction the target's peak asks for with these discs (summary.json "
      "`packing.required_area_fraction`); above the packing limit 0.9069 the target cannot be reached. For a "
      "`capped` row, what the capped target asks for (the limit) and what the target as given asked for.\n"
      "- **seeds ok**: runs that finished (failed or interrupted runs are left out of the statistics).\n"
      "- **final L2**: `l2_error_final` of summary.json, ||p_hat - p*||_L2 at the end of the run (p* the target the "
      "run chased: capped in `capped` rows).\n"
      "- **t to 2x plateau**: the first sample time at which l2_error <= 2 x plateau, i.e. how fast the swarm gets "
      "close to where it settles (`never` if no run got there; `jammed` if every run was already within 2x at t = 0, "
      "i.e. the error never fell).\n"
      "- **plateau L2**: the mean l2_error over the last 20% of metrics.csv rows: the level at which the error "
      "settles (the input-to-state-stability plateau that noise, KDE bias and collisions leave).\n"
      "- **mean contacts**: touching contacts per sample, averaged over the run (0 for ideal robots).\n"
      "- **max overlap**: the largest penetration between bodies over the run, in metres and as a fraction of the "
      "radius (a solver-quality check: a few percent is normal for Box2D).\n"
      "- **limited fraction**: the fraction of robots whose velocity target hit `max-speed`, averaged over the run.\n"
      "- **heading error**: for plants with headings (diff-drive), the mean |heading - direction of the velocity "
      "target| over the robots whose target is above the dead band, averaged over the run (pi/2 = random headings; "
      "n/a for plants without headings).\n\n"
      "Curves of every setting: `compare.png` (mean across seeds, band = min..max). Per-run figures: `runs.csv`; "
      "the runs themselves: `runs/`.\n";
  return md;
}

int robustnessMain(int argc, char** argv) {
  const auto start = std::chrono::steady_clock::now();
  Options opt;
  const std::vector<b::ToolOption> options = toolOptions(opt);
  b::parseToolOptions(argc, argv, options, nullptr, &opt.help);
  if (opt.help) {
    sc::writeToStdout(usage(options));
    return 0;
  }
  // The scenario's own registry answers for its parts and parameters (a program of one's own too).
  const b::ScenarioProgram program = b::findScenarioProgram(opt.scenario, b::selfExecutablePath(argv[0]));
  const std::string& exe = program.executable;
  std::stringstream names(opt.controllers);
  for (std::string name; std::getline(names, name, ',');) program.requirePart("controller", swarm::trim(name), "--controllers");
  const std::string out = b::normaliseOutputDirectory(
      opt.out_dir.empty() ? "out/robustness_" + std::filesystem::path(opt.scenario).filename().string() : opt.out_dir);
  const std::string runs_dir = out + "/runs";

  std::vector<b::Assignment> fixed = checkedSets(program, opt);
  if (!opt.duration.empty()) fixed.emplace_back("duration", opt.duration);
  std::vector<std::string> query{"--print-config"};
  for (const auto& [k, v] : fixed) query.push_back("--set"), query.push_back(k + "=" + v);
  const ScenarioFacts facts = b::queryScenarioFacts(exe, opt.scenario, query);
  const std::vector<Setting> settings = buildSettings(facts, opt);
  const std::vector<b::RunSpec> runs = buildRuns(settings, fixed, opt.seeds);
  // Each setting must be accepted by the scenario (e.g. a radius too large for the arena) before anything runs.
  for (const auto& s : settings) b::checkSettingAccepted(exe, opt.scenario, query, s.name, s.varied);

  // One batch at a time in DIR; its runs stay between restarts (run.json says how the last one ended).
  const sc::OutputDirectoryLock lock(out);
  sc::RunManifest manifest(out, "robustness", std::vector<std::string>(argv + 1, argv + argc), std::vector<std::string>{});
  const b::BatchRuns batch = b::runReportBatch("robustness", exe, runs, out, runs_dir, opt.jobs);
  const b::PoolResult& result = batch.result;
  const std::vector<b::RunFigures>& figures = batch.figures;
  std::vector<SettingStats> stats;
  std::vector<swarm::render::PlotSeries> series;
  for (const auto& s : settings) {
    stats.push_back(aggregate(s, runs, figures));
    if (!stats.back().curve.x.empty()) series.push_back(stats.back().curve);
  }
  sc::writeFileAtomically(out + "/report.csv", reportCsv(stats, opt.seeds));
  sc::writeFileAtomically(out + "/report.md", reportMarkdown(stats, opt.scenario, facts, opt.seeds, fixed));
  swarm::render::LinePlotOptions plot;
  plot.title = opt.scenario + ": L2 error by setting (mean of " + std::to_string(opt.seeds) + " seeds, band = min..max)";
  plot.x_label = "time t (s)";
  plot.y_label = "L2 error \u2016p\u0302 \u2212 p*\u2016 (1/m)";
  swarm::render::writeLinePlot(out + "/compare.png", series, plot);

  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::fprintf(stderr, "%s; report in %s/report.md\n", b::finalLine("robustness", result, seconds).c_str(), out.c_str());
  const int code = result.stop_signal != 0 ? sc::exitCodeForSignal(result.stop_signal)
                   : result.failed > 0       ? sc::kExitRuntimeError
                                             : sc::kExitOk;
  manifest.finish(result.stop_signal != 0 ? sc::RunState::Interrupted
                  : result.failed > 0     ? sc::RunState::Failed
                                          : sc::RunState::Complete,
                  code, result.failed > 0 ? std::to_string(result.failed) + " runs failed" : "");
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  return sc::runProgram("robustness", [&] { return robustnessMain(argc, argv); });
}
