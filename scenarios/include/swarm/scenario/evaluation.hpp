// Metrics that do not depend on the run's own estimator or controller, computed from the positions
// actually reported, at sample times only (never in the control period), by the recorder:
//
//   sw2_m                  sliced 2-Wasserstein distance between the robots and p* (control/sliced_wasserstein.hpp)
//   region_robot_fraction  fraction of robots inside p*'s top-mass level set (control/target_region.hpp)
//   region_target_mass     the p* mass that level set holds
//   l2_error_reference     ||p_hat_ref - p*||_L2 with p_hat_ref the reflected KDE of every robot at the
//                          fixed reference bandwidth: the same yardstick for every controller and estimator
//   hellinger, total_variation   between the robots' bin histogram and p*'s bin masses
//                          (control/bins.hpp): no density estimate, so a law without one is judged alike
//   contacts, max_overlap  overlapping pairs and the deepest overlap by position (OverlapCounter below),
//                          in place of Box2D's contact list of the step before, which misses pairs that met
//                          during the last step; Box2D's own figures stay as engine_contacts, engine_max_overlap
//
// The physics never sees any of it: a run with and without these metrics is bitwise the same.
#pragma once

#include <swarm/control/bins.hpp>
#include <swarm/control/kde.hpp>
#include <swarm/control/sliced_wasserstein.hpp>
#include <swarm/control/target_region.hpp>
#include <swarm/common/cell_list.hpp>
#include <swarm/engine/world.hpp>
#include <swarm/engine/world_description.hpp>

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace swarm::scenario {

struct SimulationModel;
struct SimulationState;
class Simulation;
class JsonObject;
class PartRegistry;

// The metric whose settling time summary.json reports.
enum class SettlingMetric { Hellinger, TotalVariation, L2Error, L2Reference, SlicedW2 };
// Its metrics.csv column.
const char* settlingMetricName(SettlingMetric metric);

// evaluation: the section of these metrics.
struct EvaluationParams {
  bool enabled = true;                 // off: metrics.csv without them, contacts from the engine's list (to measure their cost)
  double reference_bandwidth_m = 0.0;  // the fixed KDE bandwidth of l2_error_reference; 0 = 0.045 m * sqrt(W H / 1 m^2)
  int sliced_directions = 16;          // K of the sliced Wasserstein distance
  double region_mass_fraction = 0.5;   // the target's top-mass level set holds at least this much of p*
  int metric_bins_x = 0, metric_bins_y = 0;  // bins of hellinger and total_variation; 0 = auto (the largest divisor of the grid <= 8)
  SettlingMetric settling_metric = SettlingMetric::Hellinger;
  double settling_epsilon = 0.2;       // the settling time: the first sample from which the metric stays <= this
};

// Contacts by position: pairs of discs closer than the sum of their radii (robot-robot), and discs
// reaching into a wall or an obstacle (robot-static), as Box2D counts fixture pairs.
struct OverlapStats {
  int contacts = 0;            // overlapping robot-robot pairs + robot-wall + robot-obstacle overlaps
  int robot_pairs = 0;         // of which robot-robot
  double max_overlap_m = 0.0;  // deepest overlap (r_i + r_j - d, or r - distance to the wall / obstacle)
};

// O(N) per call with a cell list (cells >= the largest diameter); nothing allocates after construction.
class OverlapCounter {
 public:
  OverlapCounter(const engine::WorldDescription& world, int max_robots);
  OverlapStats measure(const PointArray& positions_m);

 private:
  engine::Arena arena_;
  std::vector<engine::Obstacle> obstacles_;
  std::vector<double> radii_m_;
  double max_radius_m_ = 0.0;
  CellList cells_;
  // Obstacles by coarse cell (those whose box, grown by the largest radius, meets the cell).
  int obstacle_nx_ = 1, obstacle_ny_ = 1;
  double obstacle_cell_m_ = 1.0;
  std::vector<int> obstacle_start_, obstacle_index_;
};

// Every overlap by brute force, O(N^2 + N obstacles): the reference of the tests.
OverlapStats measureOverlapsBruteForce(const engine::WorldDescription& world, const PointArray& positions_m);

class EvaluationMetrics {
 public:
  // Overlaps are counted where the plant's robots have a size (points never collide).
  // run_kde: the run's central KDE (DensityEstimator::centralKde()), or null. Its bins, where its
  // last estimate binned every robot on a lattice the reference's own is a coarsening of, give the
  // reference estimate without another pass over the robots (the same estimate up to rounding).
  // sample() must then be given the state that estimate was made from (the recorder's case).
  // p_hat_is_run_kde: the run's p_hat is run_kde's estimate (a central estimator), so at the
  // reference's bandwidth and method it is the reference estimate itself.
  EvaluationMetrics(const SimulationModel& model, const EvaluationParams& params,
                    const control::KernelDensityEstimator* run_kde = nullptr, bool p_hat_is_run_kde = false);
  ~EvaluationMetrics();
  // The metrics of a simulation's run, reusing its estimator's KDE where it has one.
  static std::unique_ptr<EvaluationMetrics> of(const Simulation& simulation, const EvaluationParams& params);

  // Appended to metrics.csv after every other column, in this order.
  static std::vector<std::string> columns();
  static constexpr std::size_t kColumnCount = 8;  // columns().size(), without building the list
  // Computes every metric of the state now; values[i] for columns()[i]. Allocates nothing.
  void sample(const SimulationState& state, const engine::ContactStats& engine_contacts, double* values);
  // Position-based contacts of the last sample (the common contacts and max_overlap columns).
  const OverlapStats& overlaps() const { return overlaps_; }
  // summary.json's "evaluation" object: the method, its settings, first and last values, the cost.
  void writeSummary(JsonObject& summary) const;
  double seconds() const { return seconds_; }  // wall time spent in sample()
  double referenceBandwidth_m() const { return reference_bandwidth_m_; }
  const control::BinGrid& metricBins() const { return bins_; }
  // The first sample time from which the settling metric stays <= epsilon to the end (empty: never).
  std::optional<double> settlingTime_s() const { return settled_since_s_; }

 private:
  const SimulationModel& model_;
  double reference_bandwidth_m_;
  const control::KernelDensityEstimator* run_kde_;
  bool reuse_estimate_;  // the run's estimator is this very KDE: its p_hat is the reference estimate
  control::SlicedWasserstein sliced_;
  control::TargetRegion region_;
  std::unique_ptr<control::KernelDensityEstimator> reference_kde_;
  std::optional<OverlapCounter> overlap_counter_;
  GridField reference_estimate_, last_target_;
  control::BinGrid bins_;
  Eigen::VectorXd histogram_, target_masses_;
  EvaluationParams params_;
  std::optional<double> settled_since_s_;  // the first sample of the last run of samples <= epsilon
  OverlapStats overlaps_;
  double max_overlap_run_m_ = 0.0;
  int samples_ = 0;
  int reference_from_run_bins_ = 0;  // samples whose reference estimate came from the run's bins
  double first_sw2_ = 0.0, last_sw2_ = 0.0, last_region_fraction_ = 0.0, last_l2_reference_ = 0.0;
  double first_hellinger_ = 0.0, last_hellinger_ = 0.0, last_total_variation_ = 0.0;
  double first_l2_reference_ = 0.0;
  double seconds_ = 0.0;
};

// The reference bandwidth: reference-bandwidth, or when 0 the paper's 0.045 m scaled with the arena's
// side, 0.045 m * sqrt(W H / 1 m^2).
double referenceBandwidth_m(const EvaluationParams& params, const engine::Arena& arena);
// The bins of the histogram metrics on a grid: metric-bins, or when auto the largest divisor of each
// side's cells up to 8 (8 x 8 on the paper's 64 x 64: about 16 robots a bin at N = 1024, where the
// 1/sqrt(N) floor of the Hellinger distance is sqrt(63 / 8192) = 0.09).
std::pair<int, int> metricBins(const EvaluationParams& params, const control::Grid& grid);

}  // namespace swarm::scenario
