// The grid file of `sweep`: parsing, validation against the parameter table, expansion into runs
// and their directory names.
#include <swarm/scenario/batch.hpp>

#include "batch_internal.hpp"

#include <swarm/common/text.hpp>
#include <swarm/scenario/config.hpp>

#include <toml++/toml.h>

#include <algorithm>
#include <cstdio>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

namespace swarm::scenario::batch {
namespace {

std::string scalarText(const toml::node& node, const std::string& where) {
  if (auto v = node.as_string()) return v->get();
  if (auto v = node.as_integer()) return std::to_string(v->get());
  if (auto v = node.as_floating_point()) return formatNumber(v->get());
  if (auto v = node.as_boolean()) return v->get() ? "true" : "false";
  throw InputError(where + ": expected a number, string or boolean");
}

// Sweep-controlled keys: they would break the run directory layout or the seeds list.
std::string controlledKeyMessage(const std::string& name) {
  const std::string n = [&] {
    std::string s = name;
    std::replace(s.begin(), s.end(), '_', '-');
    return s;
  }();
  if (n == "seed") return "the seed is set per run by 'seeds = [...]' at the top level";
  if (n == "out") return "each run's output directory is chosen by the sweep (use --out for the sweep)";
  if (n == "quiet") return "runs are always --quiet; their output goes to log.txt";
  if (n == "config") return "put the parameters in [fixed] instead";
  return "";
}

std::string normalised(std::string name) {
  std::replace(name.begin(), name.end(), '_', '-');
  return name;
}

// The canonical name of a key: this process's table, else the scenario's catalog; "" if neither knows it.
std::string canonicalName(const std::string& key, const ScenarioCatalog* catalog) {
  if (const ParameterSpec* spec = findParameter(key)) return spec->name;
  if (catalog != nullptr)
    if (const auto it = catalog->parameters.find(normalised(key)); it != catalog->parameters.end()) return it->second;
  return "";
}

// Checks one parameter name and value against the scenario parameter table (and the scenario's own
// catalog, for a program with parts of its own: those values it checks itself).
void checkParameter(const std::string& path, const std::string& table, const std::string& key,
                    const std::string& value, const ScenarioCatalog* catalog) {
  const std::string where = "grid file '" + path + "': [" + table + "] '" + key + "'";
  if (const std::string m = controlledKeyMessage(key); !m.empty()) throw InputError(where + ": not allowed here: " + m);
  const ParameterSpec* spec = findParameter(key);
  if (spec == nullptr) {
    if (!canonicalName(key, catalog).empty()) return;
    const std::string hint = suggestParameter(key);
    throw InputError("grid file '" + path + "': [" + table + "]: unknown parameter '" + key + "'" +
                     (hint.empty() ? "" : " (" + hint + ")"));
  }
  if (catalog != nullptr)
    if (const auto it = catalog->parts.find(spec->name); it != catalog->parts.end())
      if (std::find(it->second.begin(), it->second.end(), value) != it->second.end()) return;
  ScenarioConfig probe;
  setParameter(probe, key, value, where);  // range check; throws InputError naming where/key/value
}

}  // namespace

// --- grid files --------------------------------------------------------------------------------

ScenarioCatalog ScenarioCatalog::parse(const std::string& listing) {
  ScenarioCatalog catalog;
  std::istringstream lines(listing);
  for (std::string kind; lines >> kind;) {
    std::string a, b;
    if (kind == "parameter" && lines >> a) catalog.parameters[a] = a;
    else if (kind == "alias" && lines >> a >> b) catalog.parameters[a] = b;
    else if (kind == "part" && lines >> a >> b) catalog.parts[a].push_back(b);
    else if (kind == "knowledge" && lines >> a >> b && (a == "controller" || a == "controller-on-local-estimates")) {
      std::string text;
      std::getline(lines, text);
      (a == "controller" ? catalog.controller_knowledge : catalog.controller_knowledge_local)[b] = trim(text);
    } else if (kind == "local-estimates" && lines >> a >> b && a == "estimator") catalog.local_estimators.insert(b);
    else if (kind == "not-batchable") std::getline(lines >> std::ws, catalog.not_batchable);
    else throw std::runtime_error("--list-parameters printed an unexpected line starting '" + kind + "'");
  }
  if (catalog.parameters.empty()) throw std::runtime_error("--list-parameters listed no parameter");
  return catalog;
}

std::string ScenarioCatalog::canonical(const std::string& key) const {
  const auto it = parameters.find(normalised(key));
  return it == parameters.end() ? "" : it->second;
}

std::string ScenarioCatalog::suggest(const std::string& key) const {
  const std::string wanted = normalised(key);
  std::size_t best = std::string::npos;
  std::string best_name;
  for (const auto& [name, canonical_name] : parameters) {
    const std::size_t d = editDistance(wanted, name);
    if (d < best) best = d, best_name = canonical_name;
  }
  if (best_name.empty() || best > std::max<std::size_t>(2, wanted.size() / 3)) return "";
  return "did you mean '" + best_name + "'?";
}

std::string ScenarioCatalog::suggestPart(const std::string& kind, const std::string& name) const {
  std::size_t best = std::string::npos;
  std::string best_name;
  for (const std::string& known : partsOf(kind)) {
    const std::size_t d = editDistance(name, known);
    if (d < best) best = d, best_name = known;
  }
  if (best_name.empty() || best > std::max<std::size_t>(2, name.size() / 3)) return "";
  return "did you mean '" + best_name + "'?";
}

std::string ScenarioCatalog::knowledgeOf(const std::string& controller, const std::string& estimator) const {
  if (local_estimators.count(estimator) != 0)
    if (const auto local = controller_knowledge_local.find(controller); local != controller_knowledge_local.end())
      return local->second;
  const auto central = controller_knowledge.find(controller);
  return central == controller_knowledge.end() ? "" : central->second;
}

const std::vector<std::string>& ScenarioCatalog::partsOf(const std::string& kind) const {
  static const std::vector<std::string> none;
  const auto it = parts.find(kind);
  return it == parts.end() ? none : it->second;
}

ScenarioCatalog queryScenarioCatalog(const std::string& executable) {
  std::string listing;
  const int code = runCapture(executable, {"--list-parameters"}, &listing);
  while (!listing.empty() && listing.back() == '\n') listing.pop_back();
  if (code != 0)
    throw InputError(executable + " is not a scenario program: it does not list its parameters (--list-parameters exit " +
                     std::to_string(code) + (listing.empty() ? "" : ": " + listing.substr(0, 300)) +
                     "); a scenario is transport, obstacles, ... or a program of one's own built on swarm::scenario");
  ScenarioCatalog catalog;
  try {
    catalog = ScenarioCatalog::parse(listing);
  } catch (const std::runtime_error& error) {
    throw InputError(executable + " is not a scenario program: " + error.what());
  }
  // A program whose run is not one scenario run (crowding: two runs and a comparison) cannot be read
  // back by a batch: refused before anything runs, with its own reason.
  if (!catalog.not_batchable.empty())
    throw InputError(executable + " cannot be run by a batch tool: " + catalog.not_batchable);
  return catalog;
}

void ScenarioProgram::requirePart(const std::string& kind, const std::string& part, const std::string& flag) const {
  const std::vector<std::string>& known = catalog.partsOf(kind);
  if (std::find(known.begin(), known.end(), part) == known.end()) {
    const std::string hint = catalog.suggestPart(kind, part);
    throw InputError(flag + ": unknown " + kind + " '" + part + "' of " + name + (hint.empty() ? "" : " (" + hint + ")") +
                     "; " + name + " has " + joinNames(known));
  }
}

ScenarioFacts queryScenarioFacts(const std::string& executable, const std::string& scenario,
                                 const std::vector<std::string>& query) {
  std::string printed;
  if (runCapture(executable, query, &printed) != 0) {
    while (!printed.empty() && printed.back() == '\n') printed.pop_back();
    throw InputError("the parameters are rejected by " + scenario + ": " + printed);
  }
  toml::table config;
  try {
    config = toml::parse(printed);
  } catch (const toml::parse_error& e) {
    throw std::runtime_error(scenario + " --print-config did not print TOML: " + std::string(e.description()));
  }
  const auto number = [&](const char* key) {
    const auto v = config[key].value<double>();
    if (!v) throw std::runtime_error(std::string("--print-config of the scenario lacks '") + key + "'");
    return *v;
  };
  ScenarioFacts facts;
  facts.robots = number("robots");
  facts.area_m2 = number("arena-width") * number("arena-height");
  facts.sigma = number("sigma");
  facts.duration_s = number("duration");
  facts.estimator = config["estimator"].value<std::string>().value_or("");
  facts.settling_metric = config["settling-metric"].value<std::string>().value_or("");
  facts.settling_epsilon = config["settling-epsilon"].value<double>().value_or(kNaN);
  return facts;
}

std::string gridScenario(const std::string& text, const std::string& path) {
  toml::table table;
  try {
    table = toml::parse(text, path);
  } catch (const toml::parse_error&) {
    return "";  // parseGridText reports it with the line and column
  }
  const auto* scenario = table["scenario"].as_string();
  return scenario != nullptr ? scenario->get() : "";
}

GridFile parseGridText(const std::string& text, const std::string& path, const ScenarioCatalog* catalog) {
  toml::table table;
  try {
    table = toml::parse(text, path);
  } catch (const toml::parse_error& error) {
    const auto& where = error.source().begin;
    throw InputError("grid file '" + path + "', line " + std::to_string(where.line) + ", column " +
                     std::to_string(where.column) + ": " + std::string(error.description()));
  }
  GridFile grid;
  grid.path = path;
  bool have_grid = false;
  for (const auto& [key_view, node] : table) {
    const std::string key(key_view.str());
    const std::string where = "grid file '" + path + "': '" + key + "'";
    if (key == "scenario") {
      const auto* s = node.as_string();
      if (s == nullptr || s->get().empty()) throw InputError(where + ": expected the name of a scenario executable, e.g. \"transport\"");
      grid.scenario = s->get();
      if (grid.scenario == "." || grid.scenario == "..")
        throw InputError(where + ": '" + grid.scenario + "' must name an executable in the sweep's bin/ directory, or a path to one");
    } else if (key == "seeds") {
      const auto* a = node.as_array();
      if (a == nullptr) throw InputError(where + ": expected a list of non-negative integers, e.g. [1, 2, 3]");
      if (a->empty()) throw InputError(where + ": the list is empty; give at least one seed");
      std::set<std::uint64_t> seen;
      for (const auto& item : *a) {
        const auto* v = item.as_integer();
        if (v == nullptr || v->get() < 0) throw InputError(where + ": every seed must be a non-negative integer");
        const auto seed = static_cast<std::uint64_t>(v->get());
        if (!seen.insert(seed).second) throw InputError(where + ": seed " + std::to_string(seed) + " is listed twice");
        grid.seeds.push_back(seed);
      }
    } else if (key == "fixed") {
      const auto* t = node.as_table();
      if (t == nullptr) throw InputError(where + ": expected a table [fixed] of parameter = value");
      for (const auto& [k, v] : *t) {
        const std::string name(k.str());
        const std::string value = scalarText(v, "grid file '" + path + "': [fixed] '" + name + "'");
        checkParameter(path, "fixed", name, value, catalog);
        grid.fixed.emplace_back(name, value);
      }
    } else if (key == "grid") {
      const auto* t = node.as_table();
      if (t == nullptr) throw InputError(where + ": expected a table [grid] of parameter = [values]");
      have_grid = true;
      for (const auto& [k, v] : *t) {
        const std::string name(k.str());
        const std::string w = "grid file '" + path + "': [grid] '" + name + "'";
        if (canonicalName(name, catalog).empty() || !controlledKeyMessage(name).empty())
          checkParameter(path, "grid", name, "", catalog);
        const auto* a = v.as_array();
        if (a == nullptr) throw InputError(w + ": expected a list of values, e.g. " + name + " = [1, 2]");
        if (a->empty()) throw InputError(w + ": the list is empty; give at least one value");
        std::vector<std::string> values;
        for (const auto& item : *a) {
          const std::string value = scalarText(item, w);
          checkParameter(path, "grid", name, value, catalog);
          if (std::find(values.begin(), values.end(), value) != values.end())
            throw InputError(w + ": value '" + value + "' is listed twice");
          values.push_back(value);
        }
        grid.grid.emplace_back(name, std::move(values));
      }
    } else {
      const std::string hint = !canonicalName(key, catalog).empty() ? " (scenario parameters go in [fixed] or [grid])" : "";
      throw InputError("grid file '" + path + "': unknown top-level key '" + key +
                       "'; expected scenario, seeds, [fixed], [grid]" + hint);
    }
  }
  if (grid.scenario.empty()) throw InputError("grid file '" + path + "': missing 'scenario = \"transport\"'");
  if (!have_grid) throw InputError("grid file '" + path + "': missing the [grid] table");
  if (grid.seeds.empty()) grid.seeds = {1};
  // A key in both tables, or twice under '-' / '_' spellings.
  std::set<std::string> names;
  for (const auto& [k, v] : grid.fixed)
    if (!names.insert(canonicalName(k, catalog)).second)
      throw InputError("grid file '" + path + "': [fixed] '" + k + "' is given twice");
  for (const auto& [k, v] : grid.grid)
    if (!names.insert(canonicalName(k, catalog)).second)
      throw InputError("grid file '" + path + "': [grid] '" + k + "' is also given in [fixed] or twice");
  std::sort(grid.grid.begin(), grid.grid.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  return grid;
}

GridFile parseGridFile(const std::string& path, const ScenarioCatalog* catalog) {
  return parseGridText(readRegularFileOrThrow(path, "grid file", 16u << 20), path, catalog);
}

std::vector<RunSpec> expandGrid(const GridFile& grid) {
  std::vector<std::vector<Assignment>> combos{{}};
  for (const auto& [key, values] : grid.grid) {
    std::vector<std::vector<Assignment>> next;
    for (const auto& combo : combos)
      for (const auto& value : values) {
        auto c = combo;
        c.emplace_back(key, value);
        next.push_back(std::move(c));
      }
    combos = std::move(next);
  }
  std::vector<RunSpec> runs;
  for (const auto& combo : combos)
    for (const auto seed : grid.seeds) {
      RunSpec run;
      run.varied = combo;
      run.fixed = grid.fixed;
      run.seed = seed;
      run.name = runDirectoryName(combo, seed);
      runs.push_back(std::move(run));
    }
  std::stable_sort(runs.begin(), runs.end(), [](const RunSpec& a, const RunSpec& b) { return a.name < b.name; });
  makeNamesUnique(runs);
  return runs;
}

std::string sanitiseName(const std::string& text) {
  std::string out;
  for (const char c : text) {
    const bool ok = std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '+' || c == '=' || c == '-';
    if (ok) out += c;
    else if (out.empty() || out.back() != '_') out += '_';
  }
  while (out.find("..") != std::string::npos) out.replace(out.find(".."), 2, "_");
  if (out.empty() || out == "." || out[0] == '.' || out[0] == '-') out = "_" + out;
  return out;
}

std::string runDirectoryName(const std::vector<Assignment>& varied, std::uint64_t seed) {
  std::string name;
  for (const auto& [key, value] : varied) {
    std::string k = key;
    std::replace(k.begin(), k.end(), '-', '_');
    name += k + "=" + value + "_";
  }
  name += "seed=" + std::to_string(seed);
  std::string clean = sanitiseName(name);
  if (clean.size() > 200) {
    char hash[24];
    std::snprintf(hash, sizeof hash, "_%016zx", std::hash<std::string>{}(name));
    clean = clean.substr(0, 180) + hash;
  }
  return clean;
}

void makeNamesUnique(std::vector<RunSpec>& runs) {
  std::map<std::string, int> count;
  std::set<std::string> used;
  for (const auto& r : runs) used.insert(r.name);
  std::set<std::string> seen;
  for (auto& r : runs) {
    if (seen.insert(r.name).second) continue;
    int k = ++count[r.name] + 1;
    while (used.count(r.name + "_" + std::to_string(k))) ++k;
    r.name += "_" + std::to_string(k);
    used.insert(r.name);
    seen.insert(r.name);
  }
}

}  // namespace swarm::scenario::batch
