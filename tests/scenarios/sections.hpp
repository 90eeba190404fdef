// What the scenario tests set: every public section, typed (c.params<SwarmParams>().robots = 64),
// and any parameter by name (a part's own section is private to its file).
#pragma once

#include <swarm/scenario/config.hpp>
#include <swarm/scenario/evaluation.hpp>
#include <swarm/scenario/model.hpp>
#include <swarm/scenario/obstacles.hpp>
#include <swarm/scenario/parts/box2d_setup.hpp>
#include <swarm/scenario/parts/density_kernel.hpp>
#include <swarm/scenario/parts/failures.hpp>
#include <swarm/scenario/parts/paper_field.hpp>
#include <swarm/scenario/parts/stuck.hpp>
#include <swarm/scenario/recorder.hpp>

#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

namespace swarm::scenario {

// Sets parameters by name, as a flag would (an InputError is a broken test).
inline void setParameters(ScenarioConfig& config, std::initializer_list<std::pair<const char*, std::string>> values) {
  for (const auto& [name, value] : values) setParameter(config, name, value, "test");
}

// The warnings without the Box2D plant's soft-contact one, which the paper's defaults (5 mm robots,
// 4 substeps) always give: tests of other warnings count theirs alone.
inline std::vector<std::string> withoutSoftContactWarning(std::vector<std::string> warnings) {
  std::erase_if(warnings, [](const std::string& w) { return w.rfind("robots will overlap by up to about", 0) == 0; });
  return warnings;
}

}  // namespace swarm::scenario
