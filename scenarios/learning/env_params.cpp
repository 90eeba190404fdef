#include <swarm/learning/env_params.hpp>

#include <swarm/common/format.hpp>
#include <swarm/common/text.hpp>
#include <swarm/scenario/registry.hpp>

#include <algorithm>
#include <cmath>

namespace swarm::learning {
namespace sc = swarm::scenario;

namespace {

const char* const kSection = "learning environment";

std::vector<ParameterSpec> makeSpecs() {
  using sc::sectionField;
  std::vector<ParameterSpec> specs;
  specs.push_back(sc::integerParameter("obs-patch", "cells",
                                       "k: each robot observes k x k samples of p_hat and of p_star around it, one grid "
                                       "cell apart (odd; 0 = no patch)",
                                       sectionField(&EnvParams::patch_cells), 0, kMaxPatchCells));
  specs.back().parse = [parse = specs.back().parse](sc::ScenarioConfig& c, const std::string& text) {
    parse(c, text);
    const int k = c.params<EnvParams>().patch_cells;
    if (k % 2 == 0 && k != 0) throw InputError("an even patch has no centre cell; allowed: 0 or an odd integer 1 to 15");
  };
  specs.back().allowed = "0 or an odd integer 1 to 15";
  specs.push_back(sc::enumParameter<PatchSource>(
      "obs-patch-source", "whose estimate the p_hat patch shows: central (the estimator's p_hat) or own (the robot's own "
      "estimate: a distributed estimator, consensus or local-kde)",
      sectionField(&EnvParams::patch_source), "patch source",
      {{"central", PatchSource::Central}, {"own", PatchSource::Own}}));
  specs.push_back(sc::integerParameter("obs-neighbours", "",
                                       "m: the offsets and velocities of up to m nearest robots within obs-radius, "
                                       "padded with zeros and masked",
                                       sectionField(&EnvParams::neighbours), 0, kMaxNeighbours));
  specs.push_back(sc::numberParameter("obs-radius", "m", "the observation's communication radius (neighbours)",
                                      sectionField(&EnvParams::radius_m), sc::Range::positive()));
  specs.push_back(sc::enumParameter<RewardMetric>(
      "reward-metric", "the shared reward is minus the change of this metric, divided by its value at the episode's "
      "start: hellinger (bin histogram of the robots vs p_star's bin masses), l2 (||p_hat - p_star||), sliced-w2 "
      "(sliced 2-Wasserstein of the robots vs p_star, m) or none",
      sectionField(&EnvParams::metric), "reward metric",
      {{"hellinger", RewardMetric::Hellinger}, {"l2", RewardMetric::L2}, {"sliced-w2", RewardMetric::SlicedW2},
       {"none", RewardMetric::None}}));
  {
    ParameterSpec bins;
    bins.name = "reward-bins";
    bins.unit = "bins";
    bins.help = "the Hellinger metric's bins per axis, B (B x B) or BXxBY; each must divide the grid's cells along its axis";
    bins.allowed = "B or BxB, integers 1 to 256";
    bins.parse = [](sc::ScenarioConfig& c, const std::string& text) {
      const auto [bx, by] = sc::parseIntegerPair(text, 1, 256, "B or BxB, integers 1 to 256");
      c.params<EnvParams>().bins_x = bx;
      c.params<EnvParams>().bins_y = by;
    };
    bins.format = [](const sc::ScenarioConfig& c) {
      const EnvParams& p = c.params<EnvParams>();
      return sc::quoteToml(std::to_string(p.bins_x) + "x" + std::to_string(p.bins_y));
    };
    specs.push_back(std::move(bins));
  }
  specs.push_back(sc::numberParameter("reward-shared", "", "weight of the shared reward (every robot gets it)",
                                      sectionField(&EnvParams::shared_weight), sc::Range{}));
  specs.push_back(sc::numberParameter("reward-local", "",
                                      "weight of the local reward: (p_star - p_hat) at the robot, times the arena's "
                                      "area (positive where the target wants more robots than are there)",
                                      sectionField(&EnvParams::local_weight), sc::Range{}));
  specs.push_back(sc::numberParameter("reward-contact", "", "penalty per robot touching the robot (discs closer "
                                      "than the sum of their radii, for every plant)",
                                      sectionField(&EnvParams::contact_weight), sc::Range::nonNegative()));
  specs.push_back(sc::numberParameter("reward-effort", "",
                                      "penalty per unit of |u|^2 / v_max^2, u the velocity target the plant followed",
                                      sectionField(&EnvParams::effort_weight), sc::Range::nonNegative()));
  specs.push_back(sc::integerParameter("episode-periods", "periods",
                                       "an episode is truncated after this many control periods",
                                       sectionField(&EnvParams::episode_periods), 1, 100000000));
  specs.push_back(sc::numberParameter("done-threshold", "",
                                      "an episode terminates once the metric stays below this for done-periods "
                                      "periods (in the metric's unit; 0 = never)",
                                      sectionField(&EnvParams::done_threshold), sc::Range::nonNegative()));
  specs.push_back(sc::integerParameter("done-periods", "periods", "how long the metric must stay below done-threshold",
                                       sectionField(&EnvParams::done_periods), 1, 100000000));
  for (ParameterSpec& spec : specs) spec.section = kSection;
  return specs;
}

std::string normalised(const std::string& name) {
  std::string key = trim(name);
  std::replace(key.begin(), key.end(), '_', '-');
  return key;
}

}  // namespace

const std::vector<ParameterSpec>& envParameterSpecs() {
  static const std::vector<ParameterSpec> specs = makeSpecs();
  return specs;
}

const ParameterSpec* findEnvParameter(const std::string& name) {
  const std::string key = normalised(name);
  for (const ParameterSpec& spec : envParameterSpecs())
    if (spec.name == key) return &spec;
  return nullptr;
}

void setEnvParameter(sc::ScenarioConfig& config, const std::string& name, const std::string& value,
                     const std::string& source) {
  const ParameterSpec* spec = findEnvParameter(name);
  if (spec == nullptr) {
    const std::string key = normalised(name);
    std::size_t best = std::string::npos;
    std::string best_name;
    for (const ParameterSpec& s : envParameterSpecs())
      if (const std::size_t d = editDistance(key, s.name); d < best) best = d, best_name = s.name;
    std::string hint;
    if (!best_name.empty() && best <= std::max<std::size_t>(2, key.size() / 3))
      hint = "did you mean '" + best_name + "'?";
    else
      hint = sc::suggestParameter(name);
    throw InputError(source + ": unknown parameter '" + name + "'" + (hint.empty() ? "" : " (" + hint + ")"));
  }
  try {
    spec->parse(config, value);
  } catch (const InputError& error) {
    throw InputError(source + ": " + spec->name + " = '" + value + "'" + (spec->unit.empty() ? "" : " " + spec->unit) +
                     ": " + error.what());
  }
}

const EnvParams& envParams(const sc::ScenarioConfig& config) { return config.params<EnvParams>(); }

std::string metricName(RewardMetric metric) {
  switch (metric) {
    case RewardMetric::None: return "none";
    case RewardMetric::Hellinger: return "hellinger";
    case RewardMetric::L2: return "l2";
    case RewardMetric::SlicedW2: return "sliced-w2";
  }
  return "?";
}

void validateEnvParams(const EnvParams& p, const sc::ModelSpec& model, const std::string& estimator) {
  if (!std::isfinite(model.max_speed_m_per_s))
    throw InputError("the environment's actions are velocity targets bounded by max-speed, which is inf: give a "
                     "finite max-speed (m/s)");
  if (p.metric == RewardMetric::Hellinger && (model.grid.nx % p.bins_x != 0 || model.grid.ny % p.bins_y != 0))
    throw InputError("reward-bins = " + std::to_string(p.bins_x) + "x" + std::to_string(p.bins_y) +
                     ": the bins must divide the grid's " + std::to_string(model.grid.nx) + "x" +
                     std::to_string(model.grid.ny) + " cells along each axis (grid)");
  if (p.patch_source == PatchSource::Own && p.patch_cells > 0 &&
      !sc::PartRegistry::instance().estimator(estimator).traits.local_estimates)
    throw InputError("obs-patch-source = 'own' needs each robot's own estimate, which estimator '" + estimator +
                     "' does not make; allowed with a distributed estimator (consensus, local-kde)");
  if (p.metric == RewardMetric::None && p.done_threshold > 0.0)
    throw InputError("done-threshold = " + formatNumber(p.done_threshold) +
                     " ends an episode on the metric, but reward-metric is 'none': choose a metric or set 0");
}

}  // namespace swarm::learning
