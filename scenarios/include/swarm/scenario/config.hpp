// The scenario description: every parameter of a run, in SI units, validated once and then
// immutable (the mjModel half; the changing half is SimulationState in simulation.hpp).
#pragma once

#include <swarm/common/types.hpp>

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace swarm::scenario {

enum class PhysicsMode { Box2d, Ideal };
enum class ControllerMode { Feedback, None };
enum class FailMode { Obstacle, Vanish };  // failed robots: static and still estimated / static and not estimated

struct ScenarioConfig {
  std::string scenario = "transport";  // executable name, used for the default output directory

  // Swarm
  int robots = 1024;                   // N
  double radius_m = 0.005;             // robot disc radius
  double mass_kg = 0.01;               // robot mass
  double friction = 0.3;               // Coulomb coefficient (robot-robot and robot-wall)
  double restitution = 0.1;            // dimensionless, [0, 1]
  std::string initial = "uniform";     // initial distribution, target-spec grammar
  // Second robot type (mixed swarms): a fraction_b of the robots has radius_b_m and mass_b_kg.
  double radius_b_m = 0.01;
  double mass_b_kg = 0.04;
  double fraction_b = 0.0;             // [0, 1]; 0 = one type

  // Arena
  double arena_width_m = 1.0;
  double arena_height_m = 1.0;
  std::string obstacle_layout = "none";  // none | gap-wall | pillars (used when the scenario has no own obstacles)
  double gap_width_m = 0.06;           // width of each gap of the gap-wall

  // Time
  double duration_s = 30.0;            // simulated time
  double dt_s = 0.02;                  // control period
  int substeps = 4;                    // physics substeps per control period (tracker rate)
  double sample_interval_s = 0.1;      // metrics / trajectory / fields sampling period
  std::uint64_t seed = 1;

  // Controller (the paper's law)
  PhysicsMode physics = PhysicsMode::Box2d;
  ControllerMode controller = ControllerMode::Feedback;
  double alpha_m2_per_s = 0.03;
  double sigma_m2_per_s = 0.0005;
  double bandwidth_m = 0.045;          // KDE bandwidth h
  int grid_nx = 64;
  int grid_ny = 64;
  double max_speed_m_per_s = 0.5;      // speed limit on velocity targets (inf allowed)
  std::string target = "two-blobs";    // p_star spec
  double target_smoothing_m = 0.02;    // Gaussian blur std applied to the target
  double target_floor = 0.01;          // floor, as a fraction of the uniform density
  bool feasible_target = false;        // cap p_star at the disc packing limit (control/packing.hpp)
  std::string targets;                 // relay: "SPEC@T0,SPEC@T1,..." (T0 = 0, ascending); empty = `target`
  double moving_blob_period_s = 0.0;   // > 0: the target is a blob circling the arena once per period
  double moving_blob_std_m = 0.08;     // the moving blob's Gaussian std

  // Failures: fail_fraction of the robots stop responding at fail_time_s.
  double fail_fraction = 0.0;          // [0, 1]
  double fail_time_s = 10.0;
  FailMode fail_mode = FailMode::Obstacle;

  // PD velocity tracker and Box2D solver
  double kp_per_s = 20.0;
  double kd = 0.0;
  double max_accel_m_per_s2 = 50.0;    // force limit = mass * max_accel
  int velocity_iterations = 8;
  int position_iterations = 3;

  // Outputs
  std::string out_dir;                 // empty = out/<scenario>
  bool trajectory = false;
  bool fields = false;
  bool frames = false;
  bool video = false;
  double fps = 30.0;                   // frames per simulated second
  int frame_width_px = 1920;
  int frame_height_px = 1080;
  std::string layout = "swarm,field/density,target";  // 2 x 2 suits 16:9 frames
  std::vector<double> figure_times_s;  // empty = no figure
  bool quiet = false;

  double substepSeconds() const { return dt_s / substeps; }
  std::string outputDirectory() const { return out_dir.empty() ? "out/" + scenario : out_dir; }
};

// One parameter: its flag / TOML key, unit, allowed range and how to read and print it.
struct ParameterSpec {
  std::string name;   // flag without dashes, also the TOML key and the --set key
  std::string unit;   // "" for dimensionless
  std::string help;
  std::string allowed;  // the allowed values, as printed in errors
  bool is_switch = false;  // a flag without value (true when given)
  // Parses text into the config; throws InputError("... allowed ...") without the key (added by the caller).
  std::function<void(ScenarioConfig&, const std::string&)> parse;
  // The value as a TOML literal.
  std::function<std::string(const ScenarioConfig&)> format;
};

// Every parameter, in the order they are documented and printed.
const std::vector<ParameterSpec>& parameterSpecs();

// Finds a spec by name ('_' and '-' are interchangeable). Null if unknown.
const ParameterSpec* findParameter(const std::string& name);

// "did you mean ..." text for an unknown name ("" if nothing is close).
std::string suggestParameter(const std::string& unknown_name);

// Sets one parameter from text; errors name the source (e.g. "--set" or the file), key, value, range.
void setParameter(ScenarioConfig& config, const std::string& name, const std::string& value,
                  const std::string& source);

// One entry of a relay target sequence: spec from time_s on.
struct TargetSwitch {
  std::string spec;
  double time_s = 0.0;
};

// Parses "SPEC@T,SPEC@T,..." (a spec may hold commas, e.g. cosine:1,0,0.5@10: everything up to
// the next '@' belongs to the spec). Times in s, the first 0, strictly ascending. Throws InputError.
std::vector<TargetSwitch> parseTargetSequence(const std::string& text);

// Whether robot index is of the second type: spreads round(fraction N) type-b robots evenly over
// the indices (the placement is random, so this mixes them in space too).
bool isRobotTypeB(int index, double fraction_b);
int robotsOfTypeB(int robots, double fraction_b);

// Checks relations between parameters (radius against arena, tracker stability at the substep,
// memory needed for N, ...). Throws InputError. Returns warnings to print.
std::vector<std::string> validateConfig(const ScenarioConfig& config);

// The resolved configuration as a TOML document that --config reads back.
std::string formatConfigToml(const ScenarioConfig& config);

// Applies a TOML file (flat table of parameters). Throws InputError naming the file and key.
void applyConfigFile(ScenarioConfig& config, const std::string& path);

// The same for TOML text already in memory (the fuzzer's entry point); source_name stands for the file in messages.
void applyConfigText(ScenarioConfig& config, const std::string& text, const std::string& source_name);

}  // namespace swarm::scenario
