// The closed loop, stage by stage, at N = 1k, 10k, 100k, 1M, and the whole loop against Box2D's own
// stepping time measured in the same run (docs/performance.md). Run: scripts/bench.
//
// Scenario per N: the paper's transport (two-blobs target, uniform start) scaled as the `large`
// scenario scales it: area fraction kept (side = sqrt(N / 1024) m), alpha ~ side^2, Silverman
// bandwidth h = 0.045 side (N / 1024)^(-1/6), grid 64x64 up to 10k robots and 128x128 beyond.
// The loop below is Simulation::advance (scenarios/simulation.cpp) call for call, so that
// World::box2dStepSeconds() of the same World is available for the ratio.
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <swarm/common/parallel.hpp>
#include <swarm/common/rng.hpp>
#include <swarm/control/feedback_field.hpp>
#include <swarm/control/comm_graph.hpp>
#include <swarm/control/cosine_basis.hpp>
#include <swarm/control/grid.hpp>
#include <swarm/control/kde.hpp>
#include <swarm/control/pd_tracker.hpp>
#include <swarm/control/target.hpp>
#include <swarm/engine/placement.hpp>
#include <swarm/engine/world.hpp>
#include "../scenarios/sections.hpp"
#include <swarm/scenario/config.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/simulation.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <memory>
#include <utility>
#include <vector>

namespace {

using namespace swarm;
using Clock = std::chrono::steady_clock;

struct Setup {
  int n;
  double side_m, h_m, alpha, smoothing_m;
  int grid;
  double dt_s = 0.02, sigma = 0.0005, kp = 20.0, radius_m = 0.005, mass_kg = 0.01;
  double max_speed = 0.5, max_accel = 50.0;
  int substeps = 4;
};

Setup setupFor(int n) {
  Setup s{};
  s.n = n;
  s.side_m = std::max(1.0, std::sqrt(n / 1024.0));
  s.h_m = n <= 1024 ? 0.045 : 0.045 * s.side_m * std::pow(n / 1024.0, -1.0 / 6.0);
  s.alpha = 0.03 * s.side_m * s.side_m;
  s.smoothing_m = 0.02 * s.side_m;
  s.grid = n <= 10000 ? 64 : 128;
  if (const char* sub = std::getenv("SWARM_BENCH_SUBSTEPS")) s.substeps = std::max(1, std::atoi(sub));
  return s;
}

control::Grid gridOf(const Setup& s) { return control::Grid{s.grid, s.grid, s.side_m, s.side_m}; }

PointArray uniformPoints(const Setup& s, std::uint64_t seed) {
  Rng rng(seed);
  PointArray p(s.n, 2);
  for (int i = 0; i < s.n; ++i) p.row(i) << rng.uniform(0.0, s.side_m), rng.uniform(0.0, s.side_m);
  return p;
}

// CPU time of every thread of the process (total work, whatever else the machine runs).
double processCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double maxRssMiB() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

// --- the control stages -------------------------------------------------------------------

void kdeBench(benchmark::State& state, control::KdeMethod method) {
  const Setup s = setupFor(static_cast<int>(state.range(0)));
  const PointArray p = uniformPoints(s, 1);
  control::KernelDensityEstimator kde(gridOf(s), s.h_m, s.n, control::KdeOptions{method, 4});
  GridField d;
  kde.estimate(p, d);
  for (auto _ : state) {
    kde.estimate(p, d);
    benchmark::DoNotOptimize(d.data());
  }
  state.counters["binned"] = kde.lastMethod() == control::KdeMethod::Binned;
  state.counters["threads"] = defaultThreadCount();
}
void BM_Kde_Auto(benchmark::State& st) { kdeBench(st, control::KdeMethod::Auto); }
void BM_Kde_Truncated(benchmark::State& st) { kdeBench(st, control::KdeMethod::Truncated); }
void BM_Kde_Binned(benchmark::State& st) { kdeBench(st, control::KdeMethod::Binned); }
BENCHMARK(BM_Kde_Auto)->Arg(1024)->Arg(10000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Kde_Truncated)->Arg(1024)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Kde_Binned)->Arg(1024)->Arg(10000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond)->UseRealTime();

struct Control {
  control::Grid grid;
  GridField p_star, p_hat, vx, vy;
  control::FieldScratch scratch;
  control::FeedbackParams params;
  explicit Control(const Setup& s) : grid(gridOf(s)) {
    const control::CellMask mask = control::CellMask::Zero(grid.ny, grid.nx);
    control::TargetOptions options;
    options.smoothing_m = s.smoothing_m;
    p_star = control::makeTargetDensity("two-blobs", grid, mask, options);
    params = control::FeedbackParams{s.alpha, s.sigma};
    control::KernelDensityEstimator kde(grid, s.h_m, s.n);
    kde.estimate(uniformPoints(s, 2), p_hat);
    vx = vy = scratch.grad_x = scratch.grad_y = grid.zeros();
    control::computeFeedbackField(grid, p_hat, p_star, params, vx, vy, scratch);
  }
};

void BM_Field(benchmark::State& state) {
  const Setup s = setupFor(static_cast<int>(state.range(0)));
  Control c(s);
  for (auto _ : state) {
    control::computeFeedbackField(c.grid, c.p_hat, c.p_star, c.params, c.vx, c.vy, c.scratch);
    benchmark::DoNotOptimize(c.vx.data());
  }
}
BENCHMARK(BM_Field)->Arg(1024)->Arg(100000)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_Sampling(benchmark::State& state) {
  const Setup s = setupFor(static_cast<int>(state.range(0)));
  Control c(s);
  const PointArray p = uniformPoints(s, 3);
  PointArray targets(s.n, 2);
  for (auto _ : state) {
    benchmark::DoNotOptimize(control::sampleVelocityTargets(c.grid, c.vx, c.vy, p, s.max_speed, targets));
  }
}
BENCHMARK(BM_Sampling)->Arg(1024)->Arg(10000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Tracker(benchmark::State& state) {  // one substep's PD forces
  const Setup s = setupFor(static_cast<int>(state.range(0)));
  const ScalarArray mass = ScalarArray::Constant(s.n, s.mass_kg);
  const ScalarArray fmax = ScalarArray::Constant(s.n, s.mass_kg * s.max_accel);
  const PointArray vref = uniformPoints(s, 4) * 0.01, v = uniformPoints(s, 5) * 0.01;
  control::PdTrackerState tracker;
  tracker.reset(s.n);
  PointArray forces(s.n, 2);
  for (auto _ : state) {
    control::computeTrackerForces(control::PdGains{s.kp, 0.0}, mass, fmax, vref, v, s.dt_s / s.substeps, tracker, forces);
    benchmark::DoNotOptimize(forces.data());
  }
}
BENCHMARK(BM_Tracker)->Arg(1024)->Arg(10000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_PointWorldStep(benchmark::State& state) {  // ideal physics: drift + noise + walls
  const Setup s = setupFor(static_cast<int>(state.range(0)));
  engine::PointWorld world({s.side_m, s.side_m}, uniformPoints(s, 6), s.sigma, 7);
  const PointArray v = PointArray::Constant(s.n, 2, 0.01);
  for (auto _ : state) world.step(v, s.dt_s);
  state.counters["parallel"] = s.n >= engine::PointWorld::kParallelMinRobots;
}
BENCHMARK(BM_PointWorldStep)->Arg(1024)->Arg(10000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond)->UseRealTime();

// --- distributed estimation: the graph and one consensus round (paper setup, comm radius 0.1 m) --

// Robots in the two blobs of the paper's target (where a converged swarm sits: degree ~64 at 0.1 m).
PointArray blobPoints(int n, std::uint64_t seed) {
  Rng rng(seed);
  PointArray p(n, 2);
  for (int i = 0; i < n; ++i) {
    const double cx = i % 2 ? 0.3 : 0.7, cy = i % 2 ? 0.35 : 0.65;
    p.row(i) << std::clamp(cx + 0.09 * rng.normal(), 0.0, 1.0), std::clamp(cy + 0.09 * rng.normal(), 0.0, 1.0);
  }
  return p;
}

void BM_CommGraphBuild(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const PointArray p = blobPoints(n, 1);
  control::CommGraph graph(1.0, 1.0, 0.1, n, 256);
  for (auto _ : state) graph.build(p);
  state.counters["degree_mean"] = graph.stats().degree_mean;
}
BENCHMARK(BM_CommGraphBuild)->Arg(1024)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ConsensusRound(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const PointArray p = blobPoints(n, 1);
  control::CommGraph graph(1.0, 1.0, 0.1, n, 256);
  graph.build(p);
  const control::CosineBasis basis(1.0, 1.0, 0.045, 0.05);
  const int columns = (basis.size() + control::kConsensusColumnBlock - 1) / control::kConsensusColumnBlock * control::kConsensusColumnBlock;
  control::CoefficientMatrix a = control::CoefficientMatrix::Zero(n, columns);
  for (int i = 0; i < n; ++i) basis.kernelCoefficients(p(i, 0), p(i, 1), a.row(i).data());
  control::ConsensusScratch scratch;
  std::uint64_t round = 0;
  for (auto _ : state) {
    control::consensusRound(graph, control::ConsensusOptions{}, round++, a, scratch);
  }
  state.counters["degree_mean"] = graph.stats().degree_mean;
  state.counters["modes"] = basis.size();
}
BENCHMARK(BM_ConsensusRound)->Arg(1024)->Unit(benchmark::kMillisecond)->UseRealTime();

// --- physics: bare Box2D and the whole loop ---------------------------------------------------

engine::WorldDescription describe(const Setup& s) {
  engine::WorldDescription d;
  d.arena = engine::Arena{s.side_m, s.side_m};
  d.robots.assign(static_cast<std::size_t>(s.n), engine::RobotBody{s.radius_m, s.mass_kg, 0.3, 0.1});
  d.noise = engine::ActuatorNoise{s.sigma, s.kp};
  d.solver = engine::SolverSettings{8, 3};
  return d;
}

std::unique_ptr<engine::World> makeWorld(const Setup& s) {
  const engine::WorldDescription d = describe(s);
  Rng rng(8);
  const PointArray start = engine::sampleRobotPositions(d, [](const Vec2&) { return 1.0; }, rng);
  return std::make_unique<engine::World>(d, start, 9);
}

// The same bodies, radii, noise, substeps and iterations, driven by a trivial force law (a PD
// pull of every robot toward one fixed velocity, computed inline): what Box2D costs on its own.
void BM_Box2dBare(benchmark::State& state) {
  const Setup s = setupFor(static_cast<int>(state.range(0)));
  auto world = makeWorld(s);
  const double h = s.dt_s / s.substeps;
  PointArray forces(s.n, 2);
  const auto period = [&] {
    for (int sub = 0; sub < s.substeps; ++sub) {
      const PointArray& v = world->velocities();
      for (int i = 0; i < s.n; ++i) {
        forces(i, 0) = s.mass_kg * s.kp * (0.02 - v(i, 0));
        forces(i, 1) = s.mass_kg * s.kp * (0.01 - v(i, 1));
      }
      world->step(forces, h, 1);
    }
  };
  for (int k = 0; k < 5; ++k) period();
  const double b0 = world->box2dStepSeconds();
  const auto t0 = Clock::now();
  for (auto _ : state) period();
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  const double box2d = world->box2dStepSeconds() - b0;
  state.counters["box2d_ms_per_step"] = 1e3 * box2d / (state.iterations() * s.substeps);
  state.counters["wall/box2d"] = wall / box2d;
  state.counters["rtf"] = state.iterations() * s.dt_s / wall;
}
BENCHMARK(BM_Box2dBare)->Arg(1024)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(1.0);

// One control period exactly as Simulation::advance runs it (box2d mode), with per-stage timers.
void BM_LoopBox2d(benchmark::State& state) {
  const Setup s = setupFor(static_cast<int>(state.range(0)));
  auto world = makeWorld(s);
  Control c(s);
  control::KernelDensityEstimator kde(c.grid, s.h_m, s.n);
  const ScalarArray mass = ScalarArray::Constant(s.n, s.mass_kg);
  const ScalarArray fmax = ScalarArray::Constant(s.n, s.mass_kg * s.max_accel);
  const control::PdGains gains{s.kp, 0.0};
  const double h = s.dt_s / s.substeps;
  const double vmax = std::min(s.max_speed, 0.5 * world->maxSafeSpeed(h));
  PointArray positions = world->positions(), velocities = world->velocities();
  PointArray targets = PointArray::Zero(s.n, 2), forces = PointArray::Zero(s.n, 2);
  control::PdTrackerState tracker;
  tracker.reset(s.n);
  double t_control = 0.0, t_tracker = 0.0, t_physics = 0.0;
  const auto control_update = [&] {
    const auto t = Clock::now();
    kde.estimate(positions, c.p_hat);
    benchmark::DoNotOptimize(control::l2Distance(c.grid, c.p_hat, c.p_star));
    benchmark::DoNotOptimize(control::integrate(c.grid, c.p_hat));
    control::computeFeedbackField(c.grid, c.p_hat, c.p_star, c.params, c.vx, c.vy, c.scratch);
    control::sampleVelocityTargets(c.grid, c.vx, c.vy, positions, vmax, targets);
    t_control += std::chrono::duration<double>(Clock::now() - t).count();
  };
  const auto period = [&] {
    for (int sub = 0; sub < s.substeps; ++sub) {
      auto t = Clock::now();
      control::computeTrackerForces(gains, mass, fmax, targets, world->velocities(), h, tracker, forces);
      auto t2 = Clock::now();
      t_tracker += std::chrono::duration<double>(t2 - t).count();
      world->step(forces, h, 1);
      t_physics += std::chrono::duration<double>(Clock::now() - t2).count();
    }
    positions = world->positions();
    velocities = world->velocities();
    benchmark::DoNotOptimize(world->contacts());
    control_update();
  };
  control_update();
  for (int k = 0; k < 5; ++k) period();
  t_control = t_tracker = t_physics = 0.0;
  const double b0 = world->box2dStepSeconds();
  const auto t0 = Clock::now();
  for (auto _ : state) period();
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  const double box2d = world->box2dStepSeconds() - b0;
  const double it = static_cast<double>(state.iterations());
  state.counters["box2d_ms_per_step"] = 1e3 * box2d / (it * s.substeps);
  state.counters["loop/box2d"] = wall / box2d;           // goal 1: <= 1.15
  state.counters["box2d_share"] = box2d / wall;
  state.counters["control_ms"] = 1e3 * t_control / it;   // KDE + l2 + mass + field + sampling
  state.counters["tracker_ms"] = 1e3 * t_tracker / it;
  state.counters["step_ms"] = 1e3 * t_physics / it;      // World::step incl. noise + copy-out
  state.counters["rtf"] = it * s.dt_s / wall;             // goals 2, 3
}
BENCHMARK(BM_LoopBox2d)->Arg(1024)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(1.0);

// The transport scenario of setup s, by parameter names only (any version of the loop reads them).
scenario::ScenarioConfig transportByName(const Setup& s) {
  scenario::ScenarioConfig c;
  const auto set = [&c](const char* key, double value) {
    char text[64];
    std::snprintf(text, sizeof text, "%.17g", value);
    scenario::setParameter(c, key, text, "bench");
  };
  set("robots", s.n);
  set("arena-width", s.side_m);
  set("arena-height", s.side_m);
  set("alpha", s.alpha);
  set("bandwidth", s.h_m);
  set("target-smoothing", s.smoothing_m);
  scenario::setParameter(c, "grid", std::to_string(s.grid), "bench");
  scenario::setParameter(c, "quiet", "true", "bench");
  return c;
}

// The real tick: Simulation::advance of the transport scenario (guards, behaviours and every part
// included), configured by parameter names only, so the same source measures any version of the
// loop. loop/box2d = the whole period's wall time over the time inside b2World::Step of the same run.
void BM_SimulationBox2d(benchmark::State& state) {
  const Setup s = setupFor(static_cast<int>(state.range(0)));
  scenario::Simulation simulation(transportByName(s));
  for (int k = 0; k < 5; ++k) simulation.advance();
  const double b0 = simulation.engineStepSeconds();
  const auto t0 = Clock::now();
  for (auto _ : state) simulation.advance();
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  const double box2d = simulation.engineStepSeconds() - b0;
  const double it = static_cast<double>(state.iterations());
  state.counters["loop/box2d"] = wall / box2d;
  state.counters["box2d_ms_per_step"] = 1e3 * box2d / (it * s.substeps);
  state.counters["rtf"] = it * s.dt_s / wall;
}
BENCHMARK(BM_SimulationBox2d)->Arg(1024)->Arg(10000)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

// The same tick with the Box2D plant in K strips (physics-regions = K; K = 1 is BM_SimulationBox2d's
// World path), args N, K and threads (0 = the default pool). box2d_ms_per_step: K = 1 the time in
// b2World::Step, K >= 2 the wall time of the parallel phase (every strip's exchange, noise, Step and
// copy-out). physics_ms: the plant's whole step per period (tracker included), the fair comparison.
// step_sum_ms / step_max_ms: the strips' own b2World::Step time per period, summed and the largest.
// CPU times (immune to other processes on the cores): process_cpu_ms, every thread's per period;
// cpu_sum_ms, the strips' substeps (step_cpu_sum_ms of it inside b2World::Step); critical_cpu_ms, the
// slowest strip's substeps, summed.
void BM_SimulationBox2dRegions(benchmark::State& state) {
  const Setup s = setupFor(static_cast<int>(state.range(0)));
  const int regions = static_cast<int>(state.range(1));
  const int threads = static_cast<int>(state.range(2));
  const int saved_threads = defaultThreadCount();
  if (threads > 0) setDefaultThreadCount(threads);
  scenario::ScenarioConfig c = transportByName(s);
  scenario::setParameter(c, "physics-regions", std::to_string(regions), "bench");
  {
    scenario::Simulation simulation(c);
    const std::vector<double> none;
    const scenario::RunHistory no_history{none, none};  // the plant's keys do not read it
    const auto figures = [&simulation, &no_history] {
      scenario::JsonObject summary;
      simulation.plant().writeSummary(summary, no_history);
      return *scenario::readJsonScalars(summary.str());
    };
    const auto number = [](const auto& scalars, const char* key) {
      return scenario::jsonNumber(scalars, key).value_or(0.0);
    };
    const int warm_up = s.n >= 100000 ? 20 : 5;
    for (int k = 0; k < warm_up; ++k) simulation.advance();
    const double b0 = simulation.engineStepSeconds();
    const double p0 = simulation.profile().physics + simulation.profile().tracker;
    const auto f0 = figures();
    const double cpu0 = processCpuSeconds();
    const auto t0 = Clock::now();
    for (auto _ : state) simulation.advance();
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
    state.counters["process_cpu_ms"] = 1e3 * (processCpuSeconds() - cpu0) / static_cast<double>(state.iterations());
    const auto f1 = figures();
    const double it = static_cast<double>(state.iterations());
    const double box2d = simulation.engineStepSeconds() - b0;
    state.counters["regions"] = number(f1, "physics_regions");
    state.counters["threads"] = defaultThreadCount();
    state.counters["box2d_ms_per_step"] = 1e3 * box2d / (it * s.substeps);
    state.counters["physics_ms"] = 1e3 * (simulation.profile().physics + simulation.profile().tracker - p0) / it;
    state.counters["loop/box2d"] = wall / box2d;
    state.counters["rtf"] = it * s.dt_s / wall;
    if (regions > 1) {
      state.counters["step_sum_ms"] = 1e3 * (number(f1, "region_step_sum_s") - number(f0, "region_step_sum_s")) / it;
      state.counters["step_max_ms"] = 1e3 * (number(f1, "region_step_max_s") - number(f0, "region_step_max_s")) / it;
      state.counters["exchange_sum_ms"] =
          1e3 * (number(f1, "region_exchange_sum_s") - number(f0, "region_exchange_sum_s")) / it;
      state.counters["cpu_sum_ms"] = 1e3 * (number(f1, "region_cpu_sum_s") - number(f0, "region_cpu_sum_s")) / it;
      state.counters["step_cpu_sum_ms"] =
          1e3 * (number(f1, "region_step_cpu_sum_s") - number(f0, "region_step_cpu_sum_s")) / it;
      state.counters["critical_cpu_ms"] = 1e3 * (number(f1, "critical_cpu_s") - number(f0, "critical_cpu_s")) / it;
      state.counters["ghosts"] = number(f1, "mean_ghosts");
      state.counters["migrations_per_period"] =
          (number(f1, "migrations") - number(f0, "migrations")) / it;
      state.counters["rebalances"] = number(f1, "rebalances");
    } else {
      state.counters["step_sum_ms"] = state.counters["step_max_ms"] = 1e3 * box2d / it;
    }
  }
  if (threads > 0) setDefaultThreadCount(saved_threads);
}
BENCHMARK(BM_SimulationBox2dRegions)
    ->Args({1024, 1, 0})->Args({1024, 2, 0})->Args({1024, 1, 1})->Args({1024, 2, 1})
    ->Args({10000, 1, 0})->Args({10000, 2, 0})->Args({10000, 1, 1})->Args({10000, 2, 1})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
// At 100,000 robots a period takes seconds: 20 warm-up periods (the transient of the uniform start,
// when robots first pile into each other, is the most expensive) and at least 3 measured.
BENCHMARK(BM_SimulationBox2dRegions)
    ->Args({100000, 1, 0})->Args({100000, 2, 0})->Args({100000, 1, 1})->Args({100000, 2, 1})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

// The fork-join of one parallel run over K trivial chunks on the default pool: what the strips pay
// once per substep besides their work (the scaling model of docs/performance.md).
void BM_PoolForkJoin(benchmark::State& state) {
  const int chunks = static_cast<int>(state.range(0));
  std::vector<double> sink(static_cast<std::size_t>(chunks), 0.0);
  for (auto _ : state) {
    defaultThreadPool().run(chunks, [&sink](int c) { sink[static_cast<std::size_t>(c)] += 1.0; });
    benchmark::DoNotOptimize(sink.data());
  }
  state.counters["threads"] = defaultThreadCount();
}
BENCHMARK(BM_PoolForkJoin)->Arg(2)->Arg(8)->Unit(benchmark::kMicrosecond)->UseRealTime();

// Bare Box2D on the loop's own trajectory: a first Simulation records every substep's forces (the
// stage hook after Stage::Tracker); a second, identical one is timed; then a bare engine::World
// built from the same description, start positions and noise seed replays the recorded forces, and
// is timed over the same periods. Same forces, same noise stream, same Box2D: the replay crowds
// into the same blobs, bit for bit (replay_exact = 1 checks the final positions), so
// loop/replay is the loop's cost over Box2D's on the same work, unlike BM_Box2dBare's uniform
// drift. Args: N, periods timed (after 5 untimed, as BM_SimulationBox2d).
void BM_SimulationVsReplayBox2d(benchmark::State& state) {
  const Setup s = setupFor(static_cast<int>(state.range(0)));
  const int warmup = 5, periods = static_cast<int>(state.range(1));
  scenario::ScenarioConfig c = transportByName(s);
  scenario::setParameter(c, "physics-regions", "1", "bench");  // a bare World replays it: one world
  std::vector<PointArray> forces;
  forces.reserve(static_cast<std::size_t>((warmup + periods) * c.params<scenario::TimeParams>().substeps));
  {
    scenario::Simulation recorded(c);
    recorded.setStageHookForTesting([&](scenario::Stage stage, scenario::SimulationState& st) {
      if (stage == scenario::Stage::Tracker) forces.push_back(st.forces_N);
    });
    for (int k = 0; k < warmup + periods; ++k) recorded.advance();
  }
  for (auto _ : state) {
    scenario::Simulation simulation(c);
    const PointArray start = simulation.state().positions_m;
    for (int k = 0; k < warmup; ++k) simulation.advance();
    const double loop_b0 = simulation.engineStepSeconds();
    auto t0 = Clock::now();
    for (int k = 0; k < periods; ++k) simulation.advance();
    const double loop_wall = std::chrono::duration<double>(Clock::now() - t0).count();
    const double loop_box2d = simulation.engineStepSeconds() - loop_b0;

    const double kp = std::stod(scenario::findParameter("kp")->format(c));
    const engine::WorldDescription d =
        scenario::box2dWorldDescription(simulation.model(), c.params<scenario::Box2dSolverParams>(), kp);
    engine::World world(d, start, simulation.model().seed ^ scenario::kActuatorNoiseStream);
    const double h = simulation.model().substep_s();
    std::size_t next = 0;
    for (int k = 0; k < warmup * c.params<scenario::TimeParams>().substeps; ++k) world.step(forces[next++], h, 1);
    const double replay_b0 = world.box2dStepSeconds();
    t0 = Clock::now();
    for (int k = 0; k < periods * c.params<scenario::TimeParams>().substeps; ++k) world.step(forces[next++], h, 1);
    const double replay_wall = std::chrono::duration<double>(Clock::now() - t0).count();
    const double replay_box2d = world.box2dStepSeconds() - replay_b0;

    const double steps = static_cast<double>(periods) * c.params<scenario::TimeParams>().substeps;
    state.counters["loop_ms_per_period"] = 1e3 * loop_wall / periods;
    state.counters["replay_ms_per_period"] = 1e3 * replay_wall / periods;
    state.counters["loop/replay"] = loop_wall / replay_wall;
    state.counters["loop/box2d"] = loop_wall / loop_box2d;
    state.counters["replay/box2d"] = replay_wall / replay_box2d;
    state.counters["box2d_ms_per_step"] = 1e3 * loop_box2d / steps;
    state.counters["replay_box2d_ms_per_step"] = 1e3 * replay_box2d / steps;
    state.counters["replay_exact"] = world.positions() == simulation.state().positions_m ? 1 : 0;
  }
}
BENCHMARK(BM_SimulationVsReplayBox2d)
    ->Args({1024, 500})
    ->Args({10000, 100})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

// Times the benchmark's periods of a simulation past its first 50 (the swarm's first spreading):
// wall seconds, and the stage profile accumulated over the timed periods only.
struct TimedPeriods {
  double wall_s = 0.0, periods = 0.0;
  scenario::StageProfile before, after;
  double perPeriodMs(double scenario::StageProfile::*stage) const {
    return 1e3 * (after.*stage - before.*stage) / periods;
  }
};
TimedPeriods timeWarmedPeriods(benchmark::State& state, scenario::Simulation& simulation) {
  for (int k = 0; k < 50; ++k) simulation.advance();
  TimedPeriods t;
  t.before = simulation.profile();
  const auto t0 = Clock::now();
  for (auto _ : state) simulation.advance();
  t.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  t.after = simulation.profile();
  t.periods = static_cast<double>(state.iterations());
  return t;
}

// Distributed estimation against the central run of BM_SimulationBox2d/1024 (the same scenario):
// estimator consensus (comm radius 0.1 m, one round a period) with controller feedback-local, and
// the per-stage split of the period (the estimator's work is in "kde", the law's in "sampling").
void BM_SimulationConsensus(benchmark::State& state) {
  scenario::ScenarioConfig c;
  for (const auto& [key, value] : {std::pair<const char*, const char*>{"estimator", "consensus"}, {"controller", "feedback-local"},
                                   {"comm-radius", "0.1"}, {"comm-rounds", "1"}, {"quiet", "true"}})
    scenario::setParameter(c, key, value, "bench");
  scenario::Simulation simulation(c);
  const TimedPeriods t = timeWarmedPeriods(state, simulation);
  state.counters["rtf"] = t.periods * c.params<scenario::TimeParams>().dt_s / t.wall_s;
  state.counters["estimator_ms"] = t.perPeriodMs(&scenario::StageProfile::kde);
  state.counters["law_ms"] = t.perPeriodMs(&scenario::StageProfile::sampling);
  state.counters["physics_ms"] =
      t.perPeriodMs(&scenario::StageProfile::physics) + t.perPeriodMs(&scenario::StageProfile::tracker);
}
BENCHMARK(BM_SimulationConsensus)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

// Robot dynamics against each other on the paper's transport (N = 1,024, defaults): 0 = box2d
// (holonomic discs), 1 = diff-drive (offset law), 2 = diff-drive (turn law), 3 = double-integrator.
// Per period: the whole period and the plant's share (tracker + physics). docs/performance.md
// records diff-drive / box2d from one run of these.
void BM_SimulationPlant(benchmark::State& state) {
  static const char* const kPlants[][2] = {
      {"box2d", "offset"}, {"diff-drive", "offset"}, {"diff-drive", "turn"}, {"double-integrator", "offset"}};
  const auto* const plant = kPlants[state.range(0)];
  scenario::ScenarioConfig c;
  for (const auto& [key, value] : {std::pair<const char*, const char*>{"plant", plant[0]}, {"dd-law", plant[1]},
                                   {"quiet", "true"}})
    scenario::setParameter(c, key, value, "bench");
  scenario::Simulation simulation(c);
  const TimedPeriods t = timeWarmedPeriods(state, simulation);
  state.SetLabel(std::string(plant[0]) + (std::string(plant[0]) == "diff-drive" ? std::string(" ") + plant[1] : ""));
  state.counters["period_ms"] = 1e3 * t.wall_s / t.periods;
  state.counters["plant_ms"] =
      t.perPeriodMs(&scenario::StageProfile::physics) + t.perPeriodMs(&scenario::StageProfile::tracker);
}
BENCHMARK(BM_SimulationPlant)->DenseRange(0, 3)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

// The same in ideal mode (point robots): the loop's own cost, which Box2D does not hide.
void BM_SimulationIdeal(benchmark::State& state) {
  const Setup s = setupFor(static_cast<int>(state.range(0)));
  scenario::ScenarioConfig c;
  const auto set = [&c](const char* key, const std::string& value) { scenario::setParameter(c, key, value, "bench"); };
  set("robots", std::to_string(s.n));
  set("arena-width", std::to_string(s.side_m));
  set("arena-height", std::to_string(s.side_m));
  set("alpha", std::to_string(s.alpha));
  set("bandwidth", std::to_string(s.h_m));
  set("target-smoothing", std::to_string(s.smoothing_m));
  set("grid", std::to_string(s.grid));
  set("physics", "ideal");
  scenario::Simulation simulation(c);
  simulation.advance();
  for (auto _ : state) simulation.advance();
  state.counters["rtf"] = benchmark::Counter(s.dt_s, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_SimulationIdeal)->Arg(1024)->Arg(1000000)->Unit(benchmark::kMillisecond)->UseRealTime();

// One control period of the ideal mode (Simulation::stepPhysics' point_world branch + control).
void BM_LoopIdeal(benchmark::State& state) {
  const Setup s = setupFor(static_cast<int>(state.range(0)));
  Control c(s);
  control::KernelDensityEstimator kde(c.grid, s.h_m, s.n);
  engine::PointWorld world({s.side_m, s.side_m}, uniformPoints(s, 10), s.sigma, 11);
  PointArray positions = world.positions(), velocities = world.velocities();
  PointArray targets = PointArray::Zero(s.n, 2);
  const auto period = [&] {
    world.step(targets, s.dt_s, positions);  // in place, as Simulation does
    velocities.swap(targets);
    kde.estimate(positions, c.p_hat);
    benchmark::DoNotOptimize(control::l2Distance(c.grid, c.p_hat, c.p_star));
    benchmark::DoNotOptimize(control::integrate(c.grid, c.p_hat));
    control::computeFeedbackField(c.grid, c.p_hat, c.p_star, c.params, c.vx, c.vy, c.scratch);
    control::sampleVelocityTargets(c.grid, c.vx, c.vy, positions, s.max_speed, targets);
  };
  period();
  const auto t0 = Clock::now();
  for (auto _ : state) period();
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  state.counters["rtf"] = static_cast<double>(state.iterations()) * s.dt_s / wall;  // goal 4
  state.counters["maxrss_MiB"] = maxRssMiB();
  state.counters["threads"] = defaultThreadCount();
}
BENCHMARK(BM_LoopIdeal)->Arg(1024)->Arg(10000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
