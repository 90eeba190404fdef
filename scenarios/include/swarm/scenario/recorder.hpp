// Everything a run writes beside the loop: metrics.csv (the common columns and each part's own),
// trajectory.csv, fields/*.npy, frames and video, error.png, figure.png, and summary.json; and the
// sections that say what to write (outputs, rendering). A custom main that drives a Simulation itself
// uses it as runScenario does:
//   RunRecorder recorder(RecorderOptions::of(config), simulation, dir);
//   recorder.observe();                          // after construction
//   while (...) { simulation.advance(); recorder.observe(); }
//   recorder.finish();                           // also after an interrupt
//   summaryJson(...);                            // only for a run that ended cleanly
#pragma once

#include <swarm/render/frame_output.hpp>
#include <swarm/render/snapshot.hpp>
#include <swarm/scenario/config.hpp>
#include <swarm/scenario/evaluation.hpp>
#include <swarm/scenario/outputs.hpp>
#include <swarm/scenario/replay.hpp>
#include <swarm/scenario/simulation.hpp>

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace swarm::scenario {

// outputs: what a run writes beside metrics.csv and summary.json, and where.
struct OutputParams {
  std::string out_dir;             // empty = out/<scenario>
  double sample_interval_s = 0.1;  // metrics / trajectory / fields sampling period
  bool trajectory = false;
  bool fields = false;
  bool replay = false;             // replay/ for the browser viewer (replay.hpp)
  bool quiet = false;              // no progress line
};

// rendering: frames, video and the snapshot figure.
struct RenderParams {
  bool frames = false;
  bool video = false;
  double fps = 30.0;                   // frames per simulated second
  int frame_width_px = 1920;
  int frame_height_px = 1080;
  std::string layout = "auto";         // panels arranged to fill the frame's aspect ratio (render/layout.hpp)
  double arrow_scale_m_per_s = 0.0;    // the field speed drawn one arrow step long; 0 = the speed limit in
                                       // frames, the run's median in the figure
  std::vector<double> figure_times_s;  // empty = no figure
  std::string figure_rows = "swarm,density,field";  // rows of the figure: swarm, density, target, field, error
  bool comm_graph_overlay = true;      // draw the communication graph over the swarm (distributed estimators)
  int local_robot = 0;                 // whose own estimate the `local` panel shows
};

// What a recorder writes: its sections of a configuration.
struct RecorderOptions {
  OutputParams outputs;
  RenderParams render;
  EvaluationParams evaluation;
  std::string parameters_json;  // every parameter (formatConfigJson), for summary.json and the replay
  static RecorderOptions of(const ScenarioConfig& config);
};

// The panels a run can fill: local-robot names one of its robots, and the `local` panel of a layout
// (null: no frames) needs an estimator with each robot's own estimate. InputError otherwise.
void checkPanels(const std::optional<render::Layout>& layout, int local_robot, int robots, bool local_estimates,
                 const std::string& estimator);

// The output directory of a run: `out`, else out/<scenario>.
std::string outputDirectory(const ScenarioConfig& config);

class RunRecorder {
 public:
  // Opens the stream outputs in dir (which must exist). Throws on an unwritable file.
  RunRecorder(const RecorderOptions& options, const Simulation& simulation, const std::string& dir);

  // Called after construction and after every control period: samples, frames and figure
  // snapshots when their times come; flushes the streams at least once per simulated second.
  void observe();
  // Closes the streams and writes the whole-file outputs (error plot, figure). Safe after an interrupt.
  void finish();

  std::size_t framesWritten() const { return frames_ ? frames_->framesWritten() : 0; }
  const std::vector<double>& sampleTimes() const { return sample_times_; }
  const std::vector<double>& sampleErrors() const { return sample_errors_; }
  RunHistory history() const { return RunHistory{sample_times_, sample_errors_}; }
  // The estimator-independent metrics (null with evaluation-metrics = false).
  const EvaluationMetrics* evaluation() const { return evaluation_.get(); }
  // The replay's writer (null without --replay).
  const ReplayWriter* replay() const { return replay_.get(); }
  // Contacts and deepest overlap of the last sample: by position with the evaluation metrics on,
  // else Box2D's contact list.
  const engine::ContactStats& lastContacts() const { return last_contacts_; }

  // The figure's and the frames' snapshot of the simulation now (copied out of its state).
  static render::Snapshot snapshot(const Simulation& simulation, const RenderParams& render);
  // The metrics.csv columns (the common ones, the evaluation metrics', then each part's own) and
  // their values now, one per column (what a sample writes; Python's Simulation.metrics()).
  // evaluation (null: off) is sampled; its position-based contacts replace Box2D's in contacts and
  // max_overlap.
  static std::vector<std::string> metricsColumns(const Simulation& simulation,
                                                 const EvaluationMetrics* evaluation = nullptr);
  static void metricsValues(const Simulation& simulation, EvaluationMetrics* evaluation, double* one_per_column);

 private:
  void recordSample();
  void flushStreams();
  void writeGridGeometry();

  RecorderOptions options_;
  const Simulation& simulation_;
  std::string dir_;
  CheckedFile metrics_, trajectory_;
  NpyStackWriter p_hat_, p_star_, vx_, vy_;
  std::optional<render::FrameOutput> frames_;
  std::vector<render::Snapshot> figure_snapshots_;
  std::vector<double> sample_times_, sample_errors_;
  std::vector<double> values_;  // one per metricsColumns() column, reused at every sample
  std::unique_ptr<EvaluationMetrics> evaluation_;
  std::unique_ptr<ReplayWriter> replay_;
  engine::ContactStats last_contacts_;
  std::vector<double> arrow_speeds_;  // the field's one-frame arrow scale at every sample (the figure's)
  std::size_t next_figure_ = 0;
  bool trajectory_headings_ = false;  // the theta column
  double next_sample_s_ = 0.0, next_frame_s_ = 0.0, next_flush_s_ = 1.0;
};

// What summary.json records of a run beside the simulation's own state.
struct RunOutcome {
  std::string scenario;
  bool interrupted = false;
  double l2_initial = 0.0;
  double wall_seconds = 0.0;
  double outputs_seconds = 0.0;  // time spent writing outputs during the loop
  bool stopped_mid_period = false;  // an interrupt abandoned the last control period midway
};

// summary.json's text: the outcome, the final figures, the profile, every parameter of `config`,
// each part's own keys (target schedule, behaviours) and the warnings.
std::string summaryJson(const RunOutcome& outcome, const ScenarioConfig& config, const Simulation& simulation,
                        const RunRecorder& recorder);

}  // namespace swarm::scenario
