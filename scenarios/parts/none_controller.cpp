// controller none: zero velocity targets (open loop): the robots only diffuse.
#include <swarm/scenario/registry.hpp>

#include <memory>

namespace swarm::scenario {
namespace {

class NoController final : public Controller {
 public:
  void compute(const ControlInput& /*in*/, ControlOutput& out, StageTimer& /*timer*/) override {
    out.velocity_targets_m_per_s.setZero();
  }
};

}  // namespace

void registerNoController(PartRegistry& registry) {
  ControllerRegistration r;
  r.name = "none";
  r.description = "zero velocity targets (open loop): the robots only diffuse";
  r.traits.knowledge = RobotKnowledge::Nothing;  // open loop: it reads neither positions nor an estimate
  r.build = [](const PartBuildContext&) { return std::make_unique<NoController>(); };
  registry.add(std::move(r));
}

}  // namespace swarm::scenario
