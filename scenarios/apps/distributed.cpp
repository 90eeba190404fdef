// distributed: the paper's transport with a central supervisor against robots that estimate the
// density from their neighbours only: consensus (with and without packet loss) and the naive local
// KDE, at several communication radii, x K seeds, on the sweep machinery. Writes DIR/report.md,
// DIR/report.csv, DIR/plateau.png (plateau L2 error against comm-radius) and DIR/disagreement.png.
// See docs/distributed.md.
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
#include <cmath>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace sc = swarm::scenario;
namespace b = swarm::scenario::batch;

namespace {

struct Options {
  std::string scenario = "transport", out_dir, duration = "20", radii = "0.05,0.1,0.2,0.4", loss = "0.3",
              rounds = "1", plant = "box2d", estimators = "kde";
  int seeds = 2, jobs = 0;
  bool help = false;
  std::vector<b::Assignment> sets;
};

// A value checked by the scenario's own parameter of that name.
b::ToolOption parameterOption(const std::string& flag, const std::string& parameter, const std::string& help,
                              std::string& target) {
  b::ToolOption option{flag, "V", help, nullptr};
  option.apply = [parameter, &target, flag](const std::string& value) {
    sc::ScenarioConfig probe;
    sc::setParameter(probe, parameter, value, "--" + flag);
    target = value;
  };
  return option;
}

std::vector<double> parseRadii(const std::string& text) {
  std::vector<double> radii;
  std::stringstream list(text);
  for (std::string item; std::getline(list, item, ',');) {
    sc::ScenarioConfig probe;
    sc::setParameter(probe, "comm-radius", item, "--radii");
    const double r = std::stod(item);
    if (std::find(radii.begin(), radii.end(), r) != radii.end())
      throw swarm::InputError("--radii: " + swarm::trim(item) + " is listed twice; give each radius once");
    radii.push_back(r);
  }
  if (radii.empty()) throw swarm::InputError("--radii: give at least one radius, e.g. 0.05,0.1,0.2");
  return radii;
}

std::vector<b::ToolOption> toolOptions(Options& o) {
  std::vector<b::ToolOption> options;
  options.push_back(b::textOption("scenario", "NAME",
                                  "scenario executable next to distributed, or a path to a program of one's own "
                                  "(default transport)",
                                  o.scenario));
  options.push_back(b::integerOption("seeds", "seeds per setting: 1..K (default 2)", o.seeds, 1, 1000));
  options.push_back(parameterOption("duration", "duration", "simulated time of every run, s (default 20)", o.duration));
  b::ToolOption radii{"radii", "R1,R2,...", "communication radii, m (default 0.05,0.1,0.2,0.4)", nullptr};
  radii.apply = [&o](const std::string& value) {
    parseRadii(value);
    o.radii = value;
  };
  options.push_back(radii);
  options.push_back(parameterOption("loss", "comm-loss", "link loss of the lossy consensus rows (default 0.3)", o.loss));
  options.push_back(parameterOption("rounds", "comm-rounds", "consensus rounds per control period (default 1)", o.rounds));
  options.push_back(b::textOption("plant", "NAME", "plant of every run (default box2d)", o.plant));
  b::ToolOption estimators{"estimators", "A,B",
                           "the central estimators, each a row with the controller feedback (default kde)", nullptr};
  estimators.apply = [&o](const std::string& value) {
    b::parseNameList(value, "--estimators");
    o.estimators = value;
  };
  options.push_back(estimators);
  options.push_back(b::textOption("out", "DIR", "output directory (default out/distributed_<scenario>)", o.out_dir));
  options.push_back(b::integerOption("jobs", "runs at once (default: all cores)", o.jobs, 1, 4096));
  options.push_back(b::setOption(o.sets));
  return options;
}

std::string usage(const std::vector<b::ToolOption>& options) {
  return "usage: distributed [options]\n\n"
         "Runs the scenario with a central supervisor (estimator kde, or each of --estimators, controller feedback)\n"
         "and with robots that\n"
         "estimate from their neighbours only (controller feedback-local): estimator consensus, consensus with\n"
         "link loss, and the naive local-kde, at every radius of --radii, each with K seeds. Writes report.md,\n"
         "report.csv, plateau.png and disagreement.png in DIR and the runs in DIR/runs/. Finished runs are\n"
         "skipped on restart. See docs/distributed.md.\n\n" +
         b::toolOptionsHelp(options) +
         "\nexit codes: 0 all runs ok, 1 some run failed, 2 bad input, 130/143 interrupted (restart to resume)\n";
}

struct Setting {
  std::string name, method;  // method: central, consensus, consensus+loss, local-kde
  double radius_m = NAN;
  std::vector<b::Assignment> varied;
};

std::vector<Setting> buildSettings(const Options& o) {
  std::vector<Setting> settings;
  for (const std::string& estimator : b::parseNameList(o.estimators, "--estimators"))
    settings.push_back(Setting{estimator == "kde" ? "central" : "central_" + estimator, "central", NAN,
                               {{"estimator", estimator}, {"controller", "feedback"}}});
  for (const double r : parseRadii(o.radii)) {
    const std::string radius = b::formatNumber(r);
    const std::vector<b::Assignment> local = {{"controller", "feedback-local"}, {"comm-radius", radius},
                                              {"comm-rounds", o.rounds}};
    Setting consensus{"consensus_r=" + radius, "consensus", r, {{"estimator", "consensus"}}};
    consensus.varied.insert(consensus.varied.end(), local.begin(), local.end());
    Setting lossy = consensus;
    lossy.name = "consensus_r=" + radius + "_loss=" + o.loss;
    lossy.method = "consensus+loss";
    lossy.varied.emplace_back("comm-loss", o.loss);
    Setting naive{"local-kde_r=" + radius, "local-kde", r, {{"estimator", "local-kde"}}};
    naive.varied.insert(naive.varied.end(), local.begin(), local.end());
    settings.push_back(consensus);
    settings.push_back(lossy);
    settings.push_back(naive);
  }
  return settings;
}

// Per setting, over the finished seeds.
struct SettingStats {
  const Setting* setting = nullptr;
  int ok = 0;
  std::pair<double, double> final_l2, plateau, disagreement, components_start, components_end, degree, messages;
};

// The mean of a column over the last 20% of its rows (as the plateau), NaN without that column.
double lateMean(const b::Metrics& m, const std::string& column) {
  if (m.values.count(column) == 0 || m.rows() == 0) return NAN;
  return b::plateau(m.column(column));
}

SettingStats aggregate(const Setting& s, const std::vector<b::RunSpec>& runs, const std::vector<b::RunFigures>& figures,
                       const std::string& runs_dir) {
  SettingStats stats;
  stats.setting = &s;
  std::map<std::string, std::vector<double>> v;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (runs[i].label != s.name || figures[i].status != "ok") continue;
    ++stats.ok;
    v["final"].push_back(figures[i].summary.l2_error_final);
    v["plateau"].push_back(figures[i].plateau);
    const auto metrics = b::readMetrics(runs_dir + "/" + runs[i].name + "/metrics.csv");
    if (!metrics) continue;
    v["disagreement"].push_back(lateMean(*metrics, "disagreement_mean"));
    v["degree"].push_back(lateMean(*metrics, "degree_mean"));
    v["messages"].push_back(lateMean(*metrics, "messages"));
    if (metrics->values.count("components") && metrics->rows() > 0) {
      v["components_start"].push_back(metrics->column("components").front());
      v["components_end"].push_back(metrics->column("components").back());
    }
  }
  stats.final_l2 = b::meanStd(v["final"]);
  stats.plateau = b::meanStd(v["plateau"]);
  stats.disagreement = b::meanStd(v["disagreement"]);
  stats.components_start = b::meanStd(v["components_start"]);
  stats.components_end = b::meanStd(v["components_end"]);
  stats.degree = b::meanStd(v["degree"]);
  stats.messages = b::meanStd(v["messages"]);
  return stats;
}

std::string shown(double v, const char* format = "%.4g") { return std::isfinite(v) ? swarm::formatWith(format, v) : "n/a"; }
// Mean and spread over the seeds; one seed has no spread to show.
std::string shown(const std::pair<double, double>& v, int seeds) {
  if (!std::isfinite(v.first)) return "n/a";
  return seeds > 1 ? shown(v.first) + " ± " + shown(v.second, "%.2g") : shown(v.first);
}

std::string reportCsv(const std::vector<SettingStats>& all, int seeds) {
  std::string csv = "setting,method,comm_radius_m,seeds_ok,seeds";
  for (const char* key : {"final_l2", "plateau", "disagreement", "components_start", "components_end", "degree_mean",
                          "messages_per_period"})
    csv += std::string(",") + key + "_mean," + key + "_std";
  csv += "\n";
  for (const auto& s : all) {
    csv += b::csvField(s.setting->name) + "," + s.setting->method + "," + b::formatNumber(s.setting->radius_m) + "," +
           std::to_string(s.ok) + "," + std::to_string(seeds);
    for (const auto* p : {&s.final_l2, &s.plateau, &s.disagreement, &s.components_start, &s.components_end, &s.degree,
                          &s.messages})
      csv += "," + b::formatNumber(p->first) + "," + b::formatNumber(p->second);
    csv += "\n";
  }
  return csv;
}

std::string reportMarkdown(const std::vector<SettingStats>& all, const Options& o) {
  std::string md = "# Distributed density estimation on `" + o.scenario + "` (plant " + o.plant + ", " + o.rounds +
                   " consensus round(s) per period, " + std::to_string(o.seeds) + " seeds, " + o.duration + " s)\n\n"
                   "| setting | method | comm radius [m] | seeds ok | final L2 | plateau L2 | disagreement | components "
                   "at start | at end | mean degree | messages / period |\n"
                   "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& s : all)
    md += "| " + s.setting->name + " | " + s.setting->method + " | " +
          (std::isfinite(s.setting->radius_m) ? shown(s.setting->radius_m) : std::string("-")) + " | " +
          std::to_string(s.ok) + "/" + std::to_string(o.seeds) + " | " + shown(s.final_l2, s.ok) + " | " +
          shown(s.plateau, s.ok) + " | " + shown(s.disagreement, s.ok) + " | " + shown(s.components_start, s.ok) + " | " +
          shown(s.components_end, s.ok) + " | " + shown(s.degree, s.ok) + " | " + shown(s.messages, s.ok) + " |\n";
  md +=
      "\nColumns:\n\n"
      "- **central**: the paper's supervisor: one KDE of every robot, one broadcast field (estimator kde, controller "
      "feedback); **central_NAME** the same with the central estimator NAME (`--estimators`). Every other row has no "
      "supervisor: each robot runs the law on its own estimate at its own position (controller feedback-local).\n"
      "- **consensus**: dynamic average consensus with the robots within the radius; **consensus+loss** the same with "
      "each link down for a round with the given probability; **local-kde**: the naive baseline, each robot's KDE of the "
      "robots it hears.\n"
      "- **final L2**, **plateau L2**: the central L2 error ||p_hat - p*|| (the simulator's central KDE, for evaluation "
      "only), at the end and over the last 20% of the samples.\n"
      "- **disagreement**: the mean over robots of the L2 distance between a robot's estimate and the central KDE in "
      "the same basis, over the last 20% of the samples: an L2 norm of a density difference, in 1/m like the L2 "
      "error columns.\n"
      "- **components**: connected components of the communication graph at t = 0 and at the end; robots in different "
      "components never share what they know, so their estimates, and the swarm, split.\n"
      "- **messages / period**: broadcasts per control period (each robot sends its coefficients once a round).\n\n"
      "Plots: `plateau.png` (plateau L2 error against the radius, central as a line), `disagreement.png`.\n";
  return md;
}

void writePlots(const std::vector<SettingStats>& all, const std::string& out, const Options& o) {
  std::map<std::string, swarm::render::PlotSeries> plateau, disagreement;
  std::vector<std::pair<std::string, double>> central;  // each central estimator's plateau, a line
  std::vector<double> radii;
  for (const auto& s : all) {
    if (s.setting->method == "central") {
      if (std::isfinite(s.plateau.first)) central.emplace_back(s.setting->name, s.plateau.first);
      continue;
    }
    radii.push_back(s.setting->radius_m);
    for (auto* target : {&plateau, &disagreement}) {
      auto& series = (*target)[s.setting->method];
      series.label = s.setting->method;
      series.x.push_back(s.setting->radius_m);
      const auto& value = target == &plateau ? s.plateau : s.disagreement;
      series.y.push_back(value.first);
      series.y_low.push_back(value.first - value.second);
      series.y_high.push_back(value.first + value.second);
    }
  }
  std::vector<swarm::render::PlotSeries> p, d;
  for (auto& [name, series] : plateau) p.push_back(series);
  for (auto& [name, series] : disagreement) d.push_back(series);
  if (!radii.empty())
    for (const auto& [name, level] : central) {
      swarm::render::PlotSeries line;
      line.label = name;
      const auto [lo, hi] = std::minmax_element(radii.begin(), radii.end());
      line.x = {*lo, *hi};
      line.y = {level, level};
      p.push_back(line);
    }
  swarm::render::LinePlotOptions options;
  options.x_label = "communication radius (m)";
  options.title = o.scenario + ": plateau L2 error against the communication radius (mean \u00b1 std of " +
                  std::to_string(o.seeds) + " seeds)";
  options.y_label = "plateau L2 error \u2016p\u0302 \u2212 p*\u2016 (1/m)";
  swarm::render::writeLinePlot(out + "/plateau.png", p, options);
  options.title = o.scenario + ": disagreement of the robots' estimates with the central KDE";
  options.y_label = "mean disagreement \u2016p\u0302\u1d62 \u2212 p\u0302\u2016 (1/m, as the L2 error)";
  swarm::render::writeLinePlot(out + "/disagreement.png", d, options);
}

int distributedMain(int argc, char** argv) {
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
  program.requirePart("plant", opt.plant, "--plant");
  for (const std::string& estimator : b::parseNameList(opt.estimators, "--estimators"))
    program.requirePart("estimator", estimator, "--estimators");
  const std::string out = b::normaliseOutputDirectory(
      opt.out_dir.empty() ? "out/distributed_" + std::filesystem::path(opt.scenario).filename().string() : opt.out_dir);
  const std::string runs_dir = out + "/runs";
  std::vector<b::Assignment> fixed = b::checkAssignments(
      program.catalog, opt.sets,
      {"plant", "estimator", "controller", "comm-radius", "comm-loss", "comm-rounds", "seed", "out", "quiet", "config",
       "duration"},
      [](const std::string&) { return std::string("set by distributed itself (see --help)"); });
  fixed.emplace_back("duration", opt.duration);
  fixed.emplace_back("plant", opt.plant);
  const std::vector<Setting> settings = buildSettings(opt);
  std::vector<b::RunSpec> runs;
  for (const auto& s : settings)
    for (int seed = 1; seed <= opt.seeds; ++seed) {
      b::RunSpec r;
      r.varied = s.varied;
      r.fixed = fixed;
      r.seed = static_cast<std::uint64_t>(seed);
      r.label = s.name;
      r.name = b::runDirectoryName(r.varied, r.seed);
      runs.push_back(r);
    }
  b::makeNamesUnique(runs);
  // Every setting must be accepted by the scenario before anything runs.
  std::vector<std::string> query{"--print-config"};
  for (const auto& [k, v] : fixed) query.push_back("--set"), query.push_back(k + "=" + v);
  for (const auto& s : settings) b::checkSettingAccepted(exe, opt.scenario, query, s.name, s.varied);
  // One batch at a time in DIR; its runs stay between restarts (run.json says how the last one ended).
  const sc::OutputDirectoryLock lock(out);
  sc::RunManifest manifest(out, "distributed", std::vector<std::string>(argv + 1, argv + argc), std::vector<std::string>{});
  const b::BatchRuns batch = b::runReportBatch("distributed", exe, runs, out, runs_dir, opt.jobs);
  const b::PoolResult& result = batch.result;
  const std::vector<b::RunFigures>& figures = batch.figures;
  std::vector<SettingStats> stats;
  for (const auto& s : settings) stats.push_back(aggregate(s, runs, figures, runs_dir));
  sc::writeFileAtomically(out + "/report.csv", reportCsv(stats, opt.seeds));
  sc::writeFileAtomically(out + "/report.md", reportMarkdown(stats, opt));
  writePlots(stats, out, opt);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::fprintf(stderr, "%s; report in %s/report.md\n", b::finalLine("distributed", result, seconds).c_str(), out.c_str());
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
  return sc::runProgram("distributed", [&] { return distributedMain(argc, argv); });
}
