// The parameter table's machinery: readers and formatters of values, the spec builders, lookup with
// suggestions, TOML files in and out. What the parameters are is declared by their sections' owners.
#include <swarm/scenario/config.hpp>

#include <swarm/common/files.hpp>
#include <swarm/common/format.hpp>
#include <swarm/common/text.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/registry.hpp>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <sstream>

#include <toml++/toml.h>

namespace swarm::scenario {

std::string formatDouble(double value) {
  std::string text = formatNumber(value);  // readable TOML: 30, not 3e+01
  if (std::isfinite(value) && text.find_first_of(".eE") == std::string::npos) text += ".0";
  return text;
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

namespace {


double parseDoubleText(const std::string& raw, bool allow_inf, const std::string& allowed) {
  const std::string text = trim(raw);
  std::string lower = text;  // INF, Infinity: strtod reads them too, so they are infinity in any case
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower == "inf" || lower == "+inf" || lower == "infinity" || lower == "+infinity") {
    if (allow_inf) return std::numeric_limits<double>::infinity();
    throw InputError("infinity is not allowed; allowed: " + allowed);
  }
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size()) throw InputError("not a number; allowed: " + allowed);
  if (errno == ERANGE)  // 1e400 overflows, 1e-400 underflows: numbers, but not representable
    throw InputError(std::string("out of range (") + (std::abs(value) > 1.0 ? "too large" : "too small") +
                     " for a double); allowed: " + allowed);
  if (!std::isfinite(value)) throw InputError("not a finite number; allowed: " + allowed);
  if (std::abs(value) > kMaxParameterMagnitude)  // no quantity here is that large; products of two would overflow
    throw InputError("out of range (beyond " + formatNumber(kMaxParameterMagnitude) +
                     " in magnitude, where a product of parameters overflows a double); allowed: " + allowed);
  return value;
}

long long parseIntegerText(const std::string& raw, const std::string& allowed) {
  const std::string text = trim(raw);
  long long value = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec == std::errc::result_out_of_range && ptr == text.data() + text.size())
    throw InputError("out of range; allowed: " + allowed);
  if (text.empty() || ec != std::errc() || ptr != text.data() + text.size())
    throw InputError("not an integer; allowed: " + allowed);
  return value;
}

}  // namespace

std::string Range::describe() const {
  std::string lo_text = std::isinf(lo) ? "" : (lo_open ? "> " : ">= ") + formatNumber(lo);
  std::string hi_text = std::isinf(hi) ? "" : (hi_open ? "< " : "<= ") + formatNumber(hi);
  std::string text = lo_text;
  if (!hi_text.empty()) text += (text.empty() ? "" : " and ") + hi_text;
  if (allow_inf) text += (text.empty() ? "" : ", ") + std::string("or inf");
  return text.empty() ? "any finite number" : text;
}

bool Range::contains(double v) const {
  if (std::isinf(v)) return allow_inf && v > 0;
  if (lo_open ? v <= lo : v < lo) return false;
  if (hi_open ? v >= hi : v > hi) return false;
  return true;
}

std::pair<int, int> parseIntegerPair(const std::string& raw, long long lo, long long hi, const std::string& allowed) {
  const std::string text = trim(raw);
  const auto x = text.find_first_of("xX");
  const long long a = parseIntegerText(x == std::string::npos ? text : text.substr(0, x), allowed);
  const long long b = x == std::string::npos ? a : parseIntegerText(text.substr(x + 1), allowed);
  if (a < lo || a > hi || b < lo || b > hi) throw InputError("out of range; allowed: " + allowed);
  return {static_cast<int>(a), static_cast<int>(b)};
}

std::vector<double> parseNumberList(const std::string& text, const Range& range, const std::string& allowed) {
  std::vector<double> values;
  std::stringstream stream(text);
  for (std::string item; std::getline(stream, item, ',');) {
    if (trim(item).empty()) continue;
    const double value = parseDoubleText(item, range.allow_inf, allowed);
    if (!range.contains(value)) throw InputError("out of range; allowed: " + allowed);
    values.push_back(value);
  }
  return values;
}

double parseNumberInRange(const std::string& text, const Range& range) {
  const std::string allowed = range.describe();
  const double value = parseDoubleText(text, range.allow_inf, allowed);
  if (!range.contains(value)) throw InputError("out of range; allowed: " + allowed);
  return value;
}

long long parseIntegerInRange(const std::string& text, long long lo, long long hi) {
  const std::string allowed = "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  const long long value = parseIntegerText(text, allowed);
  if (value < lo || value > hi) throw InputError("out of range; allowed: " + allowed);
  return value;
}

ParameterSpec numberParameter(std::string name, std::string unit, std::string help, ConfigField<double> field,
                              Range range) {
  ParameterSpec spec;
  spec.name = std::move(name);
  spec.unit = std::move(unit);
  spec.help = std::move(help);
  spec.allowed = range.describe();
  spec.parse = [get = field.get, range](ScenarioConfig& c, const std::string& text) {
    get(c) = parseNumberInRange(text, range);
  };
  spec.format = [read = field.read](const ScenarioConfig& c) { return formatDouble(read(c)); };
  return spec;
}

namespace {

template <class Int>
ParameterSpec anyIntegerParameter(std::string name, std::string unit, std::string help, ConfigField<Int> field,
                                  long long lo, long long hi) {
  ParameterSpec spec;
  spec.name = std::move(name);
  spec.unit = std::move(unit);
  spec.help = std::move(help);
  spec.allowed = "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  spec.parse = [get = field.get, lo, hi](ScenarioConfig& c, const std::string& text) {
    get(c) = static_cast<Int>(parseIntegerInRange(text, lo, hi));
  };
  spec.format = [read = field.read](const ScenarioConfig& c) { return std::to_string(read(c)); };
  return spec;
}

}  // namespace

ParameterSpec integerParameter(std::string name, std::string unit, std::string help, ConfigField<int> field,
                               long long lo, long long hi) {
  return anyIntegerParameter(std::move(name), std::move(unit), std::move(help), std::move(field), lo, hi);
}

ParameterSpec seedParameter(std::string name, std::string help, ConfigField<std::uint64_t> field) {
  return anyIntegerParameter(std::move(name), "", std::move(help), std::move(field), 0,
                             std::numeric_limits<long long>::max());
}

ParameterSpec textParameter(std::string name, std::string help, ConfigField<std::string> field, std::string allowed,
                            bool may_be_empty) {
  ParameterSpec spec;
  spec.name = std::move(name);
  spec.help = std::move(help);
  spec.allowed = std::move(allowed);
  spec.parse = [get = field.get, may_be_empty, allowed = spec.allowed](ScenarioConfig& c, const std::string& text) {
    if (!may_be_empty && trim(text).empty()) throw InputError("empty; allowed: " + allowed);
    get(c) = trim(text);
  };
  spec.format = [read = field.read](const ScenarioConfig& c) { return quoteToml(read(c)); };
  return spec;
}

std::optional<bool> parseBooleanWord(const std::string& text) {
  std::string t = trim(text);  // True, FALSE, On: in any case, as inf is
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (t == "true" || t == "1" || t == "on" || t == "yes") return true;
  if (t == "false" || t == "0" || t == "off" || t == "no") return false;
  return std::nullopt;
}

ParameterSpec switchParameter(std::string name, std::string help, ConfigField<bool> field) {
  ParameterSpec spec;
  spec.name = std::move(name);
  spec.help = std::move(help);
  spec.allowed = "true or false";
  spec.is_switch = true;
  spec.parse = [get = field.get](ScenarioConfig& c, const std::string& text) {
    const std::optional<bool> value = parseBooleanWord(text);
    if (!value) throw InputError("not a boolean; allowed: true or false");
    get(c) = *value;
  };
  spec.format = [read = field.read](const ScenarioConfig& c) { return std::string(read(c) ? "true" : "false"); };
  return spec;
}

ParameterSpec choiceParameter(std::string name, std::string help, ConfigField<std::string> field,
                              std::vector<std::string> choices) {
  std::string allowed;
  for (const auto& choice : choices) allowed += (allowed.empty() ? "" : " | ") + choice;
  ParameterSpec spec = textParameter(std::move(name), std::move(help), field, allowed, false);
  spec.parse = [get = field.get, choices, allowed](ScenarioConfig& c, const std::string& text) {
    const std::string value = trim(text);
    if (std::find(choices.begin(), choices.end(), value) == choices.end())
      throw InputError("unknown value; allowed: " + allowed);
    get(c) = value;
  };
  return spec;
}

namespace {

std::string normaliseName(std::string name) {
  std::replace(name.begin(), name.end(), '_', '-');
  return name;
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
  if (node.is_table())
    throw InputError(where + ": is a table; parameters are plain keys of the top level (KEY = VALUE), with no "
                             "[sections] or inline tables");
  if (node.is_date() || node.is_time() || node.is_date_time())
    throw InputError(where + ": is a TOML date or time; no parameter takes one (a number, string or boolean)");
  throw InputError(where + ": unsupported TOML value type");
}

}  // namespace

const std::vector<const ParameterSpec*>& parameterSpecs() { return PartRegistry::instance().parameterTable(); }

const ParameterSpec* findParameter(const std::string& name) {
  const std::string key = normaliseName(name);
  for (const ParameterSpec* spec : parameterSpecs()) {
    if (spec->name == key) return spec;
    for (const auto& alias : spec->aliases)
      if (alias == key) return spec;
  }
  return nullptr;
}

std::string suggestParameter(const std::string& unknown_name) {
  const std::string key = normaliseName(unknown_name);
  std::size_t best = std::string::npos;
  std::string best_name;
  for (const ParameterSpec* spec : parameterSpecs()) {
    const std::size_t d = editDistance(key, spec->name);
    if (d < best) {
      best = d;
      best_name = spec->name;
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
  config.set_by_user.insert(spec->name);
}

void applyConfigFile(ScenarioConfig& config, const std::string& path) {
  const std::string text = readRegularFileOrThrow(path, "config file", 16u << 20);
  if (text.find_first_not_of(" \t\r\n") == std::string::npos)
    throw InputError("config file '" + path + "' is empty: it sets no parameter (a wrong path?)");
  applyConfigText(config, text, path);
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
  // One key once: two spellings of one parameter (max_speed and max-speed, physics and plant) would
  // make the file's meaning depend on which one the parser met last.
  std::map<const ParameterSpec*, std::string> seen;
  for (const auto& [key, node] : table) {
    const std::string name(key.str());
    const std::string where = "config file '" + source_name + "'";
    const ParameterSpec* spec = findParameter(name);
    if (spec == nullptr) {  // named before its value is read: a table or date under an unknown key too
      const std::string hint = suggestParameter(name);
      throw InputError(where + ": unknown parameter '" + name + "'" + (hint.empty() ? "" : " (" + hint + ")"));
    }
    const auto [it, first] = seen.emplace(spec, name);
    if (!first)
      throw InputError(where + ": '" + name + "' and '" + it->second + "' are the same parameter '" + spec->name +
                       "'; give it once");
    setParameter(config, name, tomlNodeText(node, where + ": key '" + name + "'"), where);
  }
}

std::string formatConfigToml(const ScenarioConfig& config) {
  std::string text = "# swarmfield scenario '" + config.scenario + "': every parameter, resolved\n";
  std::string section;
  for (const ParameterSpec* spec : parameterSpecs()) {
    if (spec->section != section) {
      section = spec->section;
      text += "\n# --- " + section + " ---\n";
    }
    std::string line = spec->name + " = " + spec->format(config);
    line.resize(std::max<std::size_t>(line.size(), 40), ' ');
    text += line + " # " + spec->help + (spec->unit.empty() ? "" : " [" + spec->unit + "]") + "\n";
  }
  return text;
}

std::string formatConfigJson(const ScenarioConfig& config) {
  JsonObject parameters;
  for (const ParameterSpec* spec : parameterSpecs()) {
    std::string value = spec->format(config);
    if (value == "inf" || value == "-inf") value = jsonString(value);  // JSON has no infinity
    parameters.addRaw(spec->name, value);
  }
  return parameters.str();
}

}  // namespace swarm::scenario
