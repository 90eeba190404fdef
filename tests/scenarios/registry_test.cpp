// The registry (scenarios/registry.cpp): a part added by one registration is chosen by name, its
// parameters join the one table (flags, TOML, --print-config, suggestions), and the loop treats its
// output like a built-in's. Name clashes are contract errors.
#include "sections.hpp"
#include <swarm/scenario/registry.hpp>
#include <swarm/scenario/simulation.hpp>

#include <gtest/gtest.h>

#include "../common/input_error_text.hpp"

namespace swarm::scenario {
namespace {

// A law that sends every robot along +x at a speed of its own.
struct ConstantLawParams {
  double speed_m_per_s = 1.0;
};
class ConstantLaw final : public Controller {
 public:
  explicit ConstantLaw(double speed) : speed_(speed) {}
  void compute(const ControlInput&, ControlOutput& out, StageTimer&) override {
    out.velocity_targets_m_per_s.col(0).setConstant(speed_);
    out.velocity_targets_m_per_s.col(1).setZero();
  }

 private:
  double speed_;
};

void registerConstantLaw() {
  static bool done = false;
  if (done) return;
  done = true;
  ControllerRegistration r;
  r.name = "test-constant";
  r.description = "every robot along +x";
  r.params<ConstantLawParams>().number("test-speed", "m/s", "the speed", &ConstantLawParams::speed_m_per_s,
                                       Range::positive());
  r.build = [](const PartBuildContext& context) {
    return std::make_unique<ConstantLaw>(context.params<ConstantLawParams>().speed_m_per_s);
  };
  registerPart(std::move(r));
}

TEST(Registry, ARegisteredControllerIsChosenByNameWithItsOwnParameters) {
  registerConstantLaw();
  ScenarioConfig c;
  c.params<SwarmParams>().robots = 50;
  c.params<OutputParams>().quiet = true;
  setParameter(c, "controller", "test-constant", "--controller");
  setParameter(c, "test-speed", "0.2", "--test-speed");
  EXPECT_DOUBLE_EQ(c.params<ConstantLawParams>().speed_m_per_s, 0.2);
  try {
    setParameter(c, "test-speed", "-3", "--test-speed");
    FAIL() << "out of range accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("test-speed"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("> 0"), std::string::npos) << e.what();
  }
  EXPECT_NE(suggestParameter("test-sped").find("test-speed"), std::string::npos);
  const ParameterSpec* spec = findParameter("test_speed");
  ASSERT_NE(spec, nullptr);
  EXPECT_EQ(spec->section, "controller test-constant: every robot along +x");
  const std::string toml = formatConfigToml(c);
  EXPECT_NE(toml.find("test-speed = 0.2"), std::string::npos) << toml;
  EXPECT_NE(toml.find("controller = \"test-constant\""), std::string::npos);

  // The loop applies the plant, the speed limit and the guards to it as to a built-in law.
  c.params<ModelParams>().plant = "ideal";
  c.params<ModelParams>().max_speed_m_per_s = 0.1;
  Simulation simulation(c);
  simulation.advance();
  EXPECT_EQ(simulation.state().limited_count, 50);
  for (int i = 0; i < 50; ++i) {
    EXPECT_DOUBLE_EQ(simulation.state().velocity_targets_m_per_s(i, 0), 0.1);
    EXPECT_EQ(simulation.state().velocity_targets_m_per_s(i, 1), 0.0);
  }
}

TEST(Registry, NameClashesAreContractErrors) {
  registerConstantLaw();
  ControllerRegistration again;
  again.name = "test-constant";
  again.build = [](const PartBuildContext&) { return std::unique_ptr<Controller>(); };
  EXPECT_THROW(registerPart(again), ContractError);
  ControllerRegistration clash;
  clash.name = "test-clash";
  clash.params<ConstantLawParams>().number("alpha", "m^2/s", "taken", &ConstantLawParams::speed_m_per_s,
                                           Range::positive());
  EXPECT_THROW(registerPart(clash), ContractError);
  EXPECT_THROW(PartRegistry::instance().controller("test-clash"), InputError) << "a refused part must not be half added";
  ControllerRegistration spaced;
  spaced.name = "two words";
  EXPECT_THROW(registerPart(spaced), ContractError);
}

TEST(Registry, PhysicsIsAnAliasOfPlantAndBothInOneFileAreRefused) {
  ScenarioConfig c;
  setParameter(c, "physics", "ideal", "--physics");
  EXPECT_EQ(c.params<ModelParams>().plant, "ideal");
  EXPECT_EQ(findParameter("physics"), findParameter("plant"));
  try {
    applyConfigText(c, "physics = \"ideal\"\nplant = \"box2d\"\n", "both.toml");
    FAIL() << "two spellings of one parameter accepted";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("'physics'"), std::string::npos) << m;
    EXPECT_NE(m.find("'plant'"), std::string::npos) << m;
  }
  EXPECT_THROW(applyConfigText(c, "max_speed = 1\nmax-speed = 2\n", "twice.toml"), InputError);
}

TEST(Registry, AnUnregisteredPartInACodeBuiltConfigNamesTheRegisteredOnes) {
  ScenarioConfig c;
  c.params<ModelParams>().estimator = "oracle";
  try {
    validateConfig(c);
    FAIL() << "an unknown estimator passed validation";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("registered: kde"), std::string::npos) << e.what();
  }
}

// Issue 17: an estimator that loses the swarm (its p_hat's mass far from 1) is warned about, once,
// however it got there (the bandwidth range keeps the built-in KDE from it).
class LossyEstimator final : public DensityEstimator {
 public:
  void estimate(const EstimatorInput&, EstimatorOutput& out) override { out.p_hat.setConstant(1e-3); }
};

TEST(Registry, AnEstimateThatLosesTheSwarmIsWarnedAboutOnce) {
  static const bool registered = [] {
    EstimatorRegistration r;
    r.name = "test-lossy";
    r.description = "p_hat of mass 1e-3";
    r.build = [](const PartBuildContext&) { return std::make_unique<LossyEstimator>(); };
    registerPart(std::move(r));
    return true;
  }();
  ASSERT_TRUE(registered);
  const auto lost = [](const Simulation& simulation) {
    int count = 0;
    for (const std::string& w : simulation.warnings()) count += w.find("lost the swarm") != std::string::npos;
    return count;
  };
  ScenarioConfig c;
  c.params<SwarmParams>().robots = 50;
  c.params<ModelParams>().plant = "ideal";
  Simulation healthy(c);
  for (int step = 0; step < 5; ++step) healthy.advance();
  EXPECT_EQ(lost(healthy), 0);
  setParameter(c, "estimator", "test-lossy", "--estimator");
  Simulation simulation(c);
  for (int step = 0; step < 5; ++step) simulation.advance();
  EXPECT_NEAR(simulation.state().mass, 1e-3, 1e-9);
  EXPECT_EQ(lost(simulation), 1);
}

// A law that steers by headings is refused on a plant without them, by name, before anything is
// built, and runs on diff-drive.
TEST(Registry, ALawThatNeedsHeadingsIsRefusedOnAPlantWithoutThem) {
  static const bool registered = [] {
    ControllerRegistration r;
    r.name = "test-heading-law";
    r.description = "zero targets, but declares that it steers by headings";
    r.traits.knowledge = RobotKnowledge::OwnPosition;
    r.traits.needs_headings = true;
    r.build = [](const PartBuildContext& context) { return PartRegistry::instance().controller("none").build(context); };
    registerPart(std::move(r));
    return true;
  }();
  ASSERT_TRUE(registered);
  ScenarioConfig c;
  c.params<SwarmParams>().robots = 20;
  c.params<ModelParams>().controller = "test-heading-law";
  for (const char* plant : {"ideal", "box2d", "double-integrator"}) {
    c.params<ModelParams>().plant = plant;
    const std::string error = swarm::test::inputErrorText([&] { validateConfig(c); });
    EXPECT_NE(error.find("steers by the robots' headings, which plant '" + std::string(plant) + "' does not have"),
              std::string::npos)
        << plant << ": " << error;
  }
  c.params<ModelParams>().plant = "diff-drive";
  Simulation simulation(c);
  simulation.advance();
  EXPECT_EQ(simulation.state().steps, 1);
}

TEST(Registry, EveryBuiltInPartIsListed) {
  const PartRegistry& r = PartRegistry::instance();
  const auto names = [](const auto& registrations) {
    std::vector<std::string> out;
    for (const auto& x : registrations) out.push_back(x.name);
    return out;
  };
  EXPECT_EQ(names(r.plants()), (std::vector<std::string>{"box2d", "ideal", "diff-drive", "double-integrator"}));
  const auto estimators = names(r.estimators());  // then any a test registered (test-lossy)
  EXPECT_EQ(std::vector<std::string>(estimators.begin(), estimators.begin() + 4),
            (std::vector<std::string>{"kde", "consensus", "local-kde", "density-filter"}));
  const auto controllers = names(r.controllers());
  EXPECT_EQ(std::vector<std::string>(controllers.begin(), controllers.begin() + 8),
            (std::vector<std::string>{"feedback", "none", "feedback-repulsion", "feedback-local", "markov", "psg-imc",
                                      "assignment", "field-diffusion"}));
  EXPECT_EQ(names(r.targetSchedules()), (std::vector<std::string>{"static", "relay", "moving-blob"}));
  EXPECT_EQ(names(r.behaviours()), (std::vector<std::string>{"failures", "stuck", "effort"}));
}

}  // namespace
}  // namespace swarm::scenario
