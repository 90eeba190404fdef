#include <swarm/scenario/batch.hpp>

#include <swarm/common/types.hpp>
#include <swarm/scenario/config.hpp>
#include <swarm/scenario/outputs.hpp>

#include <toml++/toml.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <spawn.h>
#include <sstream>
#include <stdexcept>
#include <sys/stat.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

extern char** environ;

namespace swarm::scenario::batch {
namespace fs = std::filesystem;
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string readWholeFile(const std::string& path, bool* ok) {
  std::ifstream in(path, std::ios::binary);
  *ok = static_cast<bool>(in);
  if (!in) return {};
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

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

// Checks one parameter name and value against the scenario parameter table.
void checkParameter(const std::string& path, const std::string& table, const std::string& key,
                    const std::string& value) {
  const std::string where = "grid file '" + path + "': [" + table + "] '" + key + "'";
  if (const std::string m = controlledKeyMessage(key); !m.empty()) throw InputError(where + ": not allowed here: " + m);
  if (findParameter(key) == nullptr) {
    const std::string hint = suggestParameter(key);
    throw InputError("grid file '" + path + "': [" + table + "]: unknown parameter '" + key + "'" +
                     (hint.empty() ? "" : " (" + hint + ")"));
  }
  ScenarioConfig probe;
  setParameter(probe, key, value, where);  // range check; throws InputError naming where/key/value
}

// --- a minimal JSON reader: validates the whole text, keeps the top-level scalars ----------
class JsonReader {
 public:
  explicit JsonReader(const std::string& text) : s_(text) {}
  bool parseTopObject(std::map<std::string, std::string>& scalars) {
    skip();
    if (!objectTop(scalars)) return false;
    skip();
    return i_ == s_.size();
  }

 private:
  void skip() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  bool string(std::string* out) {
    if (i_ >= s_.size() || s_[i_] != '"') return false;
    ++i_;
    std::string value;
    while (i_ < s_.size() && s_[i_] != '"') {
      if (s_[i_] == '\\') {
        if (++i_ >= s_.size()) return false;
        const char c = s_[i_];
        value += c == 'n' ? '\n' : c == 't' ? '\t' : c;
        if (c == 'u') i_ += 4;
      } else {
        value += s_[i_];
      }
      ++i_;
    }
    if (i_ >= s_.size()) return false;
    ++i_;
    if (out) *out = value;
    return true;
  }
  bool value(std::string* scalar) {
    skip();
    if (i_ >= s_.size()) return false;
    const char c = s_[i_];
    if (c == '{') {
      std::map<std::string, std::string> ignored;
      return objectTop(ignored);
    }
    if (c == '[') {
      ++i_;
      skip();
      if (i_ < s_.size() && s_[i_] == ']') return ++i_, true;
      while (true) {
        if (!value(nullptr)) return false;
        skip();
        if (i_ >= s_.size()) return false;
        if (s_[i_] == ']') return ++i_, true;
        if (s_[i_] != ',') return false;
        ++i_;
      }
    }
    if (c == '"') {
      std::string text;
      if (!string(&text)) return false;
      if (scalar) *scalar = "\"" + text;
      return true;
    }
    const std::size_t start = i_;
    while (i_ < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[i_])) || s_[i_] == '-' || s_[i_] == '+' ||
                              s_[i_] == '.'))
      ++i_;
    if (i_ == start) return false;
    const std::string token = s_.substr(start, i_ - start);
    if (token != "true" && token != "false" && token != "null") {
      char* end = nullptr;
      std::strtod(token.c_str(), &end);
      if (end != token.c_str() + token.size()) return false;
    }
    if (scalar) *scalar = token;
    return true;
  }
  bool objectTop(std::map<std::string, std::string>& scalars) {
    if (i_ >= s_.size() || s_[i_] != '{') return false;
    ++i_;
    skip();
    if (i_ < s_.size() && s_[i_] == '}') return ++i_, true;
    while (true) {
      skip();
      std::string key;
      if (!string(&key)) return false;
      skip();
      if (i_ >= s_.size() || s_[i_] != ':') return false;
      ++i_;
      std::string scalar;
      if (!value(&scalar)) return false;
      if (!scalar.empty()) scalars[key] = scalar;
      skip();
      if (i_ >= s_.size()) return false;
      if (s_[i_] == '}') return ++i_, true;
      if (s_[i_] != ',') return false;
      ++i_;
    }
  }
  const std::string& s_;
  std::size_t i_ = 0;
};

std::string formatDuration(double seconds) {
  char buf[32];
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  if (seconds < 60) std::snprintf(buf, sizeof buf, "%.0fs", seconds);
  else if (seconds < 3600) std::snprintf(buf, sizeof buf, "%dm%02ds", static_cast<int>(seconds) / 60, static_cast<int>(seconds) % 60);
  else std::snprintf(buf, sizeof buf, "%dh%02dm", static_cast<int>(seconds) / 3600, (static_cast<int>(seconds) / 60) % 60);
  return buf;
}

}  // namespace

// --- grid files --------------------------------------------------------------------------------

GridFile parseGridText(const std::string& text, const std::string& path) {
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
      if (grid.scenario.find('/') != std::string::npos || grid.scenario == "." || grid.scenario == "..")
        throw InputError(where + ": '" + grid.scenario + "' must be an executable name in the sweep's bin/ directory, not a path");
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
        checkParameter(path, "fixed", name, value);
        grid.fixed.emplace_back(name, value);
      }
    } else if (key == "grid") {
      const auto* t = node.as_table();
      if (t == nullptr) throw InputError(where + ": expected a table [grid] of parameter = [values]");
      have_grid = true;
      for (const auto& [k, v] : *t) {
        const std::string name(k.str());
        const std::string w = "grid file '" + path + "': [grid] '" + name + "'";
        if (findParameter(name) == nullptr || !controlledKeyMessage(name).empty()) checkParameter(path, "grid", name, "");
        const auto* a = v.as_array();
        if (a == nullptr) throw InputError(w + ": expected a list of values, e.g. " + name + " = [1, 2]");
        if (a->empty()) throw InputError(w + ": the list is empty; give at least one value");
        std::vector<std::string> values;
        for (const auto& item : *a) {
          const std::string value = scalarText(item, w);
          checkParameter(path, "grid", name, value);
          if (std::find(values.begin(), values.end(), value) != values.end())
            throw InputError(w + ": value '" + value + "' is listed twice");
          values.push_back(value);
        }
        grid.grid.emplace_back(name, std::move(values));
      }
    } else {
      const std::string hint = findParameter(key) != nullptr ? " (scenario parameters go in [fixed] or [grid])" : "";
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
    if (!names.insert(findParameter(k)->name).second)
      throw InputError("grid file '" + path + "': [fixed] '" + k + "' is given twice");
  for (const auto& [k, v] : grid.grid)
    if (!names.insert(findParameter(k)->name).second)
      throw InputError("grid file '" + path + "': [grid] '" + k + "' is also given in [fixed] or twice");
  std::sort(grid.grid.begin(), grid.grid.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  return grid;
}

GridFile parseGridFile(const std::string& path) {
  bool ok = false;
  const std::string text = readWholeFile(path, &ok);
  if (!ok) throw InputError("grid file '" + path + "': cannot be opened");
  return parseGridText(text, path);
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

std::string selfExecutablePath(const char* argv0) {
  std::error_code ec;
  const auto p = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) return p.string();
  return fs::absolute(argv0, ec).string();
}

std::string findScenarioExecutable(const std::string& scenario, const std::string& self_path) {
  const fs::path dir = fs::path(self_path).parent_path();
  const fs::path exe = dir / scenario;
  if (::access(exe.c_str(), X_OK) != 0 || fs::is_directory(exe)) {
    std::string known;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec))
      if (e.is_regular_file() && ::access(e.path().c_str(), X_OK) == 0) known += (known.empty() ? "" : ", ") + e.path().filename().string();
    throw InputError("scenario '" + scenario + "': no executable " + exe.string() + " (executables there: " + known + ")");
  }
  return exe.string();
}

int runCapture(const std::string& executable, const std::vector<std::string>& args, std::string* output) {
  int fds[2];
  if (::pipe(fds) != 0) throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDERR_FILENO);
  posix_spawn_file_actions_addclose(&actions, fds[0]);
  posix_spawn_file_actions_addclose(&actions, fds[1]);
  std::vector<char*> argv{const_cast<char*>(executable.c_str())};
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, executable.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(fds[1]);
  if (rc != 0) {
    ::close(fds[0]);
    throw std::runtime_error("cannot start " + executable + ": " + std::strerror(rc));
  }
  std::string text;
  char buf[4096];
  ssize_t n = 0;
  while ((n = ::read(fds[0], buf, sizeof buf)) != 0) {
    if (n < 0) {
      if (errno == EINTR) continue;
      break;
    }
    text.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (output) *output = text;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::vector<std::string> runArguments(const RunSpec& run, const std::string& run_dir) {
  std::vector<std::string> args{"--quiet", "--out", run_dir};
  for (const auto& [k, v] : run.fixed) args.push_back("--set"), args.push_back(k + "=" + v);
  for (const auto& [k, v] : run.varied) args.push_back("--set"), args.push_back(k + "=" + v);
  args.push_back("--set");
  args.push_back("seed=" + std::to_string(run.seed));
  return args;
}

// --- results -------------------------------------------------------------------------------

std::optional<Summary> parseSummary(const std::string& json_text) {
  std::map<std::string, std::string> scalars;
  if (!JsonReader(json_text).parseTopObject(scalars)) return std::nullopt;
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
  const auto metrics = readMetrics(run_dir + "/metrics.csv");
  if (metrics && metrics->rows() > 0) {
    try {
      f.t = metrics->column("t");
      f.l2_error = metrics->column("l2_error");
      f.plateau = plateau(f.l2_error);
      f.time_to_2x = timeToWithin(f.t, f.l2_error, 2.0, f.plateau);
      const auto& contacts = metrics->column("contacts");
      const auto& overlap = metrics->column("max_overlap");
      const auto& limited = metrics->column("limited_fraction");
      f.mean_contacts = meanStd(contacts).first;
      f.max_overlap = *std::max_element(overlap.begin(), overlap.end());
      f.mean_limited_fraction = meanStd(limited).first;
    } catch (const std::exception&) {
    }
  }
  return f;
}

static std::string joinArguments(const std::vector<std::string>& arguments) {
  std::string text;
  for (const auto& a : arguments) text += a + "\n";
  return text;
}

bool runIsComplete(const std::string& run_dir, const std::vector<std::string>& arguments) {
  const auto summary = readSummary(run_dir + "/summary.json");
  if (!summary || summary->interrupted) return false;
  bool ok = false;
  const std::string recorded = readWholeFile(run_dir + "/command.txt", &ok);
  return !ok || recorded == joinArguments(arguments);  // no record: trust the summary (hand-made run)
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

// --- the job pool ----------------------------------------------------------------------------

PoolResult runPool(const std::string& executable, const std::vector<RunSpec>& runs, const std::string& runs_dir,
                   const PoolOptions& options, const std::atomic<int>* stop) {
  PoolResult result;
  result.total = static_cast<int>(runs.size());
  const int jobs = std::max(1, options.jobs > 0 ? options.jobs : static_cast<int>(std::thread::hardware_concurrency()));
  const bool tty = options.progress && ::isatty(STDERR_FILENO);
  const auto start = std::chrono::steady_clock::now();

  struct Pending {
    const RunSpec* run;
    std::string dir;
    std::vector<std::string> args;
  };
  std::vector<Pending> queue;
  for (const auto& run : runs) {
    Pending p{&run, runs_dir + "/" + run.name, {}};
    p.args = runArguments(run, p.dir);
    if (runIsComplete(p.dir, p.args)) ++result.skipped;
    else queue.push_back(std::move(p));
  }
  std::map<pid_t, const Pending*> running;
  std::size_t next = 0;
  int done_now = 0;
  bool forwarded = false;
  double done_wall = 0;

  const auto progress = [&] {
    if (!tty) return;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const int finished = done_now;
    const int remaining = static_cast<int>(queue.size()) - finished;
    const double eta = finished > 0 ? elapsed / finished * remaining : kNaN;
    (void)done_wall;
    std::fprintf(stderr, "\r%s: %d/%d done (%d skipped), %d running, %d failed, ETA %s   ",
                 options.progress_prefix.c_str(), result.skipped + finished, result.total, result.skipped,
                 static_cast<int>(running.size()), result.failed, formatDuration(eta).c_str());
    std::fflush(stderr);
  };

  const auto launch = [&](const Pending& p) {
    fs::create_directories(p.dir);
    std::error_code ec;
    fs::remove(p.dir + "/summary.json", ec);  // never trust a stale summary
    fs::remove(p.dir + "/exit_code.txt", ec);
    writeFileAtomically(p.dir + "/command.txt", joinArguments(p.args));
    const std::string log = p.dir + "/log.txt";
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
    posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
    // Children start with default signal dispositions and an unblocked mask.
    posix_spawnattr_t attr;
    posix_spawnattr_init(&attr);
    sigset_t defaults, empty;
    sigemptyset(&defaults);
    sigaddset(&defaults, SIGINT);
    sigaddset(&defaults, SIGTERM);
    sigemptyset(&empty);
    posix_spawnattr_setsigdefault(&attr, &defaults);
    posix_spawnattr_setsigmask(&attr, &empty);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGDEF | POSIX_SPAWN_SETSIGMASK);
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(executable.c_str()));
    for (const auto& a : p.args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    pid_t pid = 0;
    const int rc = posix_spawn(&pid, executable.c_str(), &actions, &attr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attr);
    if (rc != 0) {
      std::ofstream(log, std::ios::app) << "sweep: cannot start " << executable << ": " << std::strerror(rc) << "\n";
      std::ofstream(p.dir + "/exit_code.txt") << 127 << "\n";
      ++result.failed;
      ++done_now;
      result.failures.emplace_back(p.run->name, log);
      return;
    }
    running[pid] = &p;
  };

  while (true) {
    const int sig = stop ? stop->load() : 0;
    if (sig != 0 && !forwarded) {
      result.stop_signal = sig;
      for (const auto& [pid, p] : running) ::kill(pid, sig);
      forwarded = true;
    }
    while (sig == 0 && next < queue.size() && static_cast<int>(running.size()) < jobs) launch(queue[next++]);
    if (running.empty()) break;
    progress();
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, WNOHANG);
    if (pid <= 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      continue;
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    const Pending& p = *it->second;
    running.erase(it);
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    std::ofstream(p.dir + "/exit_code.txt") << code << "\n";
    ++done_now;
    if (code == 0 && runIsComplete(p.dir, p.args)) {
      ++result.succeeded;
    } else if (forwarded && (code == 130 || code == 143 || code == 128 + SIGINT || code == 128 + SIGTERM)) {
      ++result.not_started;  // interrupted: rerun next time
    } else {
      ++result.failed;
      result.failures.emplace_back(p.run->name, p.dir + "/log.txt");
    }
  }
  result.not_started += static_cast<int>(queue.size() - next);
  if (tty) std::fprintf(stderr, "\r\033[K");
  return result;
}

std::string finalLine(const std::string& prefix, const PoolResult& r, double seconds) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s: %d runs: %d ran, %d already done, %d failed%s (%.1f s)", prefix.c_str(), r.total,
                r.succeeded + r.failed, r.skipped, r.failed,
                r.stop_signal ? (", INTERRUPTED, " + std::to_string(r.not_started) + " left for a restart").c_str() : "",
                seconds);
  return buf;
}

// --- tables ----------------------------------------------------------------------------------

std::string csvField(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string q = "\"";
  for (char c : text) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string formatNumber(double value) {
  if (std::isnan(value)) return "";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  // The shortest %g text that reads back exactly ("0.0005", not to_chars' "5e-04").
  char buf[64];
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, value);
    if (std::strtod(buf, nullptr) == value) break;
  }
  return buf;
}

std::string sweepCsv(const std::vector<RunSpec>& runs, const std::vector<RunFigures>& figures) {
  std::vector<std::string> keys;
  for (const auto& r : runs)
    for (const auto& [k, v] : r.varied)
      if (std::find(keys.begin(), keys.end(), k) == keys.end()) keys.push_back(k);
  std::string csv = "name";
  for (const auto& k : keys) csv += "," + csvField(k);
  csv += ",seed,status,exit_code,l2_error_initial,l2_error_final,plateau,time_to_2x_plateau,wall_seconds,"
         "realtime_factor,mean_contacts,max_overlap,mean_limited_fraction\n";
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const auto& r = runs[i];
    const auto& f = figures[i];
    csv += csvField(r.name);
    for (const auto& k : keys) {
      std::string value;
      for (const auto& [kk, v] : r.varied)
        if (kk == k) value = v;
      csv += "," + csvField(value);
    }
    const bool have = f.status == "ok" || f.status == "interrupted";
    const auto num = [&](double v) { return "," + (have ? formatNumber(v) : std::string()); };
    csv += "," + std::to_string(r.seed) + "," + f.status + "," + (f.exit_code >= 0 ? std::to_string(f.exit_code) : "");
    csv += num(f.summary.l2_error_initial) + num(f.summary.l2_error_final) + num(f.plateau) + num(f.time_to_2x) +
           num(f.summary.wall_seconds) + num(f.summary.realtime_factor) + num(f.mean_contacts) + num(f.max_overlap) +
           num(f.mean_limited_fraction) + "\n";
  }
  return csv;
}

}  // namespace swarm::scenario::batch
