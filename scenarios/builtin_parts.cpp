// The built-in parts, one file each under parts/, and the sections several of them share. Adding a
// part: its file, and one line here.
#include <swarm/scenario/parts/box2d_setup.hpp>
#include <swarm/scenario/parts/density_kernel.hpp>
#include <swarm/scenario/parts/goal_driving.hpp>
#include <swarm/scenario/parts/paper_field.hpp>
#include <swarm/scenario/registry.hpp>

namespace swarm::scenario {

void registerBox2dPlant(PartRegistry& registry);
void registerPointPlant(PartRegistry& registry);
void registerDiffDrivePlant(PartRegistry& registry);
void registerDoubleIntegratorPlant(PartRegistry& registry);
void registerKdeEstimator(PartRegistry& registry);
void registerDistributedEstimators(PartRegistry& registry);
void registerLocalFeedbackController(PartRegistry& registry);
void registerFeedbackController(PartRegistry& registry);
void registerNoController(PartRegistry& registry);
void registerRepulsionController(PartRegistry& registry);
void registerMarkovControllers(PartRegistry& registry);
void registerFieldDiffusionController(PartRegistry& registry);
void registerAssignmentController(PartRegistry& registry);
void registerDensityFilter(PartRegistry& registry);
void registerTargetSchedules(PartRegistry& registry);
void registerFailures(PartRegistry& registry);
void registerStuckCounter(PartRegistry& registry);
void registerEffortMeter(PartRegistry& registry);

void registerBuiltinParts(PartRegistry& registry) {
  registerBox2dSolverSection(registry);    // shared by box2d and diff-drive
  registerDensityKernelSection(registry);  // shared by kde, consensus and local-kde
  registerPaperLawSection(registry);       // shared by feedback, feedback-repulsion and feedback-local
  registerGoalDrivingSection(registry);    // shared by markov, psg-imc and assignment
  registerBox2dPlant(registry);
  registerPointPlant(registry);
  registerDiffDrivePlant(registry);
  registerDoubleIntegratorPlant(registry);
  registerKdeEstimator(registry);
  registerDistributedEstimators(registry);  // consensus, local-kde and their communication section
  registerFeedbackController(registry);
  registerNoController(registry);
  registerRepulsionController(registry);
  registerLocalFeedbackController(registry);
  registerMarkovControllers(registry);  // markov, psg-imc and their chain section
  registerAssignmentController(registry);
  registerFieldDiffusionController(registry);
  registerDensityFilter(registry);
  registerTargetSchedules(registry);  // static, relay, moving-blob
  registerFailures(registry);         // behaviours run in this order
  registerStuckCounter(registry);
  registerEffortMeter(registry);
}

}  // namespace swarm::scenario
