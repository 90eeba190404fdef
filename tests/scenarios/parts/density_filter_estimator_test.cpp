// estimator density-filter (scenarios/parts/density_filter_estimator.cpp) against its paper's claim
// (Zheng, Han & Lin, arXiv 2009.05366): with few robots its estimate is closer to the true density
// than the raw KDE of the same robots. The true density is the KDE of 100,000 robots, at the same
// bandwidth, started from the same initial density and moved by the same plant.
#include "part_test_support.hpp"

#include <swarm/common/hash.hpp>
#include "../sections.hpp"

#include <gtest/gtest.h>

#include "../../common/input_error_text.hpp"

#include <cmath>
#include <vector>

namespace swarm::scenario {
namespace {

// No control: the robots diffuse out of two blobs, and the filter's model (diffusion at sigma) is the
// plant's. Its error is then the estimate's alone.
ScenarioConfig diffusingBlobs(int robots, const std::string& estimator) {
  ScenarioConfig c;
  setParameters(c, {{"controller", "none"},
                    {"plant", "ideal"},
                    {"robots", std::to_string(robots)},
                    {"sigma", "0.001"},
                    {"initial", "two-blobs"},
                    {"estimator", estimator},
                    {"filter-gain", "1"},
                    {"duration", "8"},
                    {"quiet", "true"}});
  return c;
}

TEST(DensityFilterEstimator, IsCloserToTheTrueDensityThanTheRawKdeWithFewRobots) {
  Simulation reference(diffusingBlobs(100000, "kde"));
  Simulation kde(diffusingBlobs(256, "kde"));
  Simulation filter(diffusingBlobs(256, "density-filter"));
  const double cell_area = reference.model().grid.cellArea();
  double kde_error = 0.0, filter_error = 0.0;
  int samples = 0;
  const std::int64_t periods = reference.model().controlPeriods();
  for (std::int64_t k = 1; k <= periods; ++k) {
    reference.advance();
    kde.advance();
    filter.advance();
    ASSERT_EQ(hashArray(kde.state().positions_m), hashArray(filter.state().positions_m))
        << "the estimate must not move robots that no law steers";
    if (kde.state().time_s < 2.0) continue;  // the filter's memory (1 / gain) filled
    const GridField& truth = reference.state().p_hat;
    kde_error += std::sqrt((kde.state().p_hat - truth).squaredNorm() * cell_area);
    filter_error += std::sqrt((filter.state().p_hat - truth).squaredNorm() * cell_area);
    ++samples;
  }
  kde_error /= samples;
  filter_error /= samples;
  RecordProperty("l2_kde", std::to_string(kde_error));
  RecordProperty("l2_density_filter", std::to_string(filter_error));
  EXPECT_LT(filter_error, 0.8 * kde_error) << "filter " << filter_error << " against the raw KDE " << kde_error;
}

TEST(DensityFilterEstimator, ReportsItsModelAndRefusesAnUnlimitedField) {
  ScenarioConfig c = diffusingBlobs(64, "density-filter");
  Simulation simulation(c);
  for (int k = 0; k < 5; ++k) simulation.advance();
  const std::string summary = test::partSummaries(simulation);
  EXPECT_NEAR(*findJsonNumber(summary, "gain_per_s"), 1.0, 0.0);
  EXPECT_NEAR(*findJsonNumber(summary, "sigma_m2_per_s"), 0.001, 0.0);
  EXPECT_GE(*findJsonNumber(summary, "substeps_per_period_mean"), 1.0);
  setParameters(c, {{"max-speed", "inf"}});
  const std::string error = swarm::test::inputErrorText([&] { Simulation s(c); });
  EXPECT_NE(error.find("density-filter needs a finite max-speed"), std::string::npos) << error;
  EXPECT_NE(swarm::test::inputErrorText([&] { setParameter(c, "filter-gain", "-1", "test"); }).find("filter-gain"),
            std::string::npos);
}

}  // namespace
}  // namespace swarm::scenario
