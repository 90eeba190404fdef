// The communication graph of a swarm and dynamic average consensus over it.
//
// Robot i hears robot j when |x_i - x_j| < radius (and, optionally, no obstacle blocks the line of
// sight). The graph is rebuilt every control period in O(N) on average from a cell list with cells
// of at least one radius, each close pair found once, stored as compressed rows (each robot's
// neighbours in a fixed order that depends on the positions only), so sums over neighbours run in a
// fixed order whatever the thread count.
//
// One consensus round is a sparse (graph) times dense (robots x coefficients) product:
//   x_i <- x_i + sum_{j in N_i, link up} w_ij (x_j - x_i)
// with symmetric weights, so the sum over robots is kept and every x_i tends to the average.
// Weights: uniform (w_ij = step; stable when step < 1 / max degree, by Gershgorin: every weight of
// W = I - step L is >= 0), or Metropolis (w_ij = 1 / (1 + max(d_i, d_j)): stable on any graph and
// local, each robot needs only its neighbours' degrees). A link is lost for a round with probability
// `loss` in both directions (the sum is kept), drawn from a counter-based hash of (seed, round, i, j):
// the same links fail whatever thread computes them.
#pragma once

#include <swarm/common/cell_list.hpp>
#include <swarm/common/types.hpp>
#include <swarm/control/cosine_basis.hpp>

#include <cstdint>
#include <functional>
#include <vector>

namespace swarm::control {

struct CommGraphStats {
  double degree_mean = 0.0;
  int degree_min = 0, degree_max = 0;
  int components = 0;       // connected components (isolated robots count as one each)
  std::int64_t links = 0;   // undirected links
};

class CommGraph {
 public:
  // max_robots: the most robots build() is called with; expected_max_degree: capacity reserved per
  // robot so that a denser graph than ever seen is the only thing that allocates.
  CommGraph(double width_m, double height_m, double radius_m, int max_robots, int expected_max_degree);

  // blocked(i, j) (optional) is asked once per pair within the radius, i < j: true = no link.
  void build(const PointArray& positions_m, const std::function<bool(int, int)>* blocked = nullptr);

  double radius() const { return radius_m_; }
  int robots() const { return robots_; }
  int degree(int i) const { return offsets_[static_cast<std::size_t>(i) + 1] - offsets_[static_cast<std::size_t>(i)]; }
  // Where robot i's neighbours start in the concatenated lists (offset(robots()) = directed links).
  int offset(int i) const { return offsets_[static_cast<std::size_t>(i)]; }
  const int* neighboursOf(int i) const { return neighbours_.data() + offsets_[static_cast<std::size_t>(i)]; }
  int maxDegree() const { return stats_.degree_max; }
  // Degrees and links, and the components (counted on the first call after a build).
  const CommGraphStats& stats() const {
    if (!components_counted_) countComponents();
    return stats_;
  }
  // Component label per robot (0 .. components - 1, in order of their smallest robot).
  const std::vector<int>& componentOf() const {
    if (!components_counted_) countComponents();
    return component_;
  }

 private:
  void computeStats();
  void countComponents() const;
  int find(int i) const;

  double radius_m_;
  int robots_ = 0;
  CellList cells_;
  std::vector<int> offsets_;     // robots + 1
  std::vector<int> neighbours_;  // concatenated neighbour lists
  struct Link {
    int a, b;  // a < b
  };
  static constexpr int kBuildCellsPerChunk = 4, kBuildMaxChunks = 64;
  std::vector<std::vector<Link>> chunk_links_;  // per build chunk of cells
  std::vector<int> cursor_;      // robots: where the next neighbour of each goes, while filling
  // The components, counted when first asked (not thread-safe: one caller at a time).
  mutable std::vector<int> parent_;  // union-find
  mutable std::vector<int> component_;
  mutable CommGraphStats stats_;
  mutable bool components_counted_ = true;
};

enum class ConsensusWeights { Uniform, Metropolis };

struct ConsensusOptions {
  ConsensusWeights weights = ConsensusWeights::Metropolis;
  double step = 0.0;          // uniform weights only
  double loss = 0.0;          // probability that a link is down for one round, [0, 1)
  std::uint64_t seed = 0;     // of the losses
};

// Whether link {i, j} is down in round `round` (symmetric in i, j).
bool linkLost(const ConsensusOptions& options, std::uint64_t round, int i, int j);

// What a round needs beside the estimates, kept between rounds (it allocates only when the graph
// grows past its densest yet).
struct ConsensusScratch {
  std::vector<double> weights;  // per directed link, 0 when lost
  std::vector<double> keep;     // per robot, 1 - sum of its weights
  std::vector<double> block;    // 2 x N x 32: two column blocks of the new values
};

// One round in place: x <- W x (rows = robots, N x M; M a multiple of kConsensusColumnBlock runs
// fastest: pad with zero columns). Returns the number of messages delivered (directed).
inline constexpr int kConsensusColumnBlock = 32;
std::int64_t consensusRound(const CommGraph& graph, const ConsensusOptions& options, std::uint64_t round,
                            CoefficientMatrix& x, ConsensusScratch& scratch);

// The naive local estimate: robot i's row = the mean of the rows of i and the neighbours it hears
// this round (counted ones only, when a mask is given; a robot counted by none keeps its own row).
// Returns the messages delivered.
std::int64_t neighbourhoodMean(const CommGraph& graph, const ConsensusOptions& options, std::uint64_t round,
                               const CoefficientMatrix& own, const std::vector<unsigned char>* counted,
                               CoefficientMatrix& out);

}  // namespace swarm::control
