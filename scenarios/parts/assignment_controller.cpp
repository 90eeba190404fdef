// controller assignment: optimal-transport assignment (control/assignment.hpp). A supervisor that
// sees every robot draws one goal point per responsive robot from p* (stratified: each cell gets
// floor or ceil of its share), assigns robots to goals by the exact minimum of sum |x_i - g_a(i)|^2
// (LEMON's network simplex with an optimality certificate), and each robot drives straight to its
// goal (goal_driving.hpp). It re-assigns every assignment-period from the current positions, so
// robots pushed off course swap goals; the goals are drawn again when p* moves or a robot fails
// (the survivors share the target).
#include <swarm/control/assignment.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/parts/goal_driving.hpp>
#include <swarm/scenario/registry.hpp>

#include <chrono>
#include <cmath>
#include <memory>

namespace swarm::scenario {
namespace {

constexpr std::uint64_t kAssignmentStream = 0x61737367ull;  // "assg"
constexpr int kMaxAssignedRobots = 100000;                  // OptimalAssignment's own limit
constexpr int kSlowAssignmentRobots = 4096;                 // a solve takes seconds beyond (docs/baselines.md)

struct AssignmentParams {
  double period_s = 2.0;
  control::GoalSampling sampling = control::GoalSampling::Stratified;
};

class AssignmentController final : public Controller {
 public:
  AssignmentController(const SimulationModel& m, const AssignmentParams& params, double approach_time_s,
                       std::uint64_t seed)
      : params_(params),
        approach_time_s_(approach_time_s),
        seed_(seed),
        solver_(m.arena.width_m, m.arena.height_m),
        sampler_(m.grid, m.obstacle_mask),
        goals_m_(PointArray::Zero(m.robots, 2)) {}

  void compute(const ControlInput& in, ControlOutput& out, StageTimer& /*timer*/) override {
    const PointArray& x = in.swarm.positions_m;
    const Eigen::Index n = x.rows();
    Eigen::Index alive = 0;
    for (Eigen::Index i = 0; i < n; ++i) alive += !in.responsive || (*in.responsive)[static_cast<std::size_t>(i)];
    const bool target_moved = !(in.p_star.array() == target_.array()).all();
    const auto step = static_cast<std::int64_t>(std::floor(in.time_s / params_.period_s + 1e-9));
    if (target_moved || alive != drawn_for_) drawGoals(in.p_star, alive, step);
    if (target_moved || step > last_step_ || alive != assigned_for_) assign(in, alive, step);
    driveToGoals(x, goals_m_, approach_time_s_, in.responsive, out.velocity_targets_m_per_s);
    double squared = 0.0;
    for (Eigen::Index i = 0; i < n; ++i)
      if (!in.responsive || (*in.responsive)[static_cast<std::size_t>(i)]) squared += (goals_m_.row(i) - x.row(i)).squaredNorm();
    goal_distance_rms_m_ = alive > 0 ? std::sqrt(squared / static_cast<double>(alive)) : 0.0;
  }

  std::vector<std::string> metricColumns() const override { return {"goal_distance_rms_m"}; }
  void metricValues(double* values) const override { values[0] = goal_distance_rms_m_; }
  void writeSummary(JsonObject& summary, const RunHistory&) const override {
    JsonObject a;
    a.add("period_s", params_.period_s)
        .add("goal_sampling", params_.sampling == control::GoalSampling::Stratified ? "stratified" : "independent")
        .add("assignments", assignments_)
        .add("goal_draws", goal_draws_)
        .add("cost_first_m2", first_cost_m2_)
        .add("cost_last_m2", last_.cost_m2)
        .add("optimality_gap_bound_m2", last_.optimality_gap_bound_m2)
        .add("rounds_last", last_.rounds)
        .add("arcs_last", last_.arcs)
        .add("solve_seconds_total", solve_seconds_)
        .add("goal_distance_rms_final_m", goal_distance_rms_m_);
    summary.add("assignment", a);
  }

 private:
  void drawGoals(const GridField& p_star, Eigen::Index alive, std::int64_t step) {
    target_ = p_star;
    sampler_.setDensity(p_star);
    sampler_.sample(static_cast<int>(alive), Rng::streamSeed(seed_, static_cast<std::uint64_t>(step)), params_.sampling,
                    drawn_m_);
    drawn_for_ = alive;
    ++goal_draws_;
  }

  void assign(const ControlInput& in, Eigen::Index alive, std::int64_t step) {
    const PointArray& x = in.swarm.positions_m;
    alive_positions_m_.resize(alive, 2);
    alive_index_.clear();
    for (Eigen::Index i = 0; i < x.rows(); ++i)
      if (!in.responsive || (*in.responsive)[static_cast<std::size_t>(i)]) {
        alive_positions_m_.row(static_cast<Eigen::Index>(alive_index_.size())) = x.row(i);
        alive_index_.push_back(static_cast<int>(i));
      }
    const auto start = std::chrono::steady_clock::now();
    last_ = solver_.solve(alive_positions_m_, drawn_m_, goal_of_robot_);
    solve_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    for (std::size_t k = 0; k < alive_index_.size(); ++k)
      goals_m_.row(alive_index_[k]) = drawn_m_.row(goal_of_robot_[k]);
    if (assignments_ == 0) first_cost_m2_ = last_.cost_m2;
    ++assignments_;
    assigned_for_ = alive;
    last_step_ = step;
  }

  AssignmentParams params_;
  double approach_time_s_;
  std::uint64_t seed_;
  control::OptimalAssignment solver_;
  control::GoalSampler sampler_;
  GridField target_;
  PointArray drawn_m_, goals_m_, alive_positions_m_;
  std::vector<int> alive_index_, goal_of_robot_;
  Eigen::Index drawn_for_ = -1, assigned_for_ = -1;
  std::int64_t last_step_ = -1, assignments_ = 0, goal_draws_ = 0;
  control::AssignmentResult last_;
  double first_cost_m2_ = 0.0, solve_seconds_ = 0.0, goal_distance_rms_m_ = 0.0;
};

}  // namespace

void registerAssignmentController(PartRegistry& registry) {
  ControllerRegistration r;
  r.name = "assignment";
  r.description =
      "optimal-transport assignment: goals drawn from p*, robots assigned by the exact minimum of the squared "
      "distances (LEMON), then straight to them";
  r.traits.knowledge = RobotKnowledge::AllPositions;
  r.reads<GoalDrivingParams>();
  r.params<AssignmentParams>()
      .number("assignment-period", "s", "time between re-assignments from the current positions (at least dt)",
              &AssignmentParams::period_s, Range::positive())
      .option("assignment-goals", "goal points from p*: stratified (each cell floor or ceil of its share) or independent",
              &AssignmentParams::sampling, "sampling",
              {{"stratified", control::GoalSampling::Stratified}, {"independent", control::GoalSampling::Independent}});
  r.validate = [](const SectionCheck& check) {
    const AssignmentParams& p = check.params<AssignmentParams>();
    if (p.period_s < check.model.dt_s * (1.0 - 1e-12))
      throw InputError("assignment-period = " + formatDouble(p.period_s) + " s: below the control period dt = " +
                       formatDouble(check.model.dt_s) + " s");
    checkGoalDriving(check);
    if (check.model.robots > kMaxAssignedRobots)
      throw InputError("controller assignment: robots = " + std::to_string(check.model.robots) +
                       " is above the exact solver's limit of " + std::to_string(kMaxAssignedRobots) + " robots");
    if (check.model.robots > kSlowAssignmentRobots)
      check.warnings.push_back("controller assignment: an exact assignment of " + std::to_string(check.model.robots) +
                               " robots takes seconds to minutes per assignment-period (docs/baselines.md)");
  };
  r.build = [](const PartBuildContext& context) {
    return std::make_unique<AssignmentController>(context.model, context.params<AssignmentParams>(),
                                                  context.params<GoalDrivingParams>().approach_time_s,
                                                  context.streamSeed(kAssignmentStream));
  };
  registry.add(std::move(r));
}

}  // namespace swarm::scenario
