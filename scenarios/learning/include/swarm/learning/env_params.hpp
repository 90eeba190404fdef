// The learning environment's own options (docs/learning.md): what a policy observes, what it is
// rewarded for, when an episode ends. They live in the configuration beside the simulation's
// sections (ScenarioConfig holds any section struct) but in a table of their own, so the scenario
// executables and their TOML files never see them; the same builders, messages and ranges apply.
#pragma once

#include <swarm/scenario/config.hpp>
#include <swarm/scenario/model.hpp>

#include <string>
#include <vector>

namespace swarm::learning {

using scenario::ParameterSpec;

// The most neighbour slots (obs-neighbours) and the largest patch side (obs-patch).
inline constexpr int kMaxNeighbours = 64;
inline constexpr int kMaxPatchCells = 15;

enum class RewardMetric { None, Hellinger, L2, SlicedW2 };
enum class PatchSource { Central, Own };

// The section "learning environment".
struct EnvParams {
  int patch_cells = 5;                            // obs-patch: k of the k x k patches (odd; 0 = none)
  PatchSource patch_source = PatchSource::Central;  // obs-patch-source: p_hat of the estimator or the robot's own
  int neighbours = 6;                             // obs-neighbours: m nearest within the radius
  double radius_m = 0.1;                          // obs-radius: the observation's communication radius
  RewardMetric metric = RewardMetric::Hellinger;  // reward-metric
  int bins_x = 8, bins_y = 8;                     // reward-bins: the Hellinger histogram's bins
  double shared_weight = 1.0;                     // reward-shared
  double local_weight = 0.0;                      // reward-local
  double contact_weight = 0.0;                    // reward-contact (per touching robot)
  double effort_weight = 0.0;                     // reward-effort (per |u|^2 / v_max^2)
  int episode_periods = 500;                      // episode-periods: truncation
  double done_threshold = 0.0;                    // done-threshold: the metric below it ... (0 = never)
  int done_periods = 10;                          // done-periods: ... for this many periods terminates
};

// The table (section "learning environment"), in documentation order.
const std::vector<ParameterSpec>& envParameterSpecs();
// By name ('_' and '-' interchangeable); null if unknown.
const ParameterSpec* findEnvParameter(const std::string& name);
// Sets one option from text; InputError naming the source, the key, the value and what is allowed,
// or an unknown name with the nearest option (or simulation parameter) suggested.
void setEnvParameter(scenario::ScenarioConfig& config, const std::string& name, const std::string& value,
                     const std::string& source);
const EnvParams& envParams(const scenario::ScenarioConfig& config);
std::string metricName(RewardMetric metric);

// The relations of the options with the model (bins that divide the grid, a patch source the
// estimator makes, a finite speed limit, a threshold with a metric). Throws InputError.
void validateEnvParams(const EnvParams& params, const scenario::ModelSpec& model, const std::string& estimator);

}  // namespace swarm::learning
