// The density kernel: the bandwidth and method of the reflected Gaussian KDE (control/kde.hpp),
// a section shared by every estimator built on it (kde, density-filter, consensus, local-kde: each declares
// reads<DensityKernelParams>()).
#pragma once

#include <swarm/control/kde.hpp>
#include <swarm/scenario/registry.hpp>

namespace swarm::scenario {

struct DensityKernelParams {
  double bandwidth_m = 0.045;  // h
  control::KdeMethod method = control::KdeMethod::Auto;
};

// The estimator of the central supervisor with these settings on the model's grid.
control::KernelDensityEstimator makeCentralKde(const DensityKernelParams& kernel, const SimulationModel& model);

// The bandwidths a central grid KDE estimates well with this grid and arena (InputError outside,
// a warning below one cell): the validate hook of the estimators built on makeCentralKde.
void checkCentralBandwidth(const SectionCheck& check);

void registerDensityKernelSection(PartRegistry& registry);

}  // namespace swarm::scenario
