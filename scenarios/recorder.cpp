#include <swarm/scenario/recorder.hpp>
#include <swarm/scenario/registry.hpp>
#include <swarm/scenario/version.hpp>

#include <swarm/common/hash.hpp>
#include <swarm/common/parallel.hpp>
#include <swarm/common/text.hpp>
#include <swarm/render/render.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <limits>

namespace swarm::scenario {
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

std::vector<render::ObstacleOutline> obstacleOutlines(const engine::WorldDescription& world) {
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

// One set of scales for every frame of a video: the speed limit tops the speed colour bar and is
// drawn one arrow step long (else the initial frame's own scales, kept); --arrow-scale sets the
// arrows; the density bar reaches 1.2 x the initial peak of p* and p_hat.
render::DisplayScales videoScales(const RenderParams& render, const Simulation& simulation) {
  const SimulationState& s = simulation.state();
  const double limit = simulation.model().speed_limit_m_per_s;
  const bool limited = std::isfinite(limit) && limit > 0.0;
  render::DisplayScales scales;
  const double initial_speed = s.velocity_targets_m_per_s.rows() > 0 ? s.velocity_targets_m_per_s.rowwise().norm().maxCoeff() : 0.0;
  scales.speed_max_m_per_s = limited ? limit : initial_speed;
  scales.arrow_speed_m_per_s = render.arrow_scale_m_per_s > 0.0 ? render.arrow_scale_m_per_s
                               : limited                         ? limit
                                                                 : render::fieldArrowSpeed(s.vx_m_per_s, s.vy_m_per_s);
  scales.density_max_per_m2 = 1.2 * std::max(s.p_star.maxCoeff(), s.p_hat.maxCoeff());
  return scales;
}

}  // namespace

namespace {
constexpr std::size_t kCommonMetrics = 9;  // t .. max_overlap: the columns before the evaluation metrics
std::string parametersJson(const std::string& config_json, const SimulationModel& model);
}

RunRecorder::RunRecorder(const RecorderOptions& options, const Simulation& simulation, const std::string& dir)
    : options_(options), simulation_(simulation), dir_(dir) {
  const OutputParams& outputs = options_.outputs;
  const RenderParams& render = options_.render;
  metrics_ = CheckedFile(dir + "/metrics.csv");
  // The estimator-independent metrics follow the common columns (which keep their places); the
  // parts' own columns stay last.
  if (options_.evaluation.enabled) evaluation_ = EvaluationMetrics::of(simulation, options_.evaluation);
  const std::vector<std::string> columns = metricsColumns(simulation, evaluation_.get());
  values_.assign(columns.size(), 0.0);
  std::string header;
  for (const std::string& column : columns) header += (header.empty() ? "" : ",") + column;
  metrics_.write(header + "\n");
  if (outputs.trajectory) {
    trajectory_ = CheckedFile(dir + "/trajectory.csv");
    // theta (rad, counter-clockwise from +x) only where the plant has headings.
    trajectory_headings_ = simulation.model().plant_traits.headings;
    trajectory_.write(trajectory_headings_ ? "t,id,x,y,vx,vy,theta\n" : "t,id,x,y,vx,vy\n");
  }
  if (outputs.fields) {
    makeWritableDirectory(dir + "/fields");
    const auto& grid = simulation.model().grid;
    p_hat_ = NpyStackWriter(dir + "/fields/p_hat.npy", grid.ny, grid.nx);
    p_star_ = NpyStackWriter(dir + "/fields/p_star.npy", grid.ny, grid.nx);
    vx_ = NpyStackWriter(dir + "/fields/vx.npy", grid.ny, grid.nx);
    vy_ = NpyStackWriter(dir + "/fields/vy.npy", grid.ny, grid.nx);
    writeGridGeometry();
  }
  if (outputs.replay) {
    const SimulationModel& m = simulation.model();
    ReplayDescription replay{m.scenario, m.parts.plant, m.parts.estimator, simulation.controllerName(),
                             parametersJson(options_.parameters_json, m), columns, obstacleOutlines(m.world), {},
                             outputs.sample_interval_s, m.duration_s, m.dt_s};
    for (int i = 0; i < m.robots; ++i) replay.type_b.push_back(m.isTypeB(i) ? 1 : 0);
    replay_ = std::make_unique<ReplayWriter>(dir + "/replay", simulation, std::move(replay));
  }
  if (render.frames || render.video) {
    render::FrameOutput::Options frame_options;
    frame_options.frames_dir = render.frames ? dir + "/frames" : "";
    frame_options.video_path = render.video ? dir + "/video.mp4" : "";
    frame_options.width = render.frame_width_px;
    frame_options.height = render.frame_height_px;
    frame_options.fps = render.fps;
    frame_options.layout = render::parseLayout(render.layout);
    frame_options.layout.scales = videoScales(render, simulation);
    frames_.emplace(frame_options);
  }
}

void RunRecorder::observe() {
  const SimulationState& s = simulation_.state();
  const RenderParams& render = options_.render;
  const double eps = 1e-9 * simulation_.model().dt_s;
  if (s.time_s + eps >= next_sample_s_) {
    recordSample();
    next_sample_s_ += options_.outputs.sample_interval_s;
  }
  if (frames_ && s.time_s + eps >= next_frame_s_) {
    frames_->submit(snapshot(simulation_, render));
    next_frame_s_ += 1.0 / render.fps;
  }
  while (next_figure_ < render.figure_times_s.size() && s.time_s + eps >= render.figure_times_s[next_figure_]) {
    figure_snapshots_.push_back(snapshot(simulation_, render));
    ++next_figure_;
  }
  if (s.time_s + eps >= next_flush_s_) {  // at least once per simulated second
    flushStreams();
    next_flush_s_ += 1.0;
  }
}

void RunRecorder::finish() {
  // Every output gets its chance (a failed video must not cost the metrics or the plot); the
  // first failure is rethrown at the end.
  std::exception_ptr first_error;
  const auto attempt = [&first_error](const auto& write) {
    try {
      write();
    } catch (...) {
      if (!first_error) first_error = std::current_exception();
    }
  };
  attempt([&] { metrics_.close(); });
  attempt([&] {
    if (trajectory_.isOpen()) trajectory_.close();
  });
  if (options_.outputs.fields) {
    for (NpyStackWriter* stack : {&p_hat_, &p_star_, &vx_, &vy_}) attempt([stack] { stack->close(); });
    attempt([&] { writeNpyVector(dir_ + "/fields/t.npy", sample_times_); });
  }
  attempt([&] {
    if (replay_) replay_->close();
  });
  attempt([&] {
    if (frames_) frames_->close();
  });
  render::ErrorPlotOptions error_plot;
  error_plot.title = simulation_.model().scenario + ": L2 error \u2016p\u0302 \u2212 p*\u2016";
  error_plot.switch_times_s = simulation_.targetSchedule().switchTimes();
  error_plot.switch_kind = simulation_.targetSchedule().switchKind();
  attempt([&] { render::writeErrorPlot(dir_ + "/error.png", sample_times_, sample_errors_, error_plot); });
  attempt([&] {
    if (figure_snapshots_.empty()) return;
    render::FigureOptions figure;
    const RenderParams& render = options_.render;
    figure.rows = render::parseFigureRows(render.figure_rows);
    const double limit = simulation_.model().speed_limit_m_per_s;
    if (std::isfinite(limit) && limit > 0.0) figure.scales.speed_max_m_per_s = limit;
    // One arrow scale for every column: --arrow-scale, else the median over the whole run's samples.
    std::vector<double> speeds = arrow_speeds_;
    std::sort(speeds.begin(), speeds.end());
    figure.scales.arrow_speed_m_per_s = render.arrow_scale_m_per_s > 0.0 ? render.arrow_scale_m_per_s
                                        : speeds.empty()                  ? 0.0
                                                                          : speeds[speeds.size() / 2];
    figure.error_t_s = sample_times_;
    figure.error_values = sample_errors_;
    figure.switch_times_s = error_plot.switch_times_s;
    figure.switch_kind = error_plot.switch_kind;
    render::writeSnapshotFigure(dir_ + "/figure.png", figure_snapshots_, figure);
  });
  if (first_error) std::rethrow_exception(first_error);
}

std::vector<std::string> RunRecorder::metricsColumns(const Simulation& simulation, const EvaluationMetrics* evaluation) {
  std::vector<std::string> columns{"t", "l2_error", "mass", "mean_speed", "max_speed", "mean_target_speed",
                                   "limited_fraction", "contacts", "max_overlap"};
  if (evaluation)
    for (const auto& column : EvaluationMetrics::columns()) columns.push_back(column);
  for (const PartOutputs* part : simulation.outputParts())
    for (const auto& column : part->metricColumns()) columns.push_back(column);
  return columns;
}

void RunRecorder::metricsValues(const Simulation& simulation, EvaluationMetrics* evaluation, double* values) {
  const SimulationState& s = simulation.state();
  const RowNormStats speed = rowNormStats(s.velocities_m_per_s);
  const RowNormStats target_speed = rowNormStats(s.velocity_targets_m_per_s);
  const engine::ContactStats contacts = simulation.contacts();
  const double common[kCommonMetrics] = {s.time_s, s.l2_error, s.mass, speed.mean, speed.max, target_speed.mean,
                                         static_cast<double>(s.limited_count) / static_cast<double>(s.positions_m.rows()),
                                         static_cast<double>(contacts.touching_pairs), contacts.max_penetration_m};
  std::copy(common, common + kCommonMetrics, values);
  std::size_t column = kCommonMetrics;
  if (evaluation) {
    // contacts and max_overlap by position (Box2D's own go to engine_contacts, engine_max_overlap).
    evaluation->sample(s, contacts, values + column);
    values[7] = evaluation->overlaps().contacts;
    values[8] = evaluation->overlaps().max_overlap_m;
    column += EvaluationMetrics::kColumnCount;
  }
  for (const PartOutputs* part : simulation.outputParts()) {
    part->metricValues(values + column);
    column += part->metricColumns().size();
  }
}

void RunRecorder::recordSample() {
  const SimulationState& s = simulation_.state();
  const Eigen::Index n = s.positions_m.rows();
  metricsValues(simulation_, evaluation_.get(), values_.data());
  const double* v = values_.data();
  last_contacts_ = engine::ContactStats{static_cast<int>(v[7]), v[8]};
  if (const double speed = render::fieldArrowSpeed(s.vx_m_per_s, s.vy_m_per_s); speed > 0.0) arrow_speeds_.push_back(speed);
  char row[4096];
  int length = std::snprintf(row, sizeof row, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.6f,%d,%.9g", v[0], v[1], v[2], v[3], v[4],
                             v[5], v[6], static_cast<int>(v[7]), v[8]);
  for (std::size_t k = kCommonMetrics; k < values_.size(); ++k)
    length += std::snprintf(row + length, sizeof row - static_cast<std::size_t>(length), ",%.9g", v[k]);
  if (length >= static_cast<int>(sizeof row) - 2) throw ContractError("metrics.csv: a row of more than 4 kB");
  std::snprintf(row + length, sizeof row - static_cast<std::size_t>(length), "\n");
  metrics_.write(row, std::strlen(row));
  sample_times_.push_back(s.time_s);
  sample_errors_.push_back(s.l2_error);
  if (replay_) replay_->append(simulation_, values_.data());
  if (trajectory_.isOpen()) {
    std::string block;
    block.reserve(static_cast<std::size_t>(n) * 64);
    for (Eigen::Index i = 0; i < n; ++i) {
      const int written =
          std::snprintf(row, sizeof row, "%.4f,%ld,%.7g,%.7g,%.6g,%.6g", s.time_s, static_cast<long>(i), s.positions_m(i, 0),
                        s.positions_m(i, 1), s.velocities_m_per_s(i, 0), s.velocities_m_per_s(i, 1));
      if (trajectory_headings_)
        std::snprintf(row + written, sizeof row - static_cast<std::size_t>(written), ",%.6g\n", s.headings_rad(i));
      else
        std::snprintf(row + written, sizeof row - static_cast<std::size_t>(written), "\n");
      block += row;
    }
    trajectory_.write(block);
  }
  if (options_.outputs.fields) {
    p_hat_.append(s.p_hat);
    p_star_.append(s.p_star);
    vx_.append(s.vx_m_per_s);
    vy_.append(s.vy_m_per_s);
  }
}

void RunRecorder::flushStreams() {
  metrics_.flush();
  if (trajectory_.isOpen()) trajectory_.flush();
  if (options_.outputs.fields) {
    p_hat_.flush();
    p_star_.flush();
    vx_.flush();
    vy_.flush();
  }
  if (replay_) replay_->flush();
}

void RunRecorder::writeGridGeometry() {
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

render::Snapshot RunRecorder::snapshot(const Simulation& simulation, const RenderParams& render) {
  const SimulationState& s = simulation.state();
  const SimulationModel& m = simulation.model();
  render::Snapshot snapshot;
  snapshot.time_s = s.time_s;
  snapshot.l2_error = s.l2_error;
  snapshot.arena_width_m = m.world.arena.width_m;
  snapshot.arena_height_m = m.world.arena.height_m;
  snapshot.positions_m = s.positions_m;
  snapshot.headings_rad = s.headings_rad;
  snapshot.radii_m = m.radius_m;
  snapshot.velocity_targets_m_per_s = s.velocity_targets_m_per_s;
  snapshot.p_hat = s.p_hat;
  snapshot.p_star = s.p_star;
  snapshot.vx = s.vx_m_per_s;
  snapshot.vy = s.vy_m_per_s;
  snapshot.obstacles = obstacleOutlines(m.world);
  const LocalEstimates& local = s.local_estimates;
  if (!local.empty() && render.local_robot < local.coefficients.rows()) {
    snapshot.local_robot = render.local_robot;
    const double* own = local.coefficients.row(render.local_robot).data();
    local.basis->evaluateOnGrid(own, m.grid, snapshot.local_estimate);
    snapshot.local_estimate /= local.basis->mass(own);
  }
  if (const control::CommGraph* graph = simulation.estimator().communicationGraph(); graph && render.comm_graph_overlay) {
    snapshot.links.reserve(static_cast<std::size_t>(graph->stats().links));
    for (int i = 0; i < graph->robots(); ++i)
      for (int k = 0; k < graph->degree(i); ++k)
        if (graph->neighboursOf(i)[k] > i) snapshot.links.emplace_back(i, graph->neighboursOf(i)[k]);
  }
  return snapshot;
}

namespace {

// Every parameter (formatConfigJson), and the model's derived values a reader needs beside them.
std::string parametersJson(const std::string& config_json, const SimulationModel& model) {
  std::string parameters = config_json;
  JsonObject derived;
  derived.add("substep_s", model.substep_s()).add("effective_max_speed_m_per_s", model.speed_limit_m_per_s);
  const std::string more = derived.str();
  // Both are JSON objects: the derived members go inside the parameters' braces.
  parameters.pop_back();
  return parameters + (parameters.size() > 1 ? ", " : "") + more.substr(1);
}

std::string profileJson(const StageProfile& p, double outputs_s, double evaluation_s, double engine_step_s,
                        const ReplayWriter* replay) {
  JsonObject profile;
  profile.add("kde", p.kde).add("field", p.field).add("sampling", p.sampling).add("tracker", p.tracker)
      .add("physics", p.physics).add("target", p.target).add("behaviours", p.behaviours).add("outputs", outputs_s)
      .add("evaluation", evaluation_s);  // the evaluation metrics, a part of outputs
  if (replay) profile.add("replay", replay->seconds());  // writing replay/, a part of outputs
  profile.add("total", p.total + outputs_s);
  if (engine_step_s > 0.0)  // the physics engine's own stepping time and the whole loop's cost relative to it
    profile.add("engine_step", engine_step_s).add("loop_over_engine", (p.total + outputs_s) / engine_step_s);
  return profile.str();
}

}  // namespace

std::string summaryJson(const RunOutcome& outcome, const ScenarioConfig& config, const Simulation& simulation,
                        const RunRecorder& recorder) {
  const SimulationModel& m = simulation.model();
  const SimulationState& s = simulation.state();
  const double loop_seconds = simulation.profile().total + outcome.outputs_seconds;
  const engine::ContactStats contacts = recorder.lastContacts();
  // A period abandoned midway left its estimate half made: the figures that read it are null.
  const double kUnknown = std::numeric_limits<double>::quiet_NaN();
  const bool estimate_current = !outcome.stopped_mid_period;
  JsonObject summary;
  summary.add("scenario", outcome.scenario)
      .add("version", swarmfieldVersion())
      .add("git_commit", swarmfieldGitCommit())
      .add("interrupted", outcome.interrupted);
  if (outcome.stopped_mid_period)
    summary.add("stopped_mid_period", true)
        .add("stopped_mid_period_note", "the interrupt abandoned a long control period midway: positions are where the "
                                        "physics stopped; the estimate figures are null (metrics.csv's last row has "
                                        "the last complete ones)");
  summary.add("l2_error_initial", outcome.l2_initial)
      .add("l2_error_final", estimate_current ? s.l2_error : kUnknown)
      .add("simulated_seconds", s.time_s)
      .add("steps", s.steps)
      .add("wall_seconds", outcome.wall_seconds)
      .add("realtime_factor", loop_seconds > 0 ? s.time_s / loop_seconds : 0.0)
      .add("frames_written", static_cast<std::int64_t>(recorder.framesWritten()))
      .add("final_positions_hash", std::to_string(hashArray(s.positions_m)))
      .addRaw("profile", profileJson(simulation.profile(), outcome.outputs_seconds,
                                     recorder.evaluation() ? recorder.evaluation()->seconds() : 0.0,
                                     simulation.engineStepSeconds(), recorder.replay()))
      .addRaw("parameters", parametersJson(formatConfigJson(config), m));
  JsonObject parts;
  parts.add("plant", m.parts.plant)
      .add("estimator", m.parts.estimator)
      .add("controller", simulation.controllerName())
      .add("target_schedule", m.parts.target_schedule);
  summary.add("parts", parts);
  JsonObject packing;
  packing.add("peak_target_density_per_m2", m.packing.peak_density_per_m2)
      .add("required_area_fraction", m.packing.required_area_fraction)
      .add("packing_limit", m.packing.limit)
      .add("cap_density_per_m2", m.packing.cap_density_per_m2)
      .add("feasible", m.packing.feasible)
      .add("capped", m.feasible_target && !m.packing.feasible)
      .add("l2_error_final_vs_uncapped_target",
           estimate_current ? control::l2Distance(m.grid, s.p_hat, m.p_star_uncapped) : kUnknown)
      .add("l2_error_final_vs_capped_target",
           estimate_current ? control::l2Distance(m.grid, s.p_hat, m.p_star_capped) : kUnknown)
      .add("contacts_final", contacts.touching_pairs)
      .add("max_overlap_final_m", contacts.max_penetration_m);
  summary.add("packing", packing);
  if (const EvaluationMetrics* evaluation = recorder.evaluation()) evaluation->writeSummary(summary);
  if (m.robots_b > 0) summary.add("robots_b", m.robots_b);
  for (const PartOutputs* part : simulation.outputParts()) part->writeSummary(summary, recorder.history());
  std::string warnings = "[";
  for (const auto& w : simulation.warnings()) warnings += (warnings.size() > 1 ? ", " : "") + jsonString(w);
  summary.addRaw("warnings", warnings + "]");
  return summary.str() + "\n";
}

void checkPanels(const std::optional<render::Layout>& layout, int local_robot, int robots, bool local_estimates,
                 const std::string& estimator) {
  if (local_robot >= robots)
    throw InputError("local-robot = " + std::to_string(local_robot) + ": the run has " + std::to_string(robots) +
                     " robots (0 to " + std::to_string(robots - 1) + ")");
  if (layout && !local_estimates &&
      std::find(layout->panels.begin(), layout->panels.end(), render::Panel::Local) != layout->panels.end())
    throw InputError("layout: the `local` panel shows one robot's own estimate, which estimator '" + estimator +
                     "' does not make (it would say \"no data\"): choose a distributed estimator (consensus or "
                     "local-kde), or leave the panel out");
}

RecorderOptions RecorderOptions::of(const ScenarioConfig& config) {
  return RecorderOptions{config.params<OutputParams>(), config.params<RenderParams>(), config.params<EvaluationParams>(),
                         formatConfigJson(config)};
}

std::string outputDirectory(const ScenarioConfig& config) {
  const std::string& out = config.params<OutputParams>().out_dir;
  return out.empty() ? "out/" + config.scenario : out;
}

void registerOutputSections(PartRegistry& registry) {
  SectionRegistration outputs;
  outputs.heading = "outputs";
  outputs.params<OutputParams>()
      .text("out", "output directory (default out/<scenario>)", &OutputParams::out_dir, "a directory path", true)
      .number("sample-interval", "s", "metrics/trajectory/fields sampling period", &OutputParams::sample_interval_s,
              Range::positive())
      .flag("trajectory", "write trajectory.csv (t,id,x,y,vx,vy)", &OutputParams::trajectory)
      .flag("fields", "write fields/*.npy (p_hat, p_star, vx, vy)", &OutputParams::fields)
      .flag("replay", "write replay/ for the browser viewer (view DIR; docs/viewer.md)", &OutputParams::replay)
      .flag("quiet", "no progress line", &OutputParams::quiet);
  // Samples are taken at the end of a control period: a finer clock cannot be honoured, and would
  // quietly become something else.
  outputs.validate = [](const SectionCheck& check) {
    const OutputParams& o = check.params<OutputParams>();
    const ModelSpec& m = check.model;
    if (o.sample_interval_s < m.dt_s * (1.0 - 1e-9))
      throw InputError("sample-interval = " + formatDouble(o.sample_interval_s) +
                       " s is shorter than the control period dt = " + formatDouble(m.dt_s) +
                       " s: samples are taken once per period at most; use sample-interval >= dt");
    if (const std::string late = offControlPeriod("sample-interval", o.sample_interval_s, m.dt_s); !late.empty())
      check.warnings.push_back(late + ", and each later sample at the first period at or after its multiple of " +
                               formatDouble(o.sample_interval_s) + " s, so samples are unevenly spaced; the t column "
                               "of metrics.csv (and fields/t.npy) holds the actual times");
    if (o.trajectory && static_cast<double>(m.robots) * m.duration_s / o.sample_interval_s > 2e9)
      check.warnings.push_back("trajectory.csv will hold more than 2e9 rows");
  };
  registry.add(std::move(outputs));

  SectionRegistration rendering;
  rendering.heading = "rendering (frames, video, figure)";
  ParameterSpec size;
  size.name = "size";
  size.unit = "px";
  size.help = "frame size WxH";
  size.allowed = "WxH with even integers in [16, 7680]";
  size.parse = [allowed = size.allowed](ScenarioConfig& c, const std::string& text) {
    const auto [w, h] = parseIntegerPair(text, 16, 7680, allowed);
    if (w % 2 != 0 || h % 2 != 0) throw InputError("odd size (H.264 needs even); allowed: " + allowed);
    c.params<RenderParams>().frame_width_px = w;
    c.params<RenderParams>().frame_height_px = h;
  };
  size.format = [](const ScenarioConfig& c) {
    const RenderParams& r = c.params<RenderParams>();
    return quoteToml(std::to_string(r.frame_width_px) + "x" + std::to_string(r.frame_height_px));
  };
  ParameterSpec layout = textParameter(
      "layout", "frame panels: auto (arranged to fill the frame), auto:PANELS, focus:PANELS, or rows like "
      "swarm,density/target,field ('/' starts a row)", sectionField(&RenderParams::layout),
      "auto, auto:PANELS, focus:PANELS or PANELS[/PANELS...]; panels swarm, density, target, field, local", false);
  layout.parse = [](ScenarioConfig& c, const std::string& text) {
    render::parseLayout(text);  // throws InputError naming the bad panel
    c.params<RenderParams>().layout = trim(text);
  };
  ParameterSpec figure;
  figure.name = "figure-times";
  figure.unit = "s";
  figure.help = "times of the Fig. 2-style snapshot figure, e.g. 0,2,5,20";
  figure.allowed = "comma-separated non-negative times";
  figure.parse = [allowed = figure.allowed](ScenarioConfig& c, const std::string& text) {
    std::vector<double> times = parseNumberList(text, Range::nonNegative(), allowed);
    std::sort(times.begin(), times.end());
    c.params<RenderParams>().figure_times_s = times;
  };
  figure.format = [](const ScenarioConfig& c) {
    std::string text;
    for (double t : c.params<RenderParams>().figure_times_s) text += (text.empty() ? "" : ",") + formatDouble(t);
    return quoteToml(text);
  };
  ParameterSpec rows = textParameter("figure-rows", "rows of figure.png: swarm, density, target, field, error",
                                     sectionField(&RenderParams::figure_rows),
                                     "comma-separated rows swarm, density, target, field, error", false);
  rows.parse = [](ScenarioConfig& c, const std::string& text) {
    render::parseFigureRows(text);
    c.params<RenderParams>().figure_rows = trim(text);
  };
  rendering.params<RenderParams>()
      .flag("frames", "write frames/frame_%06d.png", &RenderParams::frames)
      .flag("video", "write video.mp4 (needs ffmpeg)", &RenderParams::video)
      .number("fps", "1/s", "frames per simulated second", &RenderParams::fps, Range{0, 1000, true, false, false})
      .add(std::move(size))
      .add(std::move(layout))
      .number("arrow-scale", "m/s",
              "field speed drawn one arrow step long in frames and the figure; 0 = the speed limit in frames "
              "(the first frame's field if unlimited), the run's median in the figure",
              &RenderParams::arrow_scale_m_per_s, Range::nonNegative())
      .add(std::move(figure))
      .add(std::move(rows))
      .flag("comm-graph-overlay", "draw the communication graph over the swarm panel (distributed estimators)",
            &RenderParams::comm_graph_overlay)
      .integer("local-robot", "", "the robot whose own estimate the `local` panel shows", &RenderParams::local_robot, 0,
               2'000'000'000);
  // Frames and figures are taken at the end of a control period too.
  rendering.validate = [](const SectionCheck& check) {
    const RenderParams& r = check.params<RenderParams>();
    const ModelSpec& m = check.model;
    const bool local_estimates = PartRegistry::instance().estimator(m.parts.estimator).traits.local_estimates;
    checkPanels(r.frames || r.video ? std::optional(render::parseLayout(r.layout)) : std::nullopt, r.local_robot,
                m.robots, local_estimates, m.parts.estimator);
    if ((r.frames || r.video) && r.fps * m.dt_s > 1.0 + 1e-9)
      throw InputError("fps = " + formatDouble(r.fps) + " 1/s: frames are taken once per control period at most, so " +
                       formatDouble(1.0 / m.dt_s) + " per simulated second with dt = " + formatDouble(m.dt_s) +
                       " s (a video at " + formatDouble(r.fps) + " fps would play too fast); use fps <= 1/dt");
    if ((r.frames || r.video) && r.fps * m.dt_s <= 1.0 + 1e-9)
      if (const std::string late = offControlPeriod("the frame interval 1 / fps", 1.0 / r.fps, m.dt_s); !late.empty())
        check.warnings.push_back(late + ", and frame k at the first period at or after k / fps, so frames are up to dt "
                                 "late and unevenly spaced (a jerky video); an fps that divides 1 / dt = " +
                                 formatDouble(1.0 / m.dt_s) + " gives evenly spaced frames");
    for (const double t : r.figure_times_s) {
      if (t > m.duration_s + 1e-9 * m.dt_s)
        throw InputError("figure-times: " + formatDouble(t) + " s is after the end of the run (duration = " +
                         formatDouble(m.duration_s) + " s)");
      if (const std::string late = offControlPeriod("figure-times: a snapshot", t, m.dt_s); !late.empty())
        check.warnings.push_back(late + "; its column is labelled with that time");
    }
  };
  registry.add(std::move(rendering));
}

}  // namespace swarm::scenario
