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

// Refuses a bandwidth the reflected grid KDE cannot estimate with on this grid and arena, naming
// `parameter` and the range that works: below a quarter of a cell's larger side the kernels fall
// between cell centres along that axis (the estimate loses the swarm); above a quarter of the
// arena's smaller side the images no longer hold the kernel's mass. Every user of the kernel checks
// its bandwidth here (the estimators, the evaluation's reference). With `warnings`, a bandwidth under
// one cell is named as spiky.
void checkBandwidth(double bandwidth_m, const std::string& parameter, const ModelSpec& model,
                    std::vector<std::string>* warnings);

// checkBandwidth of the section's own bandwidth: the validate hook of the estimators built on
// makeCentralKde.
void checkCentralBandwidth(const SectionCheck& check);

void registerDensityKernelSection(PartRegistry& registry);

}  // namespace swarm::scenario
