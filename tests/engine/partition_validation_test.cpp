// Validation of the partitioned world against the single world (docs/engine.md, "Partitioned
// world: validation"): over several seeds, free diffusion, contact counts and the overlap
// distribution at the cut and away from it must agree within their seed-to-seed spread. Long
// runs: the sanitizer suite skips them (scripts/test --sanitize excludes PartitionValidation).
// SWARM_TEST_MARGIN and SWARM_TEST_DEPTH (diameters) override the ghost margin and the depth of the
// dynamic ghost layer: the experiment behind the default layout (docs/engine.md).
#include "engine_test_support.hpp"

#include <swarm/common/spatial_hash.hpp>
#include <swarm/engine/partitioned_world.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

namespace swarm::engine {
namespace {

using testing::sameRobots;
using testing::Tracked;
using testing::velocitiesToward;

struct Spread {
  double mean = 0.0, std = 0.0;
  int n = 0;
};

Spread spreadOf(const std::vector<double>& values) {
  Spread s;
  s.n = static_cast<int>(values.size());
  for (double v : values) s.mean += v / s.n;
  for (double v : values) s.std += (v - s.mean) * (v - s.mean) / std::max(1, s.n - 1);
  s.std = std::sqrt(s.std);
  return s;
}

// Agreement of two sets of seeds: the difference of the means within 3 standard errors of it
// (fixed seeds, so the verdict is deterministic), printed in units of the seed-to-seed spread.
void expectAgree(const char* what, const std::vector<double>& single, const std::vector<double>& parts,
                 double absolute_floor = 0.0) {
  const Spread a = spreadOf(single), b = spreadOf(parts);
  const double standard_error = std::sqrt(a.std * a.std / a.n + b.std * b.std / b.n);
  const double spread = std::max(a.std, b.std);
  std::printf("  %-34s one world %.4g +- %.2g, two strips %.4g +- %.2g: difference %.2f spreads\n", what, a.mean,
              a.std, b.mean, b.std, spread > 0 ? std::abs(a.mean - b.mean) / spread : 0.0);
  EXPECT_LE(std::abs(a.mean - b.mean), 3.0 * standard_error + absolute_floor) << what;
}

PartitionOptions twoStrips(GhostMode ghosts = GhostMode::Dynamic) {
  PartitionOptions o;
  o.regions = 2;
  o.ghosts = ghosts;
  o.rebalance_threshold = 1e9;  // the cut stays where the uniform start put it (x ~ 0.5 of the arena)
  if (const char* m = std::getenv("SWARM_TEST_MARGIN")) o.margin_diameters = std::atof(m);
  if (const char* m = std::getenv("SWARM_TEST_DEPTH")) o.dynamic_depth_diameters = std::atof(m);
  return o;
}

// ---------------------------------------------------------------------------------------------
// Free diffusion: sparse robots held at v_ref = 0 (as WorldDiffusion), many of them near the cut.

template <class WorldT, class... Extra>
double diffusionRatio(std::uint64_t seed, Extra&&... extra) {
  const int n = 1000;
  const double sigma = 1e-4, h = 0.002;
  WorldDescription d = sameRobots(n, 0.002, 0.02, {2.0, 2.0});
  d.noise.sigma_m2_per_s = sigma;
  Rng rng(seed);
  const PointArray start = sampleRobotPositions(
      d, [](const Vec2& p) { return (p.array() > 0.3).all() && (p.array() < 1.7).all() ? 1.0 : 0.0; }, rng);
  Tracked<WorldT> t(d, start, seed + 100, {20.0, 0.0}, std::numeric_limits<double>::infinity(),
                    std::forward<Extra>(extra)...);
  const PointArray hold = PointArray::Zero(n, 2);
  for (int k = 0; k < 250; ++k) t.substep(hold, h);
  const PointArray origin = t.world.positions();
  const int measured = 1250;  // 2.5 s: bias ~ -1/(kp t) = -2%
  for (int k = 0; k < measured; ++k) t.substep(hold, h);
  return (t.world.positions() - origin).rowwise().squaredNorm().mean() / (4.0 * sigma * measured * h);
}

TEST(PartitionValidation, FreeRobotsDiffuseAsInOneWorld) {
  std::vector<double> single, parts;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    single.push_back(diffusionRatio<World>(seed));
    parts.push_back(diffusionRatio<PartitionedWorld>(seed, twoStrips()));
  }
  std::printf("free diffusion, MSD / (4 sigma t), 5 seeds:\n");
  expectAgree("MSD / (4 sigma t)", single, parts);
  EXPECT_NEAR(spreadOf(parts).mean, 1.0, 0.05);
}

// ---------------------------------------------------------------------------------------------
// A dense crowd pushed across the cut: 1,000 robots of the transport scenario (r = 5 mm, 10 g,
// sigma 5e-4, kp 20, 5 ms substeps, 0.2 m/s) driven to (0.6, 0.5) for 3 s, so the packed crowd
// sits on the cut at x ~ 0.5 and robots keep crossing it. Every touching pair of every substep of
// the last 1.5 s, classified by its midpoint: border (within 2 diameters of the cut) or interior.

struct CrowdFigures {
  double border_contacts = 0, interior_contacts = 0;  // touching pairs per substep
  double border_mean = 0, interior_mean = 0;          // mean overlap / r
  double border_p99 = 0, interior_p99 = 0;
  double worst = 0;                                   // largest overlap / r of any pair, any substep
  double migrations_per_s = 0;
};

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const auto nth = v.begin() + static_cast<std::ptrdiff_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), nth, v.end());
  return *nth;
}

template <class WorldT, class... Extra>
CrowdFigures crowdAcrossTheCut(std::uint64_t seed, double cut_x, Extra&&... extra) {
  const int n = 1000;
  const double r = 0.005, h = 0.005;
  WorldDescription d = sameRobots(n, r, 0.01);
  d.noise.sigma_m2_per_s = 5e-4;
  Rng rng(seed);
  const PointArray start = sampleRobotPositions(d, {}, rng);
  Tracked<WorldT> t(d, start, seed + 7, {20.0, 0.0}, 50.0, std::forward<Extra>(extra)...);
  PointArray v_ref(n, 2);
  SpatialHash hash(2 * r, n);
  std::vector<double> border, interior;
  const int substeps = 600, measured_from = 300;
  double worst = 0.0;
  for (int k = 0; k < substeps; ++k) {
    velocitiesToward(t.world.positions(), {0.6, 0.5}, 0.2, 0.05, v_ref);
    t.substep(v_ref, h);
    const PointArray& p = t.world.positions();
    hash.rebuild(p);
    for (int i = 0; i < n; ++i)
      hash.forEachWithin(p, p(i, 0), p(i, 1), 2 * r, i, [&](int j, double, double, double d2) {
        if (j < i) return;
        const double overlap = (2 * r - std::sqrt(d2)) / r;
        worst = std::max(worst, overlap);
        if (k < measured_from) return;
        (std::abs(0.5 * (p(i, 0) + p(j, 0)) - cut_x) < 4 * r ? border : interior).push_back(overlap);
      });
  }
  CrowdFigures f;
  const double samples = substeps - measured_from;
  f.border_contacts = border.size() / samples;
  f.interior_contacts = interior.size() / samples;
  for (double o : border) f.border_mean += o / border.size();
  for (double o : interior) f.interior_mean += o / interior.size();
  f.border_p99 = quantile(border, 0.99);
  f.interior_p99 = quantile(interior, 0.99);
  f.worst = worst;
  if constexpr (std::is_same_v<WorldT, PartitionedWorld>)
    f.migrations_per_s = t.world.stats().migrations / (substeps * h);
  return f;
}

// The cut of two strips balanced on this uniform start (the same start for both worlds).
double initialCut(std::uint64_t seed) {
  const WorldDescription d = sameRobots(1000, 0.005, 0.01);
  Rng rng(seed);
  return PartitionedWorld(d, sampleRobotPositions(d, {}, rng), 1, twoStrips()).stats().cuts_m.at(0);
}

TEST(PartitionValidation, DenseCrowdAcrossTheCutOverlapsAsInOneWorld) {
  std::vector<CrowdFigures> single, dynamic, kinematic;
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    const double cut = initialCut(seed);
    single.push_back(crowdAcrossTheCut<World>(seed, cut));
    dynamic.push_back(crowdAcrossTheCut<PartitionedWorld>(seed, cut, twoStrips()));
    kinematic.push_back(crowdAcrossTheCut<PartitionedWorld>(seed, cut, twoStrips(GhostMode::Kinematic)));
  }
  const auto column = [](const std::vector<CrowdFigures>& runs, double CrowdFigures::*field) {
    std::vector<double> v;
    for (const CrowdFigures& f : runs) v.push_back(f.*field);
    return v;
  };
  std::printf("dense crowd across the cut, 4 seeds (overlaps in radii):\n");
  const struct {
    const char* name;
    double CrowdFigures::*field;
  } rows[] = {{"contacts per substep, border", &CrowdFigures::border_contacts},
              {"contacts per substep, interior", &CrowdFigures::interior_contacts},
              {"mean overlap, border", &CrowdFigures::border_mean},
              {"mean overlap, interior", &CrowdFigures::interior_mean},
              {"p99 overlap, border", &CrowdFigures::border_p99},
              {"p99 overlap, interior", &CrowdFigures::interior_p99},
              {"max overlap, any substep", &CrowdFigures::worst}};
  for (const auto& row : rows) expectAgree(row.name, column(single, row.field), column(dynamic, row.field));
  std::printf("kinematic ghosts (reported, not required to agree):\n");
  for (const auto& row : rows) {
    const Spread k = spreadOf(column(kinematic, row.field)), s = spreadOf(column(single, row.field));
    std::printf("  %-34s %.4g +- %.2g (one world %.4g)\n", row.name, k.mean, k.std, s.mean);
  }
  std::printf("migrations per second across the cut: %.1f (dynamic), %.1f (kinematic)\n",
              spreadOf(column(dynamic, &CrowdFigures::migrations_per_s)).mean,
              spreadOf(column(kinematic, &CrowdFigures::migrations_per_s)).mean);
  for (const CrowdFigures& f : dynamic) {
    EXPECT_LT(f.worst, 1.0);  // nobody passed through anybody: centres never closer than one radius
    EXPECT_GT(f.border_contacts, 20);  // the crowd is on the cut
  }
}

}  // namespace
}  // namespace swarm::engine
