#include <swarm/scenario/evaluation.hpp>

#include <swarm/scenario/bin_counts.hpp>
#include <swarm/common/format.hpp>
#include <swarm/common/text.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/parts/density_kernel.hpp>
#include <swarm/scenario/registry.hpp>
#include <swarm/scenario/simulation.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>

namespace swarm::scenario {
namespace {

constexpr double kPaperBandwidth_m = 0.045;  // the paper's h on its 1 m x 1 m arena

// How deep a disc of radius r at p reaches into the walls of the arena: one overlap per wall.
template <class Visit>
void forEachWallOverlap(const engine::Arena& arena, double x, double y, double r, Visit&& visit) {
  const double depths[4] = {r - x, r - (arena.width_m - x), r - y, r - (arena.height_m - y)};
  for (const double depth : depths)
    if (depth > 0.0) visit(depth);
}

// Axis-aligned bounds of an obstacle (m).
void obstacleBounds(const engine::Obstacle& obstacle, double& x0, double& y0, double& x1, double& y1) {
  if (const auto* circle = std::get_if<engine::CircleObstacle>(&obstacle)) {
    x0 = circle->center_m.x() - circle->radius_m;
    x1 = circle->center_m.x() + circle->radius_m;
    y0 = circle->center_m.y() - circle->radius_m;
    y1 = circle->center_m.y() + circle->radius_m;
    return;
  }
  if (const auto* box = std::get_if<engine::BoxObstacle>(&obstacle)) {
    const double c = std::cos(box->angle_rad), s = std::sin(box->angle_rad);
    const double hx = std::abs(c) * box->half_extents_m.x() + std::abs(s) * box->half_extents_m.y();
    const double hy = std::abs(s) * box->half_extents_m.x() + std::abs(c) * box->half_extents_m.y();
    x0 = box->center_m.x() - hx;
    x1 = box->center_m.x() + hx;
    y0 = box->center_m.y() - hy;
    y1 = box->center_m.y() + hy;
    return;
  }
  const auto& vertices = std::get<engine::PolygonObstacle>(obstacle).vertices_m;
  x0 = y0 = std::numeric_limits<double>::infinity();
  x1 = y1 = -std::numeric_limits<double>::infinity();
  for (const Vec2& v : vertices) {
    x0 = std::min(x0, v.x());
    x1 = std::max(x1, v.x());
    y0 = std::min(y0, v.y());
    y1 = std::max(y1, v.y());
  }
}

void addOverlap(OverlapStats& stats, double depth_m) {
  ++stats.contacts;
  stats.max_overlap_m = std::max(stats.max_overlap_m, depth_m);
}

}  // namespace

// --- overlaps by position -------------------------------------------------------------------------

OverlapCounter::OverlapCounter(const engine::WorldDescription& world, int max_robots)
    : arena_(world.arena),
      obstacles_(world.obstacles),
      cells_(world.arena.width_m, world.arena.height_m, [&] {
        double r = 0.0;
        for (const auto& robot : world.robots) r = std::max(r, robot.radius_m);
        return 2.0 * r;  // a query reaches r_i + r_max <= 2 r_max
      }(), max_robots) {
  radii_m_.reserve(world.robots.size());
  for (const auto& robot : world.robots) {
    radii_m_.push_back(robot.radius_m);
    max_radius_m_ = std::max(max_radius_m_, robot.radius_m);
  }
  // Obstacles bucketed on a coarse grid, each in every cell its bounds (grown by the largest radius)
  // meet: a robot tests only the obstacles of its own cell, whatever their number (an image mask
  // gives thousands of boxes).
  if (obstacles_.empty()) return;
  obstacle_cell_m_ = std::max({2.0 * max_radius_m_, arena_.width_m / 64.0, arena_.height_m / 64.0});
  obstacle_nx_ = std::max(1, static_cast<int>(std::ceil(arena_.width_m / obstacle_cell_m_)));
  obstacle_ny_ = std::max(1, static_cast<int>(std::ceil(arena_.height_m / obstacle_cell_m_)));
  std::vector<std::vector<int>> buckets(static_cast<std::size_t>(obstacle_nx_) * obstacle_ny_);
  for (std::size_t k = 0; k < obstacles_.size(); ++k) {
    double x0, y0, x1, y1;
    obstacleBounds(obstacles_[k], x0, y0, x1, y1);
    const auto cell = [&](double v, int cells) {
      return std::clamp(static_cast<int>(std::floor(v / obstacle_cell_m_)), 0, cells - 1);
    };
    for (int gy = cell(y0 - max_radius_m_, obstacle_ny_); gy <= cell(y1 + max_radius_m_, obstacle_ny_); ++gy)
      for (int gx = cell(x0 - max_radius_m_, obstacle_nx_); gx <= cell(x1 + max_radius_m_, obstacle_nx_); ++gx)
        buckets[static_cast<std::size_t>(gy) * obstacle_nx_ + gx].push_back(static_cast<int>(k));
  }
  obstacle_start_.push_back(0);
  for (const auto& bucket : buckets) {
    obstacle_index_.insert(obstacle_index_.end(), bucket.begin(), bucket.end());
    obstacle_start_.push_back(static_cast<int>(obstacle_index_.size()));
  }
}

OverlapStats OverlapCounter::measure(const PointArray& positions_m) {
  const int n = static_cast<int>(positions_m.rows());
  if (n != static_cast<int>(radii_m_.size()))
    throw ContractError("OverlapCounter::measure: " + std::to_string(n) + " positions for " +
                        std::to_string(radii_m_.size()) + " robots");
  OverlapStats stats;
  cells_.build(positions_m);
  for (int i = 0; i < n; ++i) {
    const double x = positions_m(i, 0), y = positions_m(i, 1), r = radii_m_[static_cast<std::size_t>(i)];
    // Each pair once: from its lower index.
    cells_.forEachWithin(x, y, r + max_radius_m_, i, [&](int j, double, double, double d2) {
      if (j < i) return;
      const double reach = r + radii_m_[static_cast<std::size_t>(j)];
      if (d2 >= reach * reach) return;
      ++stats.robot_pairs;
      addOverlap(stats, reach - std::sqrt(d2));
    });
    forEachWallOverlap(arena_, x, y, r, [&](double depth) { addOverlap(stats, depth); });
    if (obstacles_.empty()) continue;
    const int gx = std::clamp(static_cast<int>(std::floor(x / obstacle_cell_m_)), 0, obstacle_nx_ - 1);
    const int gy = std::clamp(static_cast<int>(std::floor(y / obstacle_cell_m_)), 0, obstacle_ny_ - 1);
    const int cell = gy * obstacle_nx_ + gx;
    for (int s = obstacle_start_[static_cast<std::size_t>(cell)]; s < obstacle_start_[static_cast<std::size_t>(cell) + 1]; ++s) {
      const double depth = r - engine::signedDistanceToObstacle(obstacles_[static_cast<std::size_t>(obstacle_index_[static_cast<std::size_t>(s)])], Vec2(x, y));
      if (depth > 0.0) addOverlap(stats, depth);
    }
  }
  return stats;
}

OverlapStats measureOverlapsBruteForce(const engine::WorldDescription& world, const PointArray& positions_m) {
  OverlapStats stats;
  const Eigen::Index n = positions_m.rows();
  for (Eigen::Index i = 0; i < n; ++i) {
    const double ri = world.robots[static_cast<std::size_t>(i)].radius_m;
    for (Eigen::Index j = i + 1; j < n; ++j) {
      const double reach = ri + world.robots[static_cast<std::size_t>(j)].radius_m;
      const double d = (positions_m.row(i) - positions_m.row(j)).norm();
      if (d < reach) {
        ++stats.robot_pairs;
        addOverlap(stats, reach - d);
      }
    }
    forEachWallOverlap(world.arena, positions_m(i, 0), positions_m(i, 1), ri, [&](double depth) { addOverlap(stats, depth); });
    for (const auto& obstacle : world.obstacles) {
      const double depth = ri - engine::signedDistanceToObstacle(obstacle, positions_m.row(i).transpose());
      if (depth > 0.0) addOverlap(stats, depth);
    }
  }
  return stats;
}

// --- the metrics -----------------------------------------------------------------------------------

double referenceBandwidth_m(const EvaluationParams& params, const engine::Arena& arena) {
  if (params.reference_bandwidth_m > 0.0) return params.reference_bandwidth_m;
  return kPaperBandwidth_m * std::sqrt(arena.width_m * arena.height_m);
}

const char* settlingMetricName(SettlingMetric metric) {
  switch (metric) {
    case SettlingMetric::Hellinger: return "hellinger";
    case SettlingMetric::TotalVariation: return "total_variation";
    case SettlingMetric::L2Error: return "l2_error";
    case SettlingMetric::L2Reference: return "l2_error_reference";
    case SettlingMetric::SlicedW2: return "sw2_m";
  }
  throw ContractError("settlingMetricName: unknown metric");
}

std::pair<int, int> metricBins(const EvaluationParams& params, const control::Grid& grid) {
  return resolveBinCounts(params.metric_bins_x, params.metric_bins_y, grid);
}

EvaluationMetrics::EvaluationMetrics(const SimulationModel& model, const EvaluationParams& params,
                                     const control::KernelDensityEstimator* run_kde, bool p_hat_is_run_kde)
    : model_(model),
      reference_bandwidth_m_(::swarm::scenario::referenceBandwidth_m(params, model.arena)),
      run_kde_(run_kde),
      sliced_(model.grid, model.robots, control::SlicedWassersteinOptions{params.sliced_directions, 4}),
      region_(model.grid, params.region_mass_fraction, model.robots),
      bins_(model.grid, ::swarm::scenario::metricBins(params, model.grid).first,
            ::swarm::scenario::metricBins(params, model.grid).second,
            model.obstacle_mask),
      params_(params) {
  // The run's own estimate is exactly the reference one (the central KDE at this bandwidth, by the
  // same method): its p_hat is reused whenever every robot is counted.
  reuse_estimate_ = p_hat_is_run_kde && run_kde != nullptr && run_kde->bandwidth() == reference_bandwidth_m_ &&
                    run_kde->options().method == control::KdeMethod::Auto;
  // Bins no finer than h / 8 (where binning is chosen, at large N): a wide reference kernel on a coarse grid bins into few, cache-resident nodes (1M robots: the
  // reference estimate was most of the metrics' cost with 4 nodes per cell).
  const double cell_m = std::min(model.grid.dx(), model.grid.dy());
  const int refinement = std::clamp(static_cast<int>(std::ceil(8.0 * cell_m / reference_bandwidth_m_)), 1, 4);
  reference_kde_ = std::make_unique<control::KernelDensityEstimator>(
      model.grid, reference_bandwidth_m_, model.robots, control::KdeOptions{control::KdeMethod::Auto, refinement});
  reference_estimate_ = model.grid.zeros();
  last_target_ = model.grid.zeros();
  last_target_.setConstant(-1.0);  // no target yet: the first sample sets it
  if (model.plant_traits.bodies) overlap_counter_.emplace(model.world, model.robots);
  histogram_ = Eigen::VectorXd::Zero(bins_.binCount());
  target_masses_ = Eigen::VectorXd::Zero(bins_.binCount());
}

EvaluationMetrics::~EvaluationMetrics() = default;

std::unique_ptr<EvaluationMetrics> EvaluationMetrics::of(const Simulation& simulation, const EvaluationParams& params) {
  // A central estimator's p_hat is its KDE's estimate; a distributed one's is kept for evaluation only.
  const bool central = !simulation.estimatorTraits().central_for_evaluation_only;
  return std::make_unique<EvaluationMetrics>(simulation.model(), params, simulation.estimator().centralKde(), central);
}

void registerEvaluationSection(PartRegistry& registry) {
  SectionRegistration section;
  section.heading = "evaluation (metrics.csv and summary.json, independent of the estimator)";
  section.params<EvaluationParams>()
      .flag("evaluation-metrics",
            "compute sw2_m, region_*, l2_error_reference and the contacts by position at every sample "
            "(false: leave them out, contacts from the engine's list)",
            &EvaluationParams::enabled)
      .number("reference-bandwidth", "m",
              "KDE bandwidth of l2_error_reference, the same for every controller; 0 = 0.045 m x sqrt(arena area / 1 m^2)",
              &EvaluationParams::reference_bandwidth_m, Range::nonNegative())
      .integer("sliced-directions", "", "directions of the sliced Wasserstein distance sw2_m",
               &EvaluationParams::sliced_directions, 2, 180)
      .number("region-mass", "",
              "the target region of region_robot_fraction: p*'s highest-density level set holding this much of its mass",
              &EvaluationParams::region_mass_fraction, Range{0, 1, true, false, false})
      .add(binCountsParameter<EvaluationParams>(
          "metric-bins", "bins of the hellinger and total_variation columns (the robots' histogram against p*'s bin masses)",
          &EvaluationParams::metric_bins_x, &EvaluationParams::metric_bins_y))
      .option("settling-metric", "the metric of the settling time in summary.json", &EvaluationParams::settling_metric,
              "metric",
              {{"hellinger", SettlingMetric::Hellinger},
               {"total-variation", SettlingMetric::TotalVariation},
               {"l2-error", SettlingMetric::L2Error},
               {"l2-error-reference", SettlingMetric::L2Reference},
               {"sw2", SettlingMetric::SlicedW2}})
      .number("settling-epsilon", "",
              "the settling time is the first sample time from which the settling metric stays at or below this "
              "(the metric's own unit: 1/m for the L2 errors, m for sw2)",
              &EvaluationParams::settling_epsilon, Range::positive());
  // The bins must divide the grid (their masses are whole cells): refused before the run.
  section.validate = [](const SectionCheck& check) {
    const EvaluationParams& e = check.params<EvaluationParams>();
    if (!e.enabled) return;
    checkBinCountsDivide("metric-bins", e.metric_bins_x, e.metric_bins_y, check.model.grid);
    // What these metrics derive from the model is checked with it: the reference kernel's bandwidth
    // and the sliced distance's projections.
    const EvaluationParams& params = e;
    const ModelSpec& m = check.model;
    const std::string off = "; or evaluation-metrics = false";
    try {
      checkBandwidth(referenceBandwidth_m(params, m.arena),
                     params.reference_bandwidth_m > 0.0 ? "reference-bandwidth"
                                                        : "reference-bandwidth (0: 0.045 m x sqrt(arena area / 1 m^2))",
                     m, nullptr);
      control::SlicedWasserstein::checkSizes(
          m.grid, m.robots, control::SlicedWassersteinOptions{params.sliced_directions, 4},
          "arena-width = " + formatNumber(m.arena.width_m) + " m, arena-height = " + formatNumber(m.arena.height_m) +
              " m, grid = " + std::to_string(m.grid.nx) + "x" + std::to_string(m.grid.ny) + ", sliced-directions = " +
              std::to_string(params.sliced_directions) + ": cells of very unequal sides; use a grid with cells closer to square");
    } catch (const InputError& error) {
      throw InputError(error.what() + off);
    }
  };
  registry.add(std::move(section));
}

std::vector<std::string> EvaluationMetrics::columns() {
  std::vector<std::string> columns{"sw2_m", "region_robot_fraction", "region_target_mass", "l2_error_reference",
                                   "engine_contacts", "engine_max_overlap", "hellinger", "total_variation"};
  if (columns.size() != kColumnCount) throw ContractError("EvaluationMetrics::kColumnCount is out of date");
  return columns;
}

void EvaluationMetrics::sample(const SimulationState& s, const engine::ContactStats& engine_contacts, double* values) {
  const auto start = std::chrono::steady_clock::now();
  // The target changes only at relay switches (or every period for a moving blob): its projections
  // and level set are recomputed only then.
  if (std::memcmp(last_target_.data(), s.p_star.data(), sizeof(double) * static_cast<std::size_t>(s.p_star.size())) != 0) {
    last_target_ = s.p_star;
    sliced_.setTarget(s.p_star);
    region_.setTarget(s.p_star);
    control::binMasses(bins_, s.p_star, target_masses_);
  }
  // The robots that count (failed ones in vanish mode are gone from the swarm's density too).
  const Eigen::Index counted =
      control::binHistogram(bins_, s.positions_m, histogram_, s.all_counted ? nullptr : &s.counted);
  const double hellinger = counted > 0 ? control::hellingerDistance(histogram_, target_masses_) : 1.0;
  const double total_variation = counted > 0 ? control::totalVariationDistance(histogram_, target_masses_) : 1.0;
  const double sw2 = sliced_.distance(s.positions_m);
  // Counted in sub-cells for the sliced distance, the robots need no second pass for the region.
  const bool nested = (sliced_.subcellsPerCell() & (sliced_.subcellsPerCell() - 1)) == 0;
  const double region_fraction =
      sliced_.lastMethod() == control::SlicedMethod::Cells && nested
          ? region_.fractionOfSubcellCounts(sliced_.subcellCounts(), sliced_.subcellsPerCell(), s.positions_m.rows())
          : region_.pointFraction(s.positions_m);
  double l2_reference = s.l2_error;
  if (!(reuse_estimate_ && s.all_counted)) {
    if (s.all_counted && run_kde_ != nullptr && run_kde_->lastCounted() == s.positions_m.rows() &&
        reference_kde_->canEstimateFromBinsOf(*run_kde_)) {
      reference_kde_->estimateFromBinsOf(*run_kde_, reference_estimate_);
      ++reference_from_run_bins_;
    } else {
      reference_kde_->estimate(s.positions_m, reference_estimate_);
    }
    l2_reference = control::l2Distance(model_.grid, reference_estimate_, s.p_star);
  }
  overlaps_ = overlap_counter_ ? overlap_counter_->measure(s.positions_m) : OverlapStats{};
  max_overlap_run_m_ = std::max(max_overlap_run_m_, overlaps_.max_overlap_m);
  values[0] = sw2;
  values[1] = region_fraction;
  values[2] = region_.targetMass();
  values[3] = l2_reference;
  values[4] = engine_contacts.touching_pairs;
  values[5] = engine_contacts.max_penetration_m;
  values[6] = hellinger;
  values[7] = total_variation;
  const double settling[] = {hellinger, total_variation, s.l2_error, l2_reference, sw2};
  if (!(settling[static_cast<int>(params_.settling_metric)] <= params_.settling_epsilon))
    settled_since_s_.reset();
  else if (!settled_since_s_)
    settled_since_s_ = s.time_s;
  last_hellinger_ = hellinger;
  last_total_variation_ = total_variation;
  if (samples_ == 0) first_sw2_ = sw2, first_l2_reference_ = l2_reference, first_hellinger_ = hellinger;
  last_sw2_ = sw2;
  last_region_fraction_ = region_fraction;
  last_l2_reference_ = l2_reference;
  ++samples_;
  seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void EvaluationMetrics::writeSummary(JsonObject& summary) const {
  JsonObject e;
  e.add("sw2_initial_m", first_sw2_)
      .add("sw2_final_m", last_sw2_)
      .add("sliced_directions", sliced_.directions())
      .add("sliced_bin_width_m", sliced_.binWidth())
      .add("sliced_method", sliced_.lastMethod() == control::SlicedMethod::Cells ? "cells" : "points")
      .add("sliced_cells_bound_m", sliced_.cellsBound_m())
      .add("region_mass_fraction", region_.massFraction())
      .add("region_target_mass_final", region_.targetMass())
      .add("region_area_fraction_final", region_.areaFraction())
      .add("region_robot_fraction_final", last_region_fraction_)
      .add("reference_bandwidth_m", reference_bandwidth_m_)
      .add("l2_error_reference_initial", first_l2_reference_)
      .add("l2_error_reference_final", last_l2_reference_)
      .add("hellinger_initial", first_hellinger_)
      .add("hellinger_final", last_hellinger_)
      .add("total_variation_final", last_total_variation_)
      .add("metric_bins", std::to_string(bins_.binsX()) + "x" + std::to_string(bins_.binsY()))
      .add("settling_metric", settlingMetricName(params_.settling_metric))
      .add("settling_epsilon", params_.settling_epsilon)
      .addRaw("settling_time_s", settlingTime_s() ? jsonNumber(*settlingTime_s()) : "null")
      .add("reference_estimate_reused", reuse_estimate_)
      .add("reference_from_run_bins_samples", reference_from_run_bins_)
      .add("contacts_final", overlaps_.contacts)
      .add("robot_pairs_overlapping_final", overlaps_.robot_pairs)
      .add("max_overlap_final_m", overlaps_.max_overlap_m)
      .add("max_overlap_run_m", max_overlap_run_m_)
      .add("samples", samples_)
      .add("seconds", seconds_);
  summary.add("evaluation", e);
}

}  // namespace swarm::scenario
