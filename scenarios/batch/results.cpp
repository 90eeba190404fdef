// Reading a run back from its files (summary.json, metrics.csv, exit_code.txt) and the statistics
// of the tables: plateau, time to 2x plateau, mean and std.
#include <swarm/scenario/batch.hpp>

#include "batch_internal.hpp"

#include <swarm/scenario/outputs.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

namespace swarm::scenario::batch {
namespace fs = std::filesystem;

// --- results -------------------------------------------------------------------------------

std::optional<Summary> parseSummary(const std::string& json_text) {
  const auto document = readJsonScalars(json_text);
  if (!document) return std::nullopt;
  std::map<std::string, std::string> scalars(document->begin(), document->end());
  const auto it = scalars.find("interrupted");
  if (it == scalars.end() || (it->second != "true" && it->second != "false")) return std::nullopt;
  Summary s;
  s.interrupted = it->second == "true";
  const auto number = [&](const char* key, double* out) {
    const auto f = scalars.find(key);
    if (f == scalars.end()) return false;
    *out = f->second == "null" ? kNaN : std::strtod(f->second.c_str(), nullptr);
    return true;
  };
  if (!number("l2_error_initial", &s.l2_error_initial) || !number("l2_error_final", &s.l2_error_final))
    return std::nullopt;
  number("wall_seconds", &s.wall_seconds);
  number("realtime_factor", &s.realtime_factor);
  number("simulated_seconds", &s.simulated_seconds);
  if (const auto required = jsonNumber(*document, "required_area_fraction")) s.required_area_fraction = *required;
  if (const auto capped = scalars.find("packing.capped"); capped != scalars.end()) s.capped = capped->second == "true";
  const auto unquoted = [](const std::string& text) {  // readJsonScalars keeps a string's leading '"'
    return !text.empty() && text.front() == '"' ? text.substr(1) : text;
  };
  const auto nested = [&](const char* path, double* out) {  // a full path: "evaluation.hellinger_final"
    if (const auto v = jsonNumber(*document, path)) *out = *v;
  };
  nested("evaluation.hellinger_final", &s.hellinger_final);
  nested("evaluation.total_variation_final", &s.total_variation_final);
  nested("evaluation.l2_error_reference_final", &s.l2_error_reference_final);
  nested("evaluation.settling_epsilon", &s.settling_epsilon);
  nested("evaluation.max_overlap_run_m", &s.max_overlap_run_m);
  nested("effort.path_length_mean_m", &s.path_length_mean_m);
  nested("effort.integrated_speed_squared_mean_m2_per_s", &s.integrated_speed_squared_mean_m2_per_s);
  nested("parameters.robots", &s.robots);
  if (const auto settling = scalars.find("evaluation.settling_time_s"); settling != scalars.end())
    s.settling_time_s = settling->second == "null" ? std::numeric_limits<double>::infinity()
                                                   : jsonNumber(*document, "evaluation.settling_time_s").value_or(kNaN);
  const auto version = scalars.find("version"), commit = scalars.find("git_commit");
  if (version != scalars.end())
    s.version = unquoted(version->second) + (commit != scalars.end() ? " (git " + unquoted(commit->second) + ")" : "");
  if (const auto metric = scalars.find("evaluation.settling_metric"); metric != scalars.end())
    s.settling_metric = unquoted(metric->second);
  return s;
}

std::optional<Summary> readSummary(const std::string& path) {
  bool ok = false;
  const std::string text = readWholeFile(path, &ok);
  if (!ok) return std::nullopt;
  return parseSummary(text);
}

const std::vector<double>& Metrics::column(const std::string& name) const {
  const auto it = values.find(name);
  if (it == values.end()) throw std::runtime_error("metrics.csv has no column '" + name + "'");
  return it->second;
}

Metrics parseMetrics(const std::string& csv_text) {
  Metrics m;
  std::istringstream in(csv_text);
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error("metrics.csv: empty");
  {
    std::istringstream header(line);
    std::string col;
    while (std::getline(header, col, ',')) m.columns.push_back(col), m.values[col];
  }
  if (m.columns.empty()) throw std::runtime_error("metrics.csv: no columns");
  int row = 1;
  while (std::getline(in, line)) {
    ++row;
    if (line.empty()) continue;
    std::vector<double> fields;
    std::size_t start = 0;
    while (true) {
      const std::size_t comma = line.find(',', start);
      const std::string f = line.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      char* end = nullptr;
      const double v = std::strtod(f.c_str(), &end);
      if (f.empty() || end != f.c_str() + f.size()) {
        fields.clear();
        break;
      }
      fields.push_back(v);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    if (fields.size() != m.columns.size()) {
      // A partly flushed last line of an interrupted run is tolerated; anything else is an error.
      if (in.peek() == EOF) break;
      throw std::runtime_error("metrics.csv: row " + std::to_string(row) + " is malformed");
    }
    for (std::size_t i = 0; i < fields.size(); ++i) m.values[m.columns[i]].push_back(fields[i]);
  }
  return m;
}

std::optional<Metrics> readMetrics(const std::string& path) {
  bool ok = false;
  const std::string text = readWholeFile(path, &ok);
  if (!ok) return std::nullopt;
  try {
    return parseMetrics(text);
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

double plateau(const std::vector<double>& l2_error, double last_fraction) {
  if (l2_error.empty()) return kNaN;
  const auto n = l2_error.size();
  const auto count = std::clamp<std::size_t>(static_cast<std::size_t>(std::ceil(last_fraction * static_cast<double>(n) - 1e-9)), 1, n);
  double sum = 0;
  for (std::size_t i = n - count; i < n; ++i) sum += l2_error[i];
  return sum / static_cast<double>(count);
}

double timeToWithin(const std::vector<double>& t, const std::vector<double>& l2_error, double factor,
                    double plateau_level) {
  const std::size_t n = std::min(t.size(), l2_error.size());
  if (!std::isfinite(plateau_level)) return kNaN;
  for (std::size_t i = 0; i < n; ++i)
    if (l2_error[i] <= factor * plateau_level) return t[i];
  return kNaN;
}

RunFigures readRunFigures(const std::string& run_dir) {
  RunFigures f;
  {
    std::ifstream code(run_dir + "/exit_code.txt");
    if (!(code >> f.exit_code)) f.exit_code = -1;
  }
  const auto summary = readSummary(run_dir + "/summary.json");
  if (summary) {
    f.summary = *summary;
    f.status = summary->interrupted ? "interrupted" : "ok";
  } else if (f.exit_code != -1 || fs::exists(run_dir + "/log.txt")) {
    f.status = "failed";
  }
  if (summary && f.status == "ok" && f.exit_code > 0) f.status = "failed";
  // A run that wrote no metrics has no curve (missing, or failed before its first sample); a
  // metrics.csv that cannot be read, or lacks a column the tables need, is reported in `problem`.
  bool ok = false;
  const std::string text = readWholeFile(run_dir + "/metrics.csv", &ok);
  if (!ok) return f;
  Metrics metrics;
  try {
    metrics = parseMetrics(text);
  } catch (const std::runtime_error& error) {
    f.problem = error.what();
    return f;
  }
  for (const char* name : {"t", "l2_error", "contacts", "max_overlap", "limited_fraction"})
    if (metrics.values.count(name) == 0) {
      f.problem = std::string("metrics.csv has no column '") + name + "'";
      return f;
    }
  if (metrics.rows() == 0) return f;
  f.t = metrics.column("t");
  f.l2_error = metrics.column("l2_error");
  if (metrics.values.count("hellinger") != 0) f.hellinger = metrics.column("hellinger");
  f.plateau = plateau(f.l2_error);
  f.time_to_2x = timeToWithin(f.t, f.l2_error, 2.0, f.plateau);
  const auto& overlap = metrics.column("max_overlap");
  f.mean_contacts = meanStd(metrics.column("contacts")).first;
  f.max_overlap = *std::max_element(overlap.begin(), overlap.end());
  f.mean_limited_fraction = meanStd(metrics.column("limited_fraction")).first;
  if (metrics.values.count("heading_error") != 0 && f.t.size() > 1) {
    const auto& heading = metrics.column("heading_error");
    f.mean_heading_error = meanStd(std::vector<double>(heading.begin() + 1, heading.end())).first;
  }
  return f;
}


std::vector<RunFigures> readAllRunFigures(const std::vector<RunSpec>& runs, const std::string& runs_dir,
                                          const std::string& tool) {
  std::vector<RunFigures> figures;
  for (const auto& r : runs) {
    figures.push_back(readRunFigures(runs_dir + "/" + r.name));
    if (!figures.back().problem.empty())
      std::fprintf(stderr, "%s: warning: run %s: %s\n", tool.c_str(), r.name.c_str(), figures.back().problem.c_str());
  }
  return figures;
}

std::pair<double, double> meanStd(const std::vector<double>& values) {
  double sum = 0;
  int n = 0;
  for (double v : values)
    if (std::isfinite(v)) sum += v, ++n;
  if (n == 0) return {kNaN, kNaN};
  const double mean = sum / n;
  if (n == 1) return {mean, 0.0};
  double ss = 0;
  for (double v : values)
    if (std::isfinite(v)) ss += (v - mean) * (v - mean);
  return {mean, std::sqrt(ss / (n - 1))};
}

}  // namespace swarm::scenario::batch
