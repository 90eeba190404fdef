// The parameter table and its machinery: a run's configuration is a set of sections, each a plain
// struct of parameters in SI units with the unit in every name, declared next to the code that reads
// it (the model's core sections in model.hpp, the outputs' in recorder.hpp, each part's in its own
// file) and registered in the registry (registry.hpp). One table of ParameterSpec describes all of
// them: flags, TOML keys, --set, --help, --print-config and docs/config.md.
//
// The configuration is read by the factory (factory.cpp), which resolves it into the closed model
// (SimulationModel), and by each section's owner through its own struct; nothing else reads it.
#pragma once

#include <swarm/common/text.hpp>
#include <swarm/common/types.hpp>

#include <any>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <typeindex>
#include <vector>

namespace swarm::scenario {

// One struct per section, created with its defaults on first use (a scenario's defaults or a flag
// then change it). Copyable with the config.
class SectionValues {
 public:
  template <class P>
  P& get() {
    std::any& slot = values_[std::type_index(typeid(P))];
    if (!slot.has_value()) slot = P{};
    return std::any_cast<P&>(slot);
  }
  template <class P>
  const P& get() const {
    const auto it = values_.find(std::type_index(typeid(P)));
    if (it == values_.end()) {
      static const P defaults{};
      return defaults;
    }
    return std::any_cast<const P&>(it->second);
  }

 private:
  std::map<std::type_index, std::any> values_;
};

struct ScenarioConfig {
  std::string scenario = "transport";  // the scenario (executable) name: titles, the default output directory
  SectionValues sections;              // every parameter, by section struct: config.params<TimeParams>().dt_s
  // Parameters given by a file, a flag or --set (not by a scenario's defaults), by canonical name:
  // a parameter of a part the run does not use is worth a warning only when someone set it.
  std::set<std::string> set_by_user;

  template <class P>
  P& params() { return sections.get<P>(); }
  template <class P>
  const P& params() const { return sections.get<P>(); }
};

// One parameter: its flag / TOML key, unit, allowed range and how to read and print it.
struct ParameterSpec {
  std::string name;   // flag without dashes, also the TOML key and the --set key
  std::string unit;   // "" for dimensionless
  std::string help;
  std::string allowed;  // the allowed values, as printed in errors
  std::string section;  // heading in --help, --print-config and docs/config.md, e.g. "controller feedback"
  std::vector<std::string> aliases;  // older names accepted for it (physics for plant)
  bool is_switch = false;  // a flag without value (true when given)
  // Parses text into the config; throws InputError("... allowed ...") without the key (added by the caller).
  std::function<void(ScenarioConfig&, const std::string&)> parse;
  // The value as a TOML literal.
  std::function<std::string(const ScenarioConfig&)> format;
};

// --- building specs (every section, core or part, uses the same builders) ----------------------

// Range over [lo, hi]; lo_open / hi_open exclude the end.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;
  bool allow_inf = false;

  static Range positive(bool allow_inf = false) {
    return Range{0, std::numeric_limits<double>::infinity(), true, false, allow_inf};
  }
  static Range nonNegative() { return Range{0, std::numeric_limits<double>::infinity(), false, false, false}; }
  static Range between(double lo, double hi) { return Range{lo, hi, false, false, false}; }
  std::string describe() const;
  bool contains(double v) const;
};

// Where a parameter's value lives in a config: a member of a section's struct.
template <class T>
struct ConfigField {
  std::function<T&(ScenarioConfig&)> get;
  std::function<const T&(const ScenarioConfig&)> read;
};
template <class P, class T>
ConfigField<T> sectionField(T P::*member) {
  return {[member](ScenarioConfig& c) -> T& { return c.params<P>().*member; },
          [member](const ScenarioConfig& c) -> const T& { return c.params<P>().*member; }};
}

ParameterSpec numberParameter(std::string name, std::string unit, std::string help, ConfigField<double> field,
                              Range range);
ParameterSpec integerParameter(std::string name, std::string unit, std::string help, ConfigField<int> field,
                               long long lo, long long hi);
ParameterSpec seedParameter(std::string name, std::string help, ConfigField<std::uint64_t> field);
ParameterSpec textParameter(std::string name, std::string help, ConfigField<std::string> field,
                            std::string allowed, bool may_be_empty);
ParameterSpec switchParameter(std::string name, std::string help, ConfigField<bool> field);
// A string with a fixed set of values.
ParameterSpec choiceParameter(std::string name, std::string help, ConfigField<std::string> field,
                              std::vector<std::string> choices);
// An enum spelled by names; `noun` words the error ("unknown mode; allowed: a or b").
template <class Enum>
ParameterSpec enumParameter(std::string name, std::string help, ConfigField<Enum> field, std::string noun,
                            std::vector<std::pair<std::string, Enum>> names);

// No number parameter may exceed this in magnitude (infinity aside, where a range allows it): the
// loop multiplies parameters with each other and with densities, which would overflow a double.
inline constexpr double kMaxParameterMagnitude = 1e100;

// The readers behind every number and integer parameter (and the batch tools' own options): throw
// InputError("not a number; allowed: ...") or ("out of range; allowed: ...") without the key.
double parseNumberInRange(const std::string& text, const Range& range);
long long parseIntegerInRange(const std::string& text, long long lo, long long hi);
// "AxB" or "A" (square), both integers within [lo, hi].
std::pair<int, int> parseIntegerPair(const std::string& text, long long lo, long long hi, const std::string& allowed);
// A switch's value as every switch reads it: true / false (also 1 / 0, on / off, yes / no); null
// for anything else. A switch on a command line may be followed by one of these words.
std::optional<bool> parseBooleanWord(const std::string& text);
// Comma-separated numbers in the range (empty items skipped).
std::vector<double> parseNumberList(const std::string& text, const Range& range, const std::string& allowed);

// Shortest text that reads back as the same double ("30.0", "0.0005", "inf"), for TOML and messages.
std::string formatDouble(double value);
// The value as a TOML string literal (quotes and escapes).
std::string quoteToml(const std::string& text);

// --- the table ----------------------------------------------------------------------------

// Every parameter: each registered section's, in the order they are documented and printed.
// References stay valid when parts register later.
const std::vector<const ParameterSpec*>& parameterSpecs();

// Finds a spec by name or alias ('_' and '-' are interchangeable). Null if unknown.
const ParameterSpec* findParameter(const std::string& name);

// "did you mean ..." text for an unknown name ("" if nothing is close).
std::string suggestParameter(const std::string& unknown_name);

// Sets one parameter from text and records it in set_by_user; errors name the source (e.g. "--set"
// or the file), key, value, range.
void setParameter(ScenarioConfig& config, const std::string& name, const std::string& value,
                  const std::string& source);

// The resolved configuration as a TOML document that --config reads back.
std::string formatConfigToml(const ScenarioConfig& config);
// Every parameter as a JSON object of its TOML literals (summary.json's "parameters").
std::string formatConfigJson(const ScenarioConfig& config);

// Applies a TOML file (flat table of parameters). Throws InputError naming the file and key.
void applyConfigFile(ScenarioConfig& config, const std::string& path);

// The same for TOML text already in memory (the fuzzer's entry point); source_name stands for the file in messages.
void applyConfigText(ScenarioConfig& config, const std::string& text, const std::string& source_name);

// --- template definitions ----------------------------------------------------------------------

template <class Enum>
ParameterSpec enumParameter(std::string name, std::string help, ConfigField<Enum> field, std::string noun,
                            std::vector<std::pair<std::string, Enum>> names) {
  ParameterSpec spec;
  spec.name = std::move(name);
  spec.help = std::move(help);
  for (std::size_t i = 0; i < names.size(); ++i)
    spec.allowed += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i].first;
  spec.parse = [get = field.get, names, noun = std::move(noun), allowed = spec.allowed](ScenarioConfig& c,
                                                                                      const std::string& raw) {
    const std::string text = trim(raw);
    for (const auto& [spelling, value] : names)
      if (text == spelling) {
        get(c) = value;
        return;
      }
    throw InputError("unknown " + noun + "; allowed: " + allowed);
  };
  spec.format = [read = field.read, names](const ScenarioConfig& c) {
    for (const auto& [spelling, value] : names)
      if (read(c) == value) return quoteToml(spelling);
    return quoteToml("?");
  };
  return spec;
}

}  // namespace swarm::scenario
