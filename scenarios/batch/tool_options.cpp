// The batch tools' own command lines, read with the parameter table's readers.
#include <swarm/scenario/batch.hpp>
#include <swarm/scenario/version.hpp>

#include <cstdio>
#include <cstdlib>

#include <swarm/common/text.hpp>
#include <swarm/common/types.hpp>
#include <swarm/scenario/config.hpp>

#include <algorithm>

namespace swarm::scenario::batch {

ToolOption integerOption(std::string flag, std::string help, int& target, long long lo, long long hi) {
  ToolOption option{std::move(flag), "K", std::move(help), nullptr};
  option.apply = [&target, lo, hi](const std::string& value) { target = static_cast<int>(parseIntegerInRange(value, lo, hi)); };
  return option;
}

ToolOption textOption(std::string flag, std::string value_name, std::string help, std::string& target) {
  ToolOption option{std::move(flag), std::move(value_name), std::move(help), nullptr};
  option.apply = [&target](const std::string& value) {
    if (value.empty()) throw InputError("empty; allowed: a non-empty value");
    target = value;
  };
  return option;
}

ToolOption switchOption(std::string flag, std::string help, bool& target) {
  ToolOption option{std::move(flag), "", std::move(help), nullptr};
  option.apply = [&target](const std::string& value) {
    const std::optional<bool> word = value.empty() ? std::optional<bool>(true) : parseBooleanWord(value);
    if (!word) throw InputError("not a boolean; allowed: true or false (or the switch alone)");
    target = *word;
  };
  return option;
}

ToolOption setOption(std::vector<Assignment>& target) {
  ToolOption option{"set", "KEY=VALUE", "set a scenario parameter in every run (checked like the scenario's --set)", nullptr};
  option.apply = [&target](const std::string& item) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0) throw InputError("'" + item + "': expected KEY=VALUE");
    target.emplace_back(item.substr(0, eq), item.substr(eq + 1));
  };
  return option;
}

std::vector<Assignment> checkAssignments(const ScenarioCatalog& catalog, const std::vector<Assignment>& assignments,
                                         const std::vector<std::string>& controlled,
                                         const std::function<std::string(const std::string&)>& controlled_reason,
                                         const std::string& flag) {
  std::vector<Assignment> checked;
  for (const auto& [key, value] : assignments) {
    const std::string name = catalog.canonical(key);
    if (name.empty()) {
      const std::string hint = catalog.suggest(key);
      throw InputError(flag + " = '" + key + "=" + value + "': unknown parameter '" + key + "'" +
                       (hint.empty() ? "" : " (" + hint + ")"));
    }
    if (std::find(controlled.begin(), controlled.end(), name) != controlled.end())
      throw InputError(flag + " = '" + key + "=" + value + "': " + name + ": " + controlled_reason(name));
    checked.emplace_back(name, value);
  }
  return checked;
}

void parseToolOptions(int argc, const char* const* argv, const std::vector<ToolOption>& options,
                      std::vector<std::string>* positional, bool* help) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      *help = true;
      continue;
    }
    if (arg == "--version") {  // like --help, it answers and nothing runs
      const std::string program = argv[0];
      std::printf("%s\n", versionLine(program.substr(program.find_last_of('/') + 1)).c_str());
      std::exit(0);
    }
    if (arg.rfind("--", 0) != 0) {
      if (positional == nullptr) throw InputError("unexpected argument '" + arg + "'; see --help");
      positional->push_back(arg);
      continue;
    }
    const auto eq = arg.find('=');
    const std::string flag = arg.substr(2, eq == std::string::npos ? std::string::npos : eq - 2);
    const auto it = std::find_if(options.begin(), options.end(), [&](const ToolOption& o) { return o.flag == flag; });
    if (it == options.end()) {
      std::string known;
      for (const auto& o : options) known += (known.empty() ? "--" : ", --") + o.flag;
      throw InputError("unknown option '--" + flag + "' (options: " + known + "; see --help)");
    }
    std::string value;
    if (eq != std::string::npos) {
      value = arg.substr(eq + 1);  // a switch reads it as a boolean
    } else if (it->value_name.empty()) {  // a switch: alone, or followed by true / false
      if (i + 1 < argc && parseBooleanWord(argv[i + 1])) value = argv[++i];
    } else {
      if (i + 1 >= argc) throw InputError("--" + flag + " needs a value (" + it->value_name + ")");
      value = argv[++i];
    }
    try {
      it->apply(value);
    } catch (const InputError& error) {
      throw InputError("--" + flag + (value.empty() ? "" : " = '" + value + "'") + ": " + error.what());
    }
  }
}

std::vector<std::string> parseNameList(const std::string& text, const std::string& flag) {
  std::vector<std::string> names;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    const std::string name = trim(text.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (name.empty()) throw InputError(flag + ": an empty name in '" + text + "'");
    if (std::find(names.begin(), names.end(), name) != names.end())
      throw InputError(flag + ": '" + name + "' is listed twice; give each once");
    names.push_back(name);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return names;
}

std::string toolOptionsHelp(const std::vector<ToolOption>& options) {
  std::string text;
  for (const auto& o : options) {
    std::string flag = "  --" + o.flag + (o.value_name.empty() ? "" : " " + o.value_name);
    flag.resize(std::max<std::size_t>(flag.size() + 2, 22), ' ');
    text += flag + o.help + "\n";
  }
  return text + "  --version           the swarmfield version and git commit\n";
}

}  // namespace swarm::scenario::batch
