// What the extension's files share: the configuration handle, Python values as parameter text, and
// one rendered frame as a NumPy array. module.cpp binds the simulation, env.cpp the learning
// environment, plots.cpp line charts.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <swarm/render/renderer.hpp>
#include <swarm/scenario/config.hpp>
#include <swarm/scenario/simulation.hpp>

#include <memory>
#include <string>

namespace swarm::python {

struct ConfigHandle {
  scenario::ScenarioConfig config;
  // A configuration with the defaults of a built-in scenario (InputError listing them when unknown).
  static ConfigHandle of(const std::string& scenario);
};

// A number, string, bool or list as the text a parameter parses (InputError for other types).
std::string toText(const pybind11::handle& value);

// A parameter's row of sf.parameters() and the environment's table: name, unit, help, allowed,
// section and its default's text.
pybind11::dict parameterRow(const scenario::ParameterSpec& spec, const scenario::ScenarioConfig& defaults);

// One frame of the renderer (made or resized in `renderer`) as an H x W x 3 uint8 array.
pybind11::array renderFrame(std::unique_ptr<render::Renderer>& renderer, const scenario::Simulation& simulation,
                            const scenario::ScenarioConfig& config, const std::string& layout, int width, int height);

// Binds the learning environment (swarmfield.env, VectorEnv; env.cpp) and line charts (plots.cpp).
void bindLearning(pybind11::module_& m);
void bindPlots(pybind11::module_& m);

}  // namespace swarm::python
