#include <swarm/scenario/run.hpp>

#include <swarm/common/hash.hpp>
#include <swarm/common/parallel.hpp>
#include <swarm/render/render.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/suite.hpp>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <optional>
#include <sstream>
#include <unistd.h>

namespace swarm::scenario {
namespace {

using Clock = std::chrono::steady_clock;

std::string helpText(const ScenarioDefinition& definition) {
  std::ostringstream out;
  out << definition.name << ": " << definition.description << "\n\n"
      << "usage: " << definition.name << " [--config FILE.toml] [--PARAM VALUE ...] [--set PARAM=VALUE ...]\n\n"
      << "  --config FILE     TOML file of parameters (same names as the flags); flags override it\n"
      << "  --set KEY=VALUE   set any parameter (applied last)\n"
      << "  --print-config    print the resolved configuration as TOML and exit\n"
      << "  --help            this text\n\nparameters:\n";
  ScenarioConfig defaults;
  defaults.scenario = definition.name;
  if (definition.set_defaults) definition.set_defaults(defaults);
  for (const auto& spec : parameterSpecs()) {
    std::string flag = "  --" + spec.name + (spec.is_switch ? "" : " V");
    flag.resize(std::max<std::size_t>(flag.size() + 1, 26), ' ');
    out << flag << spec.help << (spec.unit.empty() ? "" : " [" + spec.unit + "]") << " (default "
        << spec.format(defaults) << "; " << spec.allowed << ")\n";
  }
  out << "\nexit codes: 0 done, 1 runtime error, 2 bad input, 130/143 interrupted (outputs flushed)\n";
  return out.str();
}

std::string flagName(const std::string& arg) { return arg.substr(2, arg.find('=') == std::string::npos ? std::string::npos : arg.find('=') - 2); }

}  // namespace

ParsedCommandLine parseCommandLine(const ScenarioDefinition& definition, int argc, const char* const* argv) {
  ParsedCommandLine parsed;
  ScenarioConfig& config = parsed.config;
  config.scenario = definition.name;
  if (definition.set_defaults) definition.set_defaults(config);

  std::vector<std::string> args(argv + 1, argv + argc);
  // Pass 1: the config file, so that flags override it wherever they stand.
  bool print_config = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--help" || args[i] == "-h") {
      parsed.exit_now = true;
      parsed.printed = helpText(definition);
      return parsed;
    }
    if (args[i] == "--config" || args[i].rfind("--config=", 0) == 0) {
      std::string path;
      if (args[i] == "--config") {
        if (i + 1 >= args.size()) throw InputError("--config needs a file path");
        path = args[++i];
      } else {
        path = args[i].substr(9);
      }
      applyConfigFile(config, path);
    }
  }
  // Pass 2: flags in order, --set collected for last.
  std::vector<std::string> sets;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "--config") {
      ++i;
      continue;
    }
    if (arg.rfind("--config=", 0) == 0) continue;
    if (arg == "--print-config") {
      print_config = true;
      continue;
    }
    if (arg == "--set") {
      if (i + 1 >= args.size()) throw InputError("--set needs KEY=VALUE");
      sets.push_back(args[++i]);
      continue;
    }
    if (arg.rfind("--set=", 0) == 0) {
      sets.push_back(arg.substr(6));
      continue;
    }
    if (arg.rfind("--", 0) != 0 || arg.size() < 3)
      throw InputError("unexpected argument '" + arg + "' (parameters are given as --NAME VALUE; see --help)");
    const std::string name = flagName(arg);
    const ParameterSpec* spec = findParameter(name);
    if (spec == nullptr) {
      const std::string hint = suggestParameter(name);
      throw InputError("unknown option '--" + name + "'" + (hint.empty() ? "" : " (" + hint + ")") +
                       "; see --help");
    }
    std::string value;
    if (arg.find('=') != std::string::npos) {
      value = arg.substr(arg.find('=') + 1);
    } else if (spec->is_switch) {
      value = "true";
    } else {
      if (i + 1 >= args.size()) throw InputError("--" + spec->name + " needs a value (" + spec->allowed + ")");
      value = args[++i];
    }
    setParameter(config, spec->name, value, "--" + spec->name);
  }
  for (const std::string& item : sets) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0) throw InputError("--set '" + item + "': expected KEY=VALUE");
    setParameter(config, item.substr(0, eq), item.substr(eq + 1), "--set");
  }
  if (print_config) {
    validateConfig(config);
    parsed.exit_now = true;
    parsed.printed = formatConfigToml(config);
  }
  return parsed;
}

namespace {

struct RowNormStats {
  double mean = 0.0, max = 0.0;
};

// Mean and largest Euclidean norm of the rows (speeds), without allocating: fixed chunks on the
// pool (partial sums added in chunk order, so any thread count gives the same figure) and blocks
// whose square roots vectorise. One robot at a time this was ~1 ms a period at 1M robots.
RowNormStats rowNormStats(const PointArray& v) {
  RowNormStats stats;
  const Eigen::Index n = v.rows();
  if (n == 0) return stats;
  constexpr int kMaxChunks = 64;
  const int chunks = chunkCount(n, 16384, kMaxChunks);
  double sums[kMaxChunks] = {}, maxima[kMaxChunks] = {};
  const double* const p = v.data();
  defaultThreadPool().run(chunks, [&](int c) {
    const Eigen::Index begin = n * c / chunks, end = n * (c + 1) / chunks;
    constexpr int kBlock = 64;
    alignas(64) double norms[kBlock];
    double sum = 0.0, max = 0.0;
    for (Eigen::Index block = begin; block < end; block += kBlock) {
      const int count = static_cast<int>(std::min<Eigen::Index>(kBlock, end - block));
      for (int k = 0; k < count; ++k) {
        const double x = p[2 * (block + k)], y = p[2 * (block + k) + 1];
        norms[k] = x * x + y * y;
      }
      for (int k = 0; k < count; ++k) norms[k] = std::sqrt(norms[k]);
      for (int k = 0; k < count; ++k) {
        sum += norms[k];
        max = std::max(max, norms[k]);
      }
    }
    sums[c] = sum;
    maxima[c] = max;
  });
  double sum = 0.0;
  for (int c = 0; c < chunks; ++c) {
    sum += sums[c];
    stats.max = std::max(stats.max, maxima[c]);
  }
  stats.mean = sum / static_cast<double>(n);
  return stats;
}

// Everything a run writes, beside the loop.
class RunRecorder {
 public:
  RunRecorder(const ScenarioConfig& config, const Simulation& simulation, const std::string& dir)
      : config_(config), simulation_(simulation), dir_(dir) {
    metrics_ = CheckedFile(dir + "/metrics.csv");
    // Obstacle runs add the stuck count (definition in simulation.hpp).
    with_stuck_ = !simulation.model().world.obstacles.empty();
    metrics_.write(std::string("t,l2_error,mass,mean_speed,max_speed,mean_target_speed,limited_fraction,contacts,max_overlap") +
                   (with_stuck_ ? ",stuck\n" : "\n"));
    if (config.trajectory) {
      trajectory_ = CheckedFile(dir + "/trajectory.csv");
      trajectory_.write("t,id,x,y,vx,vy\n");
    }
    if (config.fields) {
      makeWritableDirectory(dir + "/fields");
      const auto& grid = simulation.model().grid;
      p_hat_ = NpyStackWriter(dir + "/fields/p_hat.npy", grid.ny, grid.nx);
      p_star_ = NpyStackWriter(dir + "/fields/p_star.npy", grid.ny, grid.nx);
      vx_ = NpyStackWriter(dir + "/fields/vx.npy", grid.ny, grid.nx);
      vy_ = NpyStackWriter(dir + "/fields/vy.npy", grid.ny, grid.nx);
      writeGridGeometry();
    }
    if (config.frames || config.video) {
      render::FrameOutput::Options options;
      options.frames_dir = config.frames ? dir + "/frames" : "";
      options.video_path = config.video ? dir + "/video.mp4" : "";
      options.width = config.frame_width_px;
      options.height = config.frame_height_px;
      options.fps = config.fps;
      options.layout = render::parseLayout(config.layout);
      frames_.emplace(options);
    }
  }

  // Called after construction and after every control period.
  void observe() {
    const SimulationState& s = simulation_.state();
    const double eps = 1e-9 * config_.dt_s;
    if (s.time_s + eps >= next_sample_s_) {
      recordSample();
      next_sample_s_ += config_.sample_interval_s;
    }
    if (frames_ && s.time_s + eps >= next_frame_s_) {
      frames_->submit(makeSnapshot());
      next_frame_s_ += 1.0 / config_.fps;
    }
    while (next_figure_ < config_.figure_times_s.size() && s.time_s + eps >= config_.figure_times_s[next_figure_]) {
      figure_snapshots_.push_back(makeSnapshot());
      ++next_figure_;
    }
    if (s.time_s + eps >= next_flush_s_) {  // at least once per simulated second
      flushStreams();
      next_flush_s_ += 1.0;
    }
  }

  // Closes the streams and writes the whole-file outputs. Safe to call after an interrupt.
  void finish() {
    flushStreams();
    metrics_.close();
    if (trajectory_.isOpen()) trajectory_.close();
    if (config_.fields) {
      p_hat_.close();
      p_star_.close();
      vx_.close();
      vy_.close();
      writeNpyVector(dir_ + "/fields/t.npy", sample_times_);
    }
    if (frames_) frames_->close();
    render::writeErrorPlot(dir_ + "/error.png", sample_times_, sample_errors_,
                           config_.scenario + ": ||p_hat - p_star||_L2");
    if (!figure_snapshots_.empty()) render::writeSnapshotFigure(dir_ + "/figure.png", figure_snapshots_);
  }

  std::size_t framesWritten() const { return frames_ ? frames_->framesWritten() : 0; }
  const std::vector<double>& sampleErrors() const { return sample_errors_; }
  const std::vector<double>& sampleTimes() const { return sample_times_; }

 private:
  void recordSample() {
    const SimulationState& s = simulation_.state();
    const Eigen::Index n = s.positions_m.rows();
    const RowNormStats speed = rowNormStats(s.velocities_m_per_s);
    const RowNormStats target_speed = rowNormStats(s.velocity_targets_m_per_s);
    char row[512];
    int length = std::snprintf(row, sizeof row, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.6f,%d,%.9g", s.time_s, s.l2_error,
                               s.mass, speed.mean, speed.max, target_speed.mean,
                               static_cast<double>(s.limited_count) / static_cast<double>(n),
                               s.contacts.touching_pairs, s.contacts.max_penetration_m);
    if (with_stuck_) length += std::snprintf(row + length, sizeof row - static_cast<std::size_t>(length), ",%d", s.stuck_count);
    std::snprintf(row + length, sizeof row - static_cast<std::size_t>(length), "\n");
    metrics_.write(row, std::strlen(row));
    sample_times_.push_back(s.time_s);
    sample_errors_.push_back(s.l2_error);
    if (trajectory_.isOpen()) {
      std::string block;
      block.reserve(static_cast<std::size_t>(n) * 64);
      for (Eigen::Index i = 0; i < n; ++i) {
        std::snprintf(row, sizeof row, "%.4f,%ld,%.7g,%.7g,%.6g,%.6g\n", s.time_s, static_cast<long>(i),
                      s.positions_m(i, 0), s.positions_m(i, 1), s.velocities_m_per_s(i, 0), s.velocities_m_per_s(i, 1));
        block += row;
      }
      trajectory_.write(block);
    }
    if (config_.fields) {
      p_hat_.append(s.p_hat);
      p_star_.append(s.p_star);
      vx_.append(s.vx_m_per_s);
      vy_.append(s.vy_m_per_s);
    }
  }

  void flushStreams() {
    metrics_.flush();
    if (trajectory_.isOpen()) trajectory_.flush();
    if (config_.fields) {
      p_hat_.flush();
      p_star_.flush();
      vx_.flush();
      vy_.flush();
    }
  }

  void writeGridGeometry() {
    const auto& g = simulation_.model().grid;
    JsonObject geometry;
    geometry.add("nx", g.nx).add("ny", g.ny).add("width_m", g.width_m).add("height_m", g.height_m)
        .add("dx_m", g.dx()).add("dy_m", g.dy())
        .add("x0_m", g.cellCenterX(0)).add("y0_m", g.cellCenterY(0))
        .add("layout", "arrays are (time, ny, nx); row 0 is the smallest y, column 0 the smallest x; "
                       "cell (iy, ix) is centred at (x0 + ix dx, y0 + iy dy)")
        .add("units", "p_hat, p_star in 1/m^2; vx, vy in m/s; t in s");
    writeFileAtomically(dir_ + "/fields/grid.json", geometry.str() + "\n");
  }

  render::Snapshot makeSnapshot() const {
    const SimulationState& s = simulation_.state();
    const SimulationModel& m = simulation_.model();
    render::Snapshot snapshot;
    snapshot.time_s = s.time_s;
    snapshot.l2_error = s.l2_error;
    snapshot.arena_width_m = m.world.arena.width_m;
    snapshot.arena_height_m = m.world.arena.height_m;
    snapshot.positions_m = s.positions_m;
    snapshot.radii_m = m.radius_m;
    snapshot.velocity_targets_m_per_s = s.velocity_targets_m_per_s;
    snapshot.p_hat = s.p_hat;
    snapshot.p_star = s.p_star;
    snapshot.vx = s.vx_m_per_s;
    snapshot.vy = s.vy_m_per_s;
    snapshot.obstacles = obstacleOutlines(m.world);
    return snapshot;
  }

  static std::vector<render::ObstacleOutline> obstacleOutlines(const engine::WorldDescription& world) {
    std::vector<render::ObstacleOutline> outlines;
    for (const auto& obstacle : world.obstacles) {
      render::ObstacleOutline outline;
      if (const auto* circle = std::get_if<engine::CircleObstacle>(&obstacle)) {
        outline.is_circle = true;
        outline.center_m = circle->center_m;
        outline.radius_m = circle->radius_m;
      } else if (const auto* box = std::get_if<engine::BoxObstacle>(&obstacle)) {
        const double c = std::cos(box->angle_rad), sn = std::sin(box->angle_rad);
        for (const auto& corner : {Vec2(-1, -1), Vec2(1, -1), Vec2(1, 1), Vec2(-1, 1)}) {
          const Vec2 local(corner.x() * box->half_extents_m.x(), corner.y() * box->half_extents_m.y());
          outline.vertices_m.push_back(box->center_m + Vec2(c * local.x() - sn * local.y(), sn * local.x() + c * local.y()));
        }
      } else {
        outline.vertices_m = std::get<engine::PolygonObstacle>(obstacle).vertices_m;
      }
      outlines.push_back(std::move(outline));
    }
    return outlines;
  }

  const ScenarioConfig& config_;
  const Simulation& simulation_;
  std::string dir_;
  CheckedFile metrics_, trajectory_;
  NpyStackWriter p_hat_, p_star_, vx_, vy_;
  std::optional<render::FrameOutput> frames_;
  std::vector<render::Snapshot> figure_snapshots_;
  std::vector<double> sample_times_, sample_errors_;
  bool with_stuck_ = false;
  std::size_t next_figure_ = 0;
  double next_sample_s_ = 0.0, next_frame_s_ = 0.0, next_flush_s_ = 1.0;
};

std::string parametersJson(const ScenarioConfig& config, const SimulationModel& model) {
  JsonObject parameters;
  for (const auto& spec : parameterSpecs()) {
    std::string value = spec.format(config);
    if (value == "inf" || value == "-inf") value = jsonString(value);  // JSON has no infinity
    parameters.addRaw(spec.name, value);
  }
  parameters.add("substep_s", config.substepSeconds());
  parameters.add("effective_max_speed_m_per_s", model.speed_limit_m_per_s);
  parameters.add("max_force_per_mass_m_per_s2", config.max_accel_m_per_s2);
  return parameters.str();
}

std::string profileJson(const StageProfile& p, double outputs_s, double box2d_step_s) {
  JsonObject profile;
  profile.add("kde", p.kde).add("field", p.field).add("sampling", p.sampling).add("tracker", p.tracker)
      .add("physics", p.physics).add("outputs", outputs_s).add("total", p.total + outputs_s);
  if (box2d_step_s > 0.0)  // Box2D's own stepping time and the whole loop's cost relative to it
    profile.add("box2d_step", box2d_step_s).add("loop_over_box2d", (p.total + outputs_s) / box2d_step_s);
  return profile.str();
}

// The suite's extra keys (docs/scenarios.md): packing check, failure recovery, mixed and relay counts.
void addSuiteSummary(JsonObject& summary, const ScenarioConfig& config, const Simulation& simulation,
                     const RunRecorder& recorder) {
  const SimulationModel& m = simulation.model();
  const SimulationState& s = simulation.state();
  if (!m.world.obstacles.empty()) summary.add("stuck_final", s.stuck_count);
  JsonObject packing;
  packing.add("peak_target_density_per_m2", m.packing.peak_density_per_m2)
      .add("required_area_fraction", m.packing.required_area_fraction)
      .add("packing_limit", m.packing.limit)
      .add("cap_density_per_m2", m.packing.cap_density_per_m2)
      .add("feasible", m.packing.feasible)
      .add("capped", config.feasible_target && !m.packing.feasible)
      .add("l2_error_final_vs_uncapped_target", control::l2Distance(m.grid, s.p_hat, m.p_star_uncapped))
      .add("l2_error_final_vs_capped_target", control::l2Distance(m.grid, s.p_hat, m.p_star_capped))
      .add("contacts_final", s.contacts.touching_pairs)
      .add("max_overlap_final_m", s.contacts.max_penetration_m);
  summary.add("packing", packing);
  if (m.robots_b > 0) summary.add("robots_b", m.robots_b);
  if (!m.target_sequence.empty()) summary.add("target_index_final", s.target_index);
  if (!m.failing_robots.empty()) {
    const RecoveryReport r = measureRecovery(recorder.sampleTimes(), recorder.sampleErrors(), config.fail_time_s);
    JsonObject failure;
    failure.add("failed_robots", static_cast<int>(m.failing_robots.size()))
        .add("fail_time_s", config.fail_time_s)
        .add("fail_mode", config.fail_mode == FailMode::Vanish ? "vanish" : "obstacle")
        .add("happened", s.failed)
        .add("active_in_estimate", s.active_count)
        .add("l2_error_before", r.l2_before)
        .add("l2_error_peak_after", r.l2_peak_after)
        .add("peak_time_s", r.peak_time_s)
        .add("l2_error_final", r.l2_final);
    if (r.recovery_time_s) failure.add("recovery_time_s", *r.recovery_time_s);
    else failure.addRaw("recovery_time_s", "null");
    summary.add("failure", failure);
  }
}

void printProgress(const SimulationState& s, double duration_s, double wall_s) {
  std::fprintf(stderr, "\r  t = %7.2f / %.2f s   l2_error = %.4g   %.1fx real time   ", s.time_s, duration_s, s.l2_error,
               wall_s > 0 ? s.time_s / wall_s : 0.0);
  std::fflush(stderr);
}

}  // namespace

RunResult runScenario(const ScenarioDefinition& definition, const ScenarioConfig& config,
                      const std::atomic<int>* stop_signal) {
  RunResult result;
  const auto wall_start = Clock::now();
  result.output_directory = config.outputDirectory();
  if (config.video && render::findFfmpeg().empty())
    throw InputError("--video needs the ffmpeg program, which is not on PATH (install the Debian package ffmpeg)");
  if (config.frames || config.video) render::parseLayout(config.layout);  // bad layout fails before the run

  // A scenario's own obstacles, else the obstacle-layout parameter's.
  const auto obstacles = definition.make_obstacles ? definition.make_obstacles(config) : makeLayoutObstacles(config);
  Simulation simulation(config, obstacles);
  for (const auto& warning : simulation.warnings()) std::fprintf(stderr, "%s: warning: %s\n", definition.name.c_str(), warning.c_str());

  makeWritableDirectory(result.output_directory);
  RunRecorder recorder(config, simulation, result.output_directory);
  const double l2_initial = simulation.state().l2_error;

  const bool show_progress = !config.quiet && ::isatty(::fileno(stderr));
  const auto total_steps = static_cast<std::int64_t>(std::llround(config.duration_s / config.dt_s));
  double outputs_s = 0.0;
  auto last_progress = Clock::now();
  auto t0 = Clock::now();
  recorder.observe();
  outputs_s += std::chrono::duration<double>(Clock::now() - t0).count();
  try {
    while (simulation.state().steps < total_steps) {
      if (stop_signal != nullptr && stop_signal->load() != 0) {
        result.interrupted = true;
        result.signal_number = stop_signal->load();
        break;
      }
      simulation.advance();
      t0 = Clock::now();
      recorder.observe();
      outputs_s += std::chrono::duration<double>(Clock::now() - t0).count();
      if (show_progress && std::chrono::duration<double>(Clock::now() - last_progress).count() > 0.25) {
        printProgress(simulation.state(), config.duration_s,
                      std::chrono::duration<double>(Clock::now() - wall_start).count());
        last_progress = Clock::now();
      }
    }
  } catch (const NumericalFault&) {
    // Keep what was computed (metrics rows, frames, error plot) but write no summary.json:
    // a sweep must not take a failed run for a finished one.
    if (show_progress) std::fprintf(stderr, "\n");
    recorder.finish();
    throw;
  }
  if (show_progress) std::fprintf(stderr, "\n");
  t0 = Clock::now();
  recorder.finish();
  outputs_s += std::chrono::duration<double>(Clock::now() - t0).count();

  const SimulationState& s = simulation.state();
  result.wall_seconds = std::chrono::duration<double>(Clock::now() - wall_start).count();
  const double loop_seconds = simulation.profile().total + outputs_s;
  JsonObject summary;
  summary.add("scenario", definition.name)
      .add("interrupted", result.interrupted)
      .add("l2_error_initial", l2_initial)
      .add("l2_error_final", s.l2_error)
      .add("simulated_seconds", s.time_s)
      .add("steps", s.steps)
      .add("wall_seconds", result.wall_seconds)
      .add("realtime_factor", loop_seconds > 0 ? s.time_s / loop_seconds : 0.0)
      .add("frames_written", static_cast<std::int64_t>(recorder.framesWritten()))
      .add("final_positions_hash", std::to_string(hashArray(s.positions_m)))
      .addRaw("profile", profileJson(simulation.profile(), outputs_s, simulation.box2dStepSeconds()))
      .addRaw("parameters", parametersJson(config, simulation.model()));
  addSuiteSummary(summary, config, simulation, recorder);
  std::string warnings = "[";
  for (const auto& w : simulation.warnings()) warnings += (warnings.size() > 1 ? ", " : "") + jsonString(w);
  summary.addRaw("warnings", warnings + "]");
  writeFileAtomically(result.output_directory + "/summary.json", summary.str() + "\n");
  if (!config.quiet)
    std::fprintf(stderr, "%s: l2_error %.4g -> %.4g over %.2f s simulated, %.2f s wall (%.1fx real time)%s; outputs in %s\n",
                 definition.name.c_str(), l2_initial, s.l2_error, s.time_s, result.wall_seconds,
                 loop_seconds > 0 ? s.time_s / loop_seconds : 0.0, result.interrupted ? ", INTERRUPTED" : "",
                 result.output_directory.c_str());
  return result;
}

namespace {
std::atomic<int> g_stop_signal{0};
extern "C" void handleStopSignal(int signal_number) { g_stop_signal.store(signal_number); }
}  // namespace

const std::atomic<int>* installStopSignalHandlers(bool restart_interrupted_calls) {
  struct sigaction action {};
  action.sa_handler = handleStopSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = restart_interrupted_calls ? SA_RESTART : 0;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  return &g_stop_signal;
}

int runScenarioMain(const ScenarioDefinition& definition, int argc, char** argv) {
  try {
    const ParsedCommandLine parsed = parseCommandLine(definition, argc, argv);
    if (parsed.exit_now) {
      std::fputs(parsed.printed.c_str(), stdout);
      return parsed.exit_code;
    }
    const RunResult result = runScenario(definition, parsed.config, installStopSignalHandlers(true));
    if (result.interrupted) return result.signal_number == SIGTERM ? kExitSigterm : kExitSigint;
    return kExitOk;
  } catch (const InputError& error) {
    std::fprintf(stderr, "%s: error: %s\n", definition.name.c_str(), error.what());
    return kExitBadInput;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "%s: error: %s\n", definition.name.c_str(), error.what());
    return kExitRuntimeError;
  }
}

}  // namespace swarm::scenario
