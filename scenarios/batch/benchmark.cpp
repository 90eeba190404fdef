// The benchmark: laws x plants x seeds (x one axis) of one scenario on the job pool; the cells the
// scenario refuses are reported, not run; report.md, report.csv, runs.csv and the figures are written
// from the runs' own summary.json and metrics.csv. See docs/benchmark.md.
#include <swarm/scenario/benchmark.hpp>

#include "batch_internal.hpp"

#include <swarm/common/format.hpp>
#include <swarm/common/text.hpp>
#include <swarm/common/types.hpp>
#include <swarm/scenario/config.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/run.hpp>
#include <swarm/scenario/run_directory.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>

namespace swarm::scenario::batch {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// "transport: error: the message" -> "the message" (the last such line); otherwise the text.
std::string errorMessageOf(const std::string& text) {
  const std::string marker = ": error: ";
  std::string found;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(start, end - start);
    if (const auto at = line.find(marker); at != std::string::npos) found = line.substr(at + marker.size());
    start = end + 1;
  }
  return found.empty() ? trim(text) : found;
}

}  // namespace

// --- parsing ---------------------------------------------------------------------------------------

std::vector<BenchmarkLaw> parseBenchmarkLaws(const std::string& text, const std::string& flag) {
  std::vector<BenchmarkLaw> laws;
  for (const std::string& name : parseNameList(text, flag)) {
    BenchmarkLaw law;
    law.name = name;
    const auto colon = name.find(':');
    law.controller = trim(name.substr(0, colon));
    if (colon != std::string::npos) {
      law.estimator = trim(name.substr(colon + 1));
      if (law.estimator.find(':') != std::string::npos)
        throw InputError(flag + ": '" + name + "': one ':' at most (CONTROLLER or CONTROLLER:ESTIMATOR)");
      if (law.estimator.empty())
        throw InputError(flag + ": '" + name + "': no estimator after ':' (CONTROLLER or CONTROLLER:ESTIMATOR)");
      law.name = law.controller + ":" + law.estimator;
    }
    if (law.controller.empty())
      throw InputError(flag + ": '" + name + "': no controller before ':' (CONTROLLER or CONTROLLER:ESTIMATOR)");
    for (const auto& other : laws)
      if (other.name == law.name) throw InputError(flag + ": '" + law.name + "' is listed twice; give each once");
    laws.push_back(law);
  }
  return laws;
}

BenchmarkAxis parseBenchmarkAxis(const std::string& text, const std::string& flag) {
  const auto eq = text.find('=');
  if (eq == std::string::npos)
    throw InputError(flag + ": '" + text + "': expected NAME=V1,V2,... (e.g. robots=256,512,1024)");
  BenchmarkAxis axis;
  axis.name = trim(text.substr(0, eq));
  if (axis.name.empty()) throw InputError(flag + ": '" + text + "': no parameter name before '='");
  axis.values = parseNameList(text.substr(eq + 1), flag + " " + axis.name);
  return axis;
}

// --- statistics ------------------------------------------------------------------------------------

SeedSpread seedSpread(const std::vector<double>& values) {
  SeedSpread s;
  std::vector<double> v;
  for (const double x : values) {
    if (std::isnan(x)) {
      ++s.missing;
      continue;
    }
    if (std::isinf(x) && x > 0) ++s.infinite;
    v.push_back(x);
  }
  s.values = static_cast<int>(v.size());
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  s.min = v.front();
  s.max = v.back();
  s.median = n % 2 == 1 ? v[n / 2] : (std::isinf(v[n / 2]) ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]));
  return s;
}

std::string runRefusal(const std::string& run_dir, int exit_code) {
  if (exit_code != kExitBadInput) return "";
  bool ok = false;
  const std::string log = readWholeFile(run_dir + "/log.txt", &ok);
  return ok ? errorMessageOf(log) : "the run exited on bad input (no log.txt)";
}

namespace {

BenchmarkRunResult resultOf(const RunFigures& f, const std::string& run_dir) {
  BenchmarkRunResult r;
  r.status = f.status;
  r.exit_code = f.exit_code;
  if (f.status == "failed" && f.exit_code == kExitBadInput) {
    r.status = "refused";
    r.refusal = runRefusal(run_dir, f.exit_code);
  }
  if (f.status != "ok" && f.status != "interrupted") return r;
  const Summary& s = f.summary;
  r.hellinger_final = s.hellinger_final;
  r.total_variation_final = s.total_variation_final;
  r.l2_reference_final = s.l2_error_reference_final;
  r.settling_time_s = s.settling_time_s;
  r.settling_metric = s.settling_metric;
  r.settling_epsilon = s.settling_epsilon;
  r.path_length_m = s.path_length_mean_m;
  r.effort_m2_per_s = s.integrated_speed_squared_mean_m2_per_s;
  r.contacts_per_robot_s = s.robots > 0 ? f.mean_contacts / s.robots : kNaN;
  r.max_overlap_m = f.max_overlap;
  r.wall_seconds = s.wall_seconds;
  r.version = s.version;
  if (f.hellinger.size() == f.t.size()) r.t = f.t, r.hellinger = f.hellinger;
  return r;
}

}  // namespace

BenchmarkRunResult readBenchmarkRun(const std::string& run_dir) { return resultOf(readRunFigures(run_dir), run_dir); }

std::string BenchmarkCell::key() const { return law.name + "|" + plant + "|" + axis_value; }

BenchmarkCellStats aggregateBenchmarkCell(const BenchmarkCell& cell, const std::vector<const BenchmarkRunResult*>& runs,
                                          int seeds) {
  BenchmarkCellStats st;
  st.seeds = seeds;
  std::map<std::string, std::vector<double>> v;
  std::vector<const BenchmarkRunResult*> curves;
  int refused = 0;
  for (const BenchmarkRunResult* r : runs) {
    if (r->status == "refused") {
      ++refused;
      if (st.reason.empty()) st.reason = r->refusal;
    }
    if (r->status != "ok") continue;
    ++st.ok;
    v["hellinger"].push_back(r->hellinger_final);
    v["tv"].push_back(r->total_variation_final);
    v["l2"].push_back(r->l2_reference_final);
    v["settling"].push_back(r->settling_time_s);
    v["path"].push_back(r->path_length_m);
    v["effort"].push_back(r->effort_m2_per_s);
    v["contacts"].push_back(r->contacts_per_robot_s);
    v["overlap"].push_back(r->max_overlap_m);
    if (st.settling_metric.empty()) st.settling_metric = r->settling_metric, st.settling_epsilon = r->settling_epsilon;
    if (!r->t.empty()) curves.push_back(r);
  }
  if (!cell.refused.empty()) {
    st.status = "refused";
    st.reason = cell.refused;
    return st;
  }
  st.status = st.ok > 0 ? "ok" : refused > 0 && refused == static_cast<int>(runs.size()) ? "refused" : "failed";
  st.hellinger = seedSpread(v["hellinger"]);
  st.total_variation = seedSpread(v["tv"]);
  st.l2_reference = seedSpread(v["l2"]);
  st.settling = seedSpread(v["settling"]);
  st.path_length = seedSpread(v["path"]);
  st.effort = seedSpread(v["effort"]);
  st.contacts = seedSpread(v["contacts"]);
  st.max_overlap = seedSpread(v["overlap"]);
  if (!curves.empty()) {  // every run of a cell shares the sample times
    std::size_t rows = curves[0]->t.size();
    for (const auto* c : curves) rows = std::min(rows, c->t.size());
    for (std::size_t i = 0; i < rows; ++i) {
      std::vector<double> at;
      for (const auto* c : curves) at.push_back(c->hellinger[i]);
      const SeedSpread s = seedSpread(at);
      st.t.push_back(curves[0]->t[i]);
      st.median.push_back(s.median);
      st.low.push_back(s.min);
      st.high.push_back(s.max);
    }
  }
  return st;
}

// --- the tables --------------------------------------------------------------------------------

namespace {

// "0.123 (0.11–0.14)": the median and the range; "never" for +inf; notes for missing and never-settled seeds.
std::string spreadText(const SeedSpread& s, int ok, const char* format = "%.3g") {
  const auto one = [&](double v) { return std::isinf(v) ? std::string("never") : formatWith(format, v); };
  if (s.values == 0) return ok > 0 ? "missing" : "n/a";
  const std::string of = "/" + std::to_string(ok);
  if (s.infinite == s.values) return "never (" + std::to_string(s.infinite) + of + " not settled)";
  std::string text = one(s.median);
  if (s.values > 1 && one(s.min) != one(s.max)) text += " (" + one(s.min) + "–" + one(s.max) + ")";
  if (s.infinite > 0) text += ", not settled in " + std::to_string(s.infinite) + of;
  if (s.missing > 0) text += ", missing in " + std::to_string(s.missing) + "/" + std::to_string(ok);
  return text;
}

struct MetricColumn {
  const char* name;  // report.csv prefix
  SeedSpread BenchmarkCellStats::*spread;
};
constexpr MetricColumn kMetrics[] = {
    {"hellinger_final", &BenchmarkCellStats::hellinger},
    {"total_variation_final", &BenchmarkCellStats::total_variation},
    {"l2_reference_final", &BenchmarkCellStats::l2_reference},
    {"settling_time_s", &BenchmarkCellStats::settling},
    {"path_length_m", &BenchmarkCellStats::path_length},
    {"effort_m2_per_s", &BenchmarkCellStats::effort},
    {"contacts_per_robot_s", &BenchmarkCellStats::contacts},
    {"max_overlap_m", &BenchmarkCellStats::max_overlap},
};

// The order of the leaderboard: lower median final Hellinger first; cells without one after.
bool ranksBefore(const BenchmarkCellStats& a, const BenchmarkCellStats& b) {
  const double x = a.hellinger.median, y = b.hellinger.median;
  if (std::isnan(x) != std::isnan(y)) return !std::isnan(x);
  return !std::isnan(x) && x < y;
}

}  // namespace

std::string benchmarkReportCsv(const std::vector<BenchmarkCell>& cells, const std::vector<BenchmarkCellStats>& stats,
                               const BenchmarkSetup& setup) {
  std::string csv = "law,controller,estimator,plant,axis,axis_value,knowledge,status,reason,seeds,seeds_ok";
  for (const auto& m : kMetrics) {
    const std::string p = m.name;
    csv += "," + p + "_median," + p + "_min," + p + "_max," + p + "_missing";
  }
  csv += ",settling_not_settled,settling_metric,settling_epsilon\n";
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const BenchmarkCell& c = cells[i];
    const BenchmarkCellStats& s = stats[i];
    csv += csvField(c.law.name) + "," + csvField(c.law.controller) + "," + csvField(c.law.estimator) + "," +
           csvField(c.plant) + "," + csvField(setup.axis) + "," + csvField(c.axis_value) + "," + csvField(c.knowledge) +
           "," + s.status + "," + csvField(s.reason) + "," + std::to_string(s.seeds) + "," + std::to_string(s.ok);
    for (const auto& m : kMetrics) {
      const SeedSpread& v = s.*(m.spread);
      csv += "," + formatNumber(v.median) + "," + formatNumber(v.min) + "," + formatNumber(v.max) + "," + std::to_string(v.missing);
    }
    csv += "," + std::to_string(s.settling.infinite) + "," + csvField(s.settling_metric) + "," +
           formatNumber(s.settling_epsilon) + "\n";
  }
  return csv;
}

std::string benchmarkRunsCsv(const std::vector<BenchmarkCell>& cells, const std::vector<RunSpec>& runs,
                             const std::vector<std::size_t>& cell_of_run, const std::vector<BenchmarkRunResult>& results) {
  std::string csv =
      "run,law,controller,estimator,plant,axis_value,seed,status,exit_code,refusal,hellinger_final,"
      "total_variation_final,l2_reference_final,settling_time_s,path_length_m,effort_m2_per_s,contacts_per_robot_s,"
      "max_overlap_m,wall_seconds\n";
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const BenchmarkCell& c = cells[cell_of_run[i]];
    const BenchmarkRunResult& r = results[i];
    csv += csvField(runs[i].name) + "," + csvField(c.law.name) + "," + csvField(c.law.controller) + "," +
           csvField(c.law.estimator) + "," + csvField(c.plant) + "," + csvField(c.axis_value) + "," +
           std::to_string(runs[i].seed) + "," + r.status + "," + (r.exit_code >= 0 ? std::to_string(r.exit_code) : "") +
           "," + csvField(r.refusal);
    for (const double v : {r.hellinger_final, r.total_variation_final, r.l2_reference_final, r.settling_time_s,
                           r.path_length_m, r.effort_m2_per_s, r.contacts_per_robot_s, r.max_overlap_m, r.wall_seconds})
      csv += "," + formatNumber(v);
    csv += "\n";
  }
  return csv;
}

std::string benchmarkReportMarkdown(const std::vector<BenchmarkCell>& cells,
                                    const std::vector<BenchmarkCellStats>& stats, const BenchmarkSetup& setup) {
  std::string overrides;
  for (const auto& [k, v] : setup.overrides) overrides += (overrides.empty() ? "" : ", ") + ("`" + k + "=" + v + "`");
  std::vector<std::string> values;  // of the axis, in order
  for (const auto& c : cells)
    if (std::find(values.begin(), values.end(), c.axis_value) == values.end()) values.push_back(c.axis_value);
  std::string axis_values;
  for (const auto& v : values) axis_values += (axis_values.empty() ? "" : ", ") + v;
  std::string md = "# Benchmark on `" + setup.scenario + "`: laws x plants\n\n";
  md += (std::isfinite(setup.robots) ? "N = " + formatWith("%.0f", setup.robots) + " robots, " : std::string()) +
        (std::isfinite(setup.duration_s) ? formatNumber(setup.duration_s) + " s, " : std::string()) +
        std::to_string(setup.seeds) + " seed" + (setup.seeds > 1 ? "s" : "") +
        " per cell (seeds 1.." + std::to_string(setup.seeds) + ")" +
        (setup.axis.empty() ? std::string() : "; axis `" + setup.axis + "` = " + axis_values) +
        ". Parameters: " + (overrides.empty() ? std::string("the scenario's defaults") : overrides) + ". swarmfield " +
        (setup.version.empty() ? std::string("version unknown (no run finished)") : setup.version) + ".\n\n";
  if (!setup.command.empty()) md += "Command: `" + setup.command + "`\n\n";
  md += "Every number is the median over the seeds that finished, with the range (min–max) in brackets where more "
        "than one did.\n\n";
  if (!setup.not_registered.empty()) {
    std::string list;
    for (const auto& n : setup.not_registered) list += (list.empty() ? "`" : ", `") + n + "`";
    md += "Default laws not registered in this build, left out: " + list + ".\n\n";
  }
  std::vector<std::string> plants = setup.plants;  // and any plant of a cell the setup does not list
  for (const auto& c : cells)
    if (std::find(plants.begin(), plants.end(), c.plant) == plants.end()) plants.push_back(c.plant);
  std::vector<std::size_t> refused;
  for (const std::string& value : values)
    for (const std::string& plant : plants) {
      std::vector<std::size_t> rows;
      for (std::size_t i = 0; i < cells.size(); ++i)
        if (cells[i].plant == plant && cells[i].axis_value == value) {
          if (stats[i].status == "refused") refused.push_back(i);
          else rows.push_back(i);
        }
      if (rows.empty()) continue;
      std::stable_sort(rows.begin(), rows.end(), [&](std::size_t a, std::size_t b) { return ranksBefore(stats[a], stats[b]); });
      md += "## Plant `" + plant + "`" + (setup.axis.empty() ? std::string() : ", " + setup.axis + " = " + value) + "\n\n";
      md += "| rank | law | robots must know | seeds ok | final Hellinger | final L2 vs p* [1/m] | settling time [s] | "
            "path length [m] | effort ∫\\|v\\|² dt [m²/s] | contacts / robot-second | max overlap [m] |\n"
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
      int rank = 0;
      for (const std::size_t i : rows) {
        const BenchmarkCell& c = cells[i];
        const BenchmarkCellStats& s = stats[i];
        const bool ranked = std::isfinite(s.hellinger.median);
        md += "| " + (ranked ? std::to_string(++rank) : std::string("-")) + " | " + c.law.name + " | " +
              (c.knowledge.empty() ? std::string("(not listed)") : c.knowledge) + " | " + std::to_string(s.ok) + "/" +
              std::to_string(s.seeds) + (s.status == "failed" ? " (failed)" : "") + " | " + spreadText(s.hellinger, s.ok) +
              " | " + spreadText(s.l2_reference, s.ok) + " | " + spreadText(s.settling, s.ok) + " | " +
              spreadText(s.path_length, s.ok) + " | " + spreadText(s.effort, s.ok) + " | " +
              spreadText(s.contacts, s.ok) + " | " + spreadText(s.max_overlap, s.ok, "%.2g") + " |\n";
      }
      md += "\n";
    }
  if (!refused.empty()) {
    md += "## Refused cells\n\nThe scenario refuses these laws with these parts (nothing of them ran, or every run "
          "exited on the refusal):\n\n| law | plants |" +
          (setup.axis.empty() ? std::string() : " " + setup.axis + " |") + " why |\n| --- | --- |" +
          (setup.axis.empty() ? std::string() : " --- |") + " --- |\n";
    // One row per law, axis value and reason: the plants it is refused on together.
    std::vector<std::pair<std::size_t, std::string>> grouped;  // first cell, its plants
    for (const std::size_t i : refused) {
      const auto same = std::find_if(grouped.begin(), grouped.end(), [&](const auto& g) {
        const std::size_t j = g.first;
        return cells[j].law.name == cells[i].law.name && cells[j].axis_value == cells[i].axis_value &&
               stats[j].reason == stats[i].reason;
      });
      if (same == grouped.end()) grouped.emplace_back(i, cells[i].plant);
      else same->second += ", " + cells[i].plant;
    }
    for (const auto& [i, plants_refused] : grouped)
      md += "| " + cells[i].law.name + " | " + plants_refused + " |" +
            (setup.axis.empty() ? std::string() : " " + cells[i].axis_value + " |") + " " + stats[i].reason + " |\n";
    md += "\n";
  }
  const std::string epsilon = std::isfinite(setup.settling_epsilon) ? formatNumber(setup.settling_epsilon) : "?";
  const std::string metric = setup.settling_metric.empty() ? std::string("the settling metric") : setup.settling_metric;
  md +=
      "Columns:\n\n"
      "- **law**: the controller, with `:ESTIMATOR` where it runs on an estimator other than the scenario's; ranked "
      "by the median final Hellinger distance.\n"
      "- **robots must know**: what a robot running the law must know to run it (the law's declared knowledge, "
      "as the scenario lists it: from nothing or a local sensor value up to the central estimate).\n"
      "- **final Hellinger**: between the robots' bin histogram and p*'s bin masses at the end (summary.json "
      "`evaluation.hellinger_final`): no density estimate, so a law without a KDE is judged alike. Its floor for "
      "N robots in B bins is about sqrt((B - 1) / (8 N)).\n"
      "- **final L2 vs p***: ||p_hat_ref - p*||_L2 at the end, p_hat_ref the reflected KDE of every robot at the fixed "
      "reference bandwidth (`evaluation.l2_error_reference_final`): the same yardstick for every law.\n"
      "- **settling time**: the first sample time from which `" + metric + "` stays at or below " + epsilon +
      " to the end of the run (`evaluation.settling_time_s`; the scenario's `settling-metric` and `settling-epsilon`). "
      "A seed that never settled counts as later than any time in the median and the range (`never`); the cell "
      "says in how many seeds it never settled, and its median is `never` when half of them or more did not.\n"
      "- **path length**, **effort**: the mean path length of a robot and its mean integrated |v|² (summary.json "
      "`effort.path_length_mean_m`, `effort.integrated_speed_squared_mean_m2_per_s`); `missing` where the runs do not "
      "report them (a build without the effort behaviour), never 0.\n"
      "- **contacts / robot-second**: the time mean of metrics.csv's `contacts` (overlapping pairs and wall overlaps "
      "by position) over N: contact-seconds per robot-second, 0 for point robots.\n"
      "- **max overlap**: the deepest overlap over the run (metrics.csv `max_overlap`).\n"
      "- **seeds ok**: runs that finished; failed or interrupted runs are left out (runs.csv lists each run).\n\n";
  md += "Figures (PNG, and SVG beside each): ";
  std::string list;
  for (const auto& f : setup.figures) list += (list.empty() ? "`" : ", `") + f + "`";
  md += (list.empty() ? std::string("none") : list) + ".";
  if (!setup.figures_note.empty()) md += " " + setup.figures_note;
  md += " Per-run numbers: `runs.csv`; the runs themselves: `runs/`.\n";
  return md;
}

// --- the figures -------------------------------------------------------------------------------

std::vector<std::string> writeBenchmarkFigures(const std::string& out, const std::vector<BenchmarkCell>& cells,
                                               const std::vector<BenchmarkCellStats>& stats,
                                               const BenchmarkSetup& setup, std::string* note) {
  namespace r = swarm::render;
  std::vector<std::string> laws, values;  // in the cells' order: one colour and style per law in every figure
  for (const auto& c : cells) {
    if (std::find(laws.begin(), laws.end(), c.law.name) == laws.end()) laws.push_back(c.law.name);
    if (std::find(values.begin(), values.end(), c.axis_value) == values.end()) values.push_back(c.axis_value);
  }
  const auto styled = [&](const std::string& law) {
    r::PlotSeries s;
    bool refused_everywhere = true;  // said in the legend, as the law has no curve anywhere
    for (std::size_t i = 0; i < cells.size(); ++i)
      if (cells[i].law.name == law && stats[i].status != "refused") refused_everywhere = false;
    s.label = law + (refused_everywhere ? " (refused)" : "");
    const auto k = static_cast<std::size_t>(std::find(laws.begin(), laws.end(), law) - laws.begin());
    s.has_color = true;
    s.color = r::paletteColor(k);
    s.marker = r::seriesMarker(k);
    return s;
  };
  const auto find = [&](const std::string& law, const std::string& plant, const std::string& value) -> std::ptrdiff_t {
    for (std::size_t i = 0; i < cells.size(); ++i)
      if (cells[i].law.name == law && cells[i].plant == plant && cells[i].axis_value == value)
        return static_cast<std::ptrdiff_t>(i);
    return -1;
  };
  const std::string seeds = std::to_string(setup.seeds) + " seed" + (setup.seeds > 1 ? "s" : "");
  // A row of plants (for an axis, one row per value); four or more plants without an axis in two rows.
  const int plant_count = static_cast<int>(setup.plants.size());
  const int columns = setup.axis.empty() && plant_count > 3 ? (plant_count + 1) / 2 : plant_count;
  const int plant_columns = plant_count > 3 ? (plant_count + 1) / 2 : plant_count;  // figures of one panel per plant
  std::vector<std::string> written, notes;

  // (a) Hellinger against time: a panel per plant (a row per axis value), a curve per law.
  std::vector<r::PlotPanel> panels;
  for (const std::string& value : values)
    for (const std::string& plant : setup.plants) {
      r::PlotPanel panel;
      panel.title = plant + (setup.axis.empty() ? std::string() : ", " + setup.axis + " = " + value);
      std::string refused;
      for (const std::string& law : laws) {
        r::PlotSeries s = styled(law);  // an empty series keeps the law in the legend, in its place
        const std::ptrdiff_t i = find(law, plant, value);
        if (i >= 0 && stats[static_cast<std::size_t>(i)].status == "refused") refused += (refused.empty() ? "" : ", ") + law;
        if (i >= 0) {
          const BenchmarkCellStats& st = stats[static_cast<std::size_t>(i)];
          s.x = st.t;
          s.y = st.median;
          s.y_low = st.low;
          s.y_high = st.high;
        }
        panel.series.push_back(s);
      }
      if (!refused.empty()) panel.title += " (refused: " + refused + ")";
      panels.push_back(panel);
    }
  r::PanelPlotOptions errors;
  errors.title = setup.scenario + ": Hellinger distance of the robots' bin histogram to p* against time";
  errors.note = "median of " + seeds + " per law, band min..max; every panel on the same scales";
  errors.x_label = "time t (s)";
  errors.y_label = "Hellinger distance";
  errors.columns = columns;
  r::writePanelPlot(out + "/errors.png", panels, errors);
  written.push_back("errors.png");

  // (b) Final Hellinger against effort: a panel per plant, a point per law (and axis value).
  panels.clear();
  bool any_effort = false;
  for (const std::string& plant : setup.plants) {
    r::PlotPanel panel;
    panel.title = plant;
    for (const std::string& law : laws) {
      r::PlotSeries s = styled(law);
      s.lines = false;
      for (const std::string& value : values) {
        const std::ptrdiff_t i = find(law, plant, value);
        if (i < 0) continue;
        const BenchmarkCellStats& st = stats[static_cast<std::size_t>(i)];
        if (!std::isfinite(st.effort.median) || !std::isfinite(st.hellinger.median)) continue;
        s.x.push_back(st.effort.median);
        s.y.push_back(st.hellinger.median);
        any_effort = true;
      }
      panel.series.push_back(s);
    }
    panels.push_back(panel);
  }
  r::PanelPlotOptions accuracy;
  accuracy.title = setup.scenario + ": final Hellinger distance against effort";
  accuracy.note = any_effort ? "medians of " + seeds + " per law" + (setup.axis.empty() ? "" : ", a point per " + setup.axis)
                             : "no run reported its effort (summary.json effort.*): nothing to draw";
  accuracy.x_label = "effort: mean integrated |v|\u00b2 of a robot (m\u00b2/s)";
  accuracy.y_label = "final Hellinger distance";
  accuracy.columns = plant_columns;
  r::writePanelPlot(out + "/accuracy_vs_effort.png", panels, accuracy);
  written.push_back("accuracy_vs_effort.png");
  if (!any_effort) notes.push_back("`accuracy_vs_effort` is empty: no run reported its effort.");

  // (c) Settling time against N: only where the axis is the robot count.
  if (setup.axis == "robots") {
    panels.clear();
    std::set<std::string> settled;  // laws with a settling time somewhere; the others say so in the legend
    for (std::size_t i = 0; i < cells.size(); ++i)
      if (std::isfinite(stats[i].settling.median)) settled.insert(cells[i].law.name);
    for (const std::string& plant : setup.plants) {
      r::PlotPanel panel;
      panel.title = plant;
      for (const std::string& law : laws) {
        r::PlotSeries s = styled(law);
        if (settled.count(law) == 0 && s.label == law) s.label += " (never settled)";
        for (const std::string& value : values) {
          const std::ptrdiff_t i = find(law, plant, value);
          if (i < 0) continue;
          const SeedSpread& t = stats[static_cast<std::size_t>(i)].settling;
          const auto finite = [](double v) { return std::isfinite(v) ? v : kNaN; };
          s.x.push_back(std::strtod(value.c_str(), nullptr));
          s.y.push_back(finite(t.median));
          s.y_low.push_back(finite(t.min));
          s.y_high.push_back(finite(t.max));
        }
        panel.series.push_back(s);
      }
      panels.push_back(panel);
    }
    r::PanelPlotOptions settling;
    settling.title = setup.scenario + ": settling time against the number of robots";
    settling.note = "median of " + seeds + ", band min..max; a gap where half the seeds or more never settled";
    settling.x_label = "robots N";
    settling.y_label = "settling time (s)";
    settling.log_y = false;
    settling.pad_x = true;
    settling.columns = plant_columns;
    r::writePanelPlot(out + "/settling_vs_n.png", panels, settling);
    written.push_back("settling_vs_n.png");
  } else {
    notes.push_back("`settling_vs_n` is drawn where the axis is the robot count (`--axis robots=...` or `--n-sweep`).");
  }
  if (note != nullptr) {
    note->clear();
    for (const auto& n : notes) *note += (note->empty() ? "" : " ") + n;
  }
  return written;
}

// --- the command -------------------------------------------------------------------------------

namespace {

// "feedback, markov, ...": kBenchmarkLaws, for the help and the messages.
std::string defaultLawsText() {
  std::string text;
  for (const char* name : kBenchmarkLaws) text += (text.empty() ? "" : ", ") + std::string(name);
  return text;
}

struct Options {
  std::string scenario, out_dir, laws, plants, duration, axis;
  int seeds = 0, jobs = 0;  // seeds 0: the preset's
  bool quick = false, n_sweep = false, help = false;
  std::vector<Assignment> sets;
};

std::vector<ToolOption> toolOptions(Options& o) {
  std::vector<ToolOption> options;
  options.push_back(textOption("scenario", "NAME",
                               "scenario executable next to benchmark, or a path to a program of one's own "
                               "with laws of its own (default transport)",
                               o.scenario));
  ToolOption laws{"laws", "A,B:EST",
                  "the laws, each a controller, or CONTROLLER:ESTIMATOR to run it on that estimator (default: those of " +
                      defaultLawsText() + " the scenario has)",
                  nullptr};
  laws.apply = [&o](const std::string& value) {
    parseBenchmarkLaws(value, "--laws");
    o.laws = value;
  };
  options.push_back(laws);
  ToolOption plants{"plants", "A,B", "the plants (default ideal,box2d,diff-drive,double-integrator)", nullptr};
  plants.apply = [&o](const std::string& value) {
    parseNameList(value, "--plants");
    o.plants = value;
  };
  options.push_back(plants);
  const auto preset = [](const BenchmarkPreset& p) {
    return std::to_string(p.robots) + " robots, " + formatNumber(p.duration_s) + " s, " + std::to_string(p.seeds) + " seeds";
  };
  options.push_back(integerOption("seeds",
                                  "seeds per cell: 1..K (default " + std::to_string(kBenchmarkDefault.seeds) +
                                      "; --quick " + std::to_string(kBenchmarkQuick.seeds) + ")",
                                  o.seeds, 1, 1000));
  ToolOption duration{"duration", "S",
                      "simulated time of every run, s (default " + formatNumber(kBenchmarkDefault.duration_s) +
                          "; --quick " + formatNumber(kBenchmarkQuick.duration_s) + ")",
                      nullptr};
  duration.apply = [&o](const std::string& value) {
    ScenarioConfig probe;
    setParameter(probe, "duration", value, "--duration");
    o.duration = value;
  };
  options.push_back(duration);
  ToolOption axis{"axis", "NAME=V1,V2",
                  "one more axis: any parameter of the scenario and its values (robots=256,512,1024 also draws "
                  "settling time against N)",
                  nullptr};
  axis.apply = [&o](const std::string& value) {
    parseBenchmarkAxis(value, "--axis");
    o.axis = value;
  };
  options.push_back(axis);
  std::string multiples;
  for (const double m : kBenchmarkNSweep) multiples += (multiples.empty() ? "" : ", ") + formatNumber(m) + " N";
  options.push_back(switchOption("n-sweep", "the axis robots = " + multiples + " (N the benchmark's robot count)", o.n_sweep));
  options.push_back(switchOption("quick", "a small benchmark: " + preset(kBenchmarkQuick) + " (default " +
                                              preset(kBenchmarkDefault) + ")",
                                 o.quick));
  options.push_back(textOption("out", "DIR", "output directory (default out/benchmark_<scenario>)", o.out_dir));
  options.push_back(integerOption("jobs", "runs at once (default: all cores)", o.jobs, 1, 4096));
  options.push_back(setOption(o.sets));
  return options;
}

std::string usage(const std::vector<ToolOption>& options) {
  return "usage: benchmark [options]\n\n"
         "Runs every law on every plant with K seeds (and at each value of --axis), on every core, and ranks the\n"
         "laws on metrics that need no density estimate of theirs: final Hellinger distance of the bin histogram,\n"
         "final L2 against p* (the reference KDE), settling time, effort, contacts. A law the scenario refuses\n"
         "with a part (a law that needs headings on a plant without them, ...) is reported as refused. Every\n"
         "run has the scenario's own parameters but N and the duration (--set robots=N, --duration).\n"
         "Writes DIR/report.md, DIR/report.csv, DIR/runs.csv, DIR/errors.png, DIR/accuracy_vs_effort.png\n"
         "(and DIR/settling_vs_n.png with an N axis), each PNG with its SVG, and the runs in DIR/runs/.\n"
         "Finished runs are skipped on restart. See docs/benchmark.md.\n\n" +
         toolOptionsHelp(options) +
         "\nexit codes: 0 all runs ok, 1 some run failed, 2 bad input, 130/143 interrupted (restart to resume)\n";
}

std::string commandLine(int argc, char** argv) {
  std::string text = "benchmark";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    text += " " + (a.find_first_of(" \t'\"") == std::string::npos ? a : "'" + a + "'");
  }
  return text;
}

int runBenchmark(int argc, char** argv) {
  const auto start = std::chrono::steady_clock::now();
  Options opt;
  const std::vector<ToolOption> options = toolOptions(opt);
  parseToolOptions(argc, argv, options, nullptr, &opt.help);
  if (opt.help) {
    writeToStdout(usage(options));
    return kExitOk;
  }
  const BenchmarkPreset preset = opt.quick ? kBenchmarkQuick : kBenchmarkDefault;
  const int seeds = opt.seeds > 0 ? opt.seeds : preset.seeds;
  const std::string self = selfExecutablePath(argv[0]);
  const std::string scenario = opt.scenario.empty() ? "transport" : opt.scenario;
  const ScenarioProgram program = findScenarioProgram(scenario, self);
  const std::string& exe = program.executable;
  const std::string scenario_name = std::filesystem::path(scenario).filename().string();

  // The laws and plants, checked against the scenario's own registry.
  std::vector<BenchmarkLaw> laws;
  std::vector<std::string> not_registered;
  if (opt.laws.empty()) {
    const auto& known = program.catalog.partsOf("controller");
    std::string defaults;
    for (const char* name : kBenchmarkLaws) {
      if (std::find(known.begin(), known.end(), name) != known.end()) defaults += (defaults.empty() ? "" : ",") + std::string(name);
      else not_registered.emplace_back(name);
    }
    if (defaults.empty())
      throw InputError("none of the default laws (" + defaultLawsText() + ") is registered in " + scenario_name +
                       ": name the laws with --laws");
    laws = parseBenchmarkLaws(defaults, "--laws");
  } else {
    laws = parseBenchmarkLaws(opt.laws, "--laws");
  }
  for (const auto& law : laws) {
    program.requirePart("controller", law.controller, "--laws");
    if (!law.estimator.empty()) program.requirePart("estimator", law.estimator, "--laws");
  }
  std::vector<std::string> plants;
  if (opt.plants.empty()) plants.assign(kBenchmarkPlants.begin(), kBenchmarkPlants.end());
  else plants = parseNameList(opt.plants, "--plants");
  for (const auto& plant : plants) program.requirePart("plant", plant, "--plants");

  // The axis, then the fixed parameters of every run.
  if (opt.n_sweep && !opt.axis.empty()) throw InputError("--n-sweep is an axis of its own: give it or --axis, not both");
  BenchmarkAxis axis;
  if (!opt.axis.empty()) {
    axis = parseBenchmarkAxis(opt.axis, "--axis");
    const std::string name = program.catalog.canonical(axis.name);
    if (name.empty()) {
      const std::string hint = program.catalog.suggest(axis.name);
      throw InputError("--axis = '" + opt.axis + "': unknown parameter '" + axis.name + "'" +
                       (hint.empty() ? "" : " (" + hint + ")"));
    }
    axis.name = name;
  }
  const std::vector<std::string> controlled = {"controller", "estimator", "plant", "seed", "out", "quiet", "config"};
  if (!axis.name.empty() && std::find(controlled.begin(), controlled.end(), axis.name) != controlled.end())
    throw InputError("--axis = '" + opt.axis + "': " + axis.name + " is an axis of the benchmark already (--laws, " +
                     "--plants, --seeds)");
  std::vector<std::string> set_controlled = controlled;
  set_controlled.push_back("duration");
  if (!axis.name.empty()) set_controlled.push_back(axis.name);
  std::vector<Assignment> fixed = checkAssignments(
      program.catalog, opt.sets, set_controlled, [&](const std::string& key) {
        return std::string("set by the benchmark") +
               (key == "duration" ? " (use --duration)"
                : key == "seed"   ? " (use --seeds K: seeds 1..K)"
                : key == axis.name ? " (it is the --axis)"
                : key == "controller" || key == "estimator" ? " (use --laws CONTROLLER:ESTIMATOR)"
                : key == "plant"  ? " (use --plants)"
                                  : "");
      });
  const bool robots_set = std::any_of(fixed.begin(), fixed.end(), [](const Assignment& a) { return a.first == "robots"; });
  if (!robots_set && axis.name != "robots") fixed.insert(fixed.begin(), {"robots", std::to_string(preset.robots)});
  if (axis.name == "duration" && !opt.duration.empty())
    throw InputError("--duration and --axis duration: give the durations once, in --axis");
  if (axis.name != "duration")
    fixed.emplace_back("duration", opt.duration.empty() ? formatNumber(preset.duration_s) : opt.duration);
  std::vector<std::string> query{"--print-config"};
  for (const auto& [k, v] : fixed) query.push_back("--set"), query.push_back(k + "=" + v);
  const ScenarioFacts facts = queryScenarioFacts(exe, scenario_name, query);
  if (opt.n_sweep) {
    axis.name = "robots";
    for (const double m : kBenchmarkNSweep) axis.values.push_back(std::to_string(std::max(1L, std::lround(m * facts.robots))));
    fixed.erase(std::remove_if(fixed.begin(), fixed.end(), [](const Assignment& a) { return a.first == "robots"; }),
                fixed.end());
    query = {"--print-config"};
    for (const auto& [k, v] : fixed) query.push_back("--set"), query.push_back(k + "=" + v);
  }
  for (const auto& value : axis.values)  // a value the scenario refuses on its own is bad input, not a refused cell
    if (const auto message = settingRejection(exe, query, {{axis.name, value}}))
      throw InputError("--axis " + axis.name + " = '" + value + "' is rejected by " + scenario_name + ": " +
                       errorMessageOf(*message));

  // The cells, each checked by the scenario (--print-config): a refusal is reported, not run.
  std::vector<BenchmarkCell> cells;
  const std::vector<std::string> axis_values = axis.values.empty() ? std::vector<std::string>{""} : axis.values;
  for (const std::string& value : axis_values)
    for (const std::string& plant : plants)
      for (const BenchmarkLaw& law : laws) {
        BenchmarkCell cell;
        cell.law = law;
        cell.plant = plant;
        cell.axis_value = value;
        cell.knowledge = program.catalog.knowledgeOf(law.controller, law.estimator.empty() ? facts.estimator : law.estimator);
        cells.push_back(cell);
      }
  const auto variedOf = [&](const BenchmarkCell& cell) {
    std::vector<Assignment> varied{{"controller", cell.law.controller}};
    if (!cell.law.estimator.empty()) varied.emplace_back("estimator", cell.law.estimator);
    varied.emplace_back("plant", cell.plant);
    if (!axis.name.empty()) varied.emplace_back(axis.name, cell.axis_value);
    return varied;
  };
  for (auto& cell : cells)
    if (const auto message = settingRejection(exe, query, variedOf(cell))) cell.refused = errorMessageOf(*message);
  if (std::all_of(cells.begin(), cells.end(), [](const BenchmarkCell& c) { return !c.refused.empty(); })) {
    std::set<std::string> reasons;
    for (const auto& c : cells) reasons.insert(c.refused);
    std::string text;
    for (const auto& r : reasons) text += (text.empty() ? "" : "; ") + r;
    throw InputError(scenario_name + " refuses every cell asked for: " + text);
  }
  for (const auto& cell : cells)
    if (!cell.refused.empty())
      std::fprintf(stderr, "benchmark: %s on %s%s is refused: %s\n", cell.law.name.c_str(), cell.plant.c_str(),
                   cell.axis_value.empty() ? "" : (" (" + axis.name + " = " + cell.axis_value + ")").c_str(),
                   cell.refused.c_str());
  for (const auto& name : not_registered)
    std::fprintf(stderr, "benchmark: note: the default law %s is not registered in %s; left out\n", name.c_str(),
                 scenario_name.c_str());

  std::vector<RunSpec> runs;
  std::vector<std::size_t> cell_of_run;
  for (std::size_t c = 0; c < cells.size(); ++c) {
    if (!cells[c].refused.empty()) continue;
    for (int seed = 1; seed <= seeds; ++seed) {
      RunSpec r;
      r.varied = variedOf(cells[c]);
      r.fixed = fixed;
      r.seed = static_cast<std::uint64_t>(seed);
      r.label = cells[c].key();
      r.name = runDirectoryName(r.varied, r.seed);
      runs.push_back(r);
      cell_of_run.push_back(c);
    }
  }
  makeNamesUnique(runs);

  const std::string out = normaliseOutputDirectory(opt.out_dir.empty() ? "out/benchmark_" + scenario_name : opt.out_dir);
  const OutputDirectoryLock lock(out);
  RunManifest manifest(out, "benchmark", std::vector<std::string>(argv + 1, argv + argc), std::vector<std::string>{});
  const BatchRuns batch = runReportBatch("benchmark", exe, runs, out, out + "/runs", opt.jobs, false);
  std::vector<BenchmarkRunResult> results;
  int failed = 0;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    results.push_back(resultOf(batch.figures[i], out + "/runs/" + runs[i].name));
    if (results.back().status == "failed") ++failed;
    if (results.back().status == "refused")
      std::fprintf(stderr, "benchmark: run %s was refused by %s: %s\n", runs[i].name.c_str(), scenario_name.c_str(),
                   results.back().refusal.c_str());
  }
  std::vector<BenchmarkCellStats> stats;
  for (std::size_t c = 0; c < cells.size(); ++c) {
    std::vector<const BenchmarkRunResult*> of_cell;
    for (std::size_t i = 0; i < runs.size(); ++i)
      if (cell_of_run[i] == c) of_cell.push_back(&results[i]);
    stats.push_back(aggregateBenchmarkCell(cells[c], of_cell, seeds));
  }
  BenchmarkSetup setup;
  setup.scenario = scenario_name;
  setup.robots = axis.name == "robots" ? kNaN : facts.robots;
  setup.duration_s = axis.name == "duration" ? kNaN : facts.duration_s;
  setup.seeds = seeds;
  setup.axis = axis.name;
  setup.plants = plants;
  setup.overrides = fixed;
  setup.not_registered = not_registered;
  setup.settling_metric = facts.settling_metric;
  setup.settling_epsilon = facts.settling_epsilon;
  setup.command = commandLine(argc, argv);
  for (const auto& r : results)
    if (setup.version.empty()) setup.version = r.version;
  setup.figures = writeBenchmarkFigures(out, cells, stats, setup, &setup.figures_note);
  writeFileAtomically(out + "/runs.csv", benchmarkRunsCsv(cells, runs, cell_of_run, results));
  writeFileAtomically(out + "/report.csv", benchmarkReportCsv(cells, stats, setup));
  writeFileAtomically(out + "/report.md", benchmarkReportMarkdown(cells, stats, setup));

  const PoolResult& result = batch.result;
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::fprintf(stderr, "%s; report in %s/report.md\n", finalLine("benchmark", result, seconds).c_str(), out.c_str());
  const int code = result.stop_signal != 0 ? exitCodeForSignal(result.stop_signal)
                   : failed > 0             ? kExitRuntimeError
                                            : kExitOk;
  manifest.finish(result.stop_signal != 0 ? RunState::Interrupted
                  : failed > 0            ? RunState::Failed
                                          : RunState::Complete,
                  code, failed > 0 ? std::to_string(failed) + " runs failed" : "");
  return code;
}

}  // namespace

int benchmarkMain(int argc, char** argv) {
  return runProgram("benchmark", [&] { return runBenchmark(argc, argv); });
}

}  // namespace swarm::scenario::batch
