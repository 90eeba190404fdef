#include <swarm/control/comm_graph.hpp>

#include <swarm/common/format.hpp>
#include <swarm/common/parallel.hpp>
#include <swarm/common/rng.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

namespace swarm::control {

namespace {

double checkedRadius(double radius_m) {
  if (!(radius_m > 0.0) || !std::isfinite(radius_m))
    throw InputError("communication radius " + formatNumber(radius_m) + " m: must be finite and > 0");
  return radius_m;
}

}  // namespace

CommGraph::CommGraph(double width_m, double height_m, double radius_m, int max_robots, int expected_max_degree)
    : radius_m_(checkedRadius(radius_m)), cells_(width_m, height_m, radius_m, std::max(1, max_robots)) {
  // Each chunk of cells may find every link of a crowd gathered in it: reserved for its share of the
  // expected links, twice over (a denser chunk than that is the only thing that allocates).
  chunk_links_.resize(kBuildMaxChunks);
  const int chunks = chunkCount(cells_.cellCount(), kBuildCellsPerChunk, kBuildMaxChunks);
  const std::size_t links = static_cast<std::size_t>(max_robots) * static_cast<std::size_t>(std::max(1, expected_max_degree)) / 2;
  for (int c = 0; c < chunks; ++c) chunk_links_[static_cast<std::size_t>(c)].reserve(2 * links / static_cast<std::size_t>(chunks) + 16);
  offsets_.reserve(static_cast<std::size_t>(max_robots) + 1);
  cursor_.reserve(static_cast<std::size_t>(max_robots));
  neighbours_.reserve(static_cast<std::size_t>(max_robots) * static_cast<std::size_t>(std::max(1, expected_max_degree)));
  parent_.reserve(static_cast<std::size_t>(max_robots));
  component_.reserve(static_cast<std::size_t>(max_robots));
}

void CommGraph::build(const PointArray& positions_m, const std::function<bool(int, int)>* blocked) {
  robots_ = static_cast<int>(positions_m.rows());
  const int n = robots_;
  cells_.build(positions_m);
  // Fixed chunks of cells find their close pairs (each pair once) into a buffer of their own; the
  // lists are then filled from the buffers in chunk order (the same lists whatever thread found them).
  const int cells = cells_.cellCount();
  const int chunks = chunkCount(cells, kBuildCellsPerChunk, kBuildMaxChunks);
  defaultThreadPool().run(chunks, [&](int chunk) {
    std::vector<Link>& found = chunk_links_[static_cast<std::size_t>(chunk)];
    found.clear();  // keeps its capacity: grows only past the densest graph yet
    cells_.forEachPairWithin(radius_m_, static_cast<int>(static_cast<std::int64_t>(cells) * chunk / chunks),
                             static_cast<int>(static_cast<std::int64_t>(cells) * (chunk + 1) / chunks),
                             [&](int i, int j, double, double, double) {
                               const Link link{std::min(i, j), std::max(i, j)};
                               if (blocked == nullptr || !(*blocked)(link.a, link.b)) found.push_back(link);
                             });
  });
  offsets_.assign(static_cast<std::size_t>(n) + 1, 0);
  for (int chunk = 0; chunk < chunks; ++chunk)
    for (const Link& link : chunk_links_[static_cast<std::size_t>(chunk)]) {
      ++offsets_[static_cast<std::size_t>(link.a) + 1];
      ++offsets_[static_cast<std::size_t>(link.b) + 1];
    }
  for (int i = 0; i < n; ++i) offsets_[static_cast<std::size_t>(i) + 1] += offsets_[static_cast<std::size_t>(i)];
  neighbours_.resize(static_cast<std::size_t>(offsets_[static_cast<std::size_t>(n)]));
  cursor_.assign(offsets_.begin(), offsets_.end() - 1);
  for (int chunk = 0; chunk < chunks; ++chunk)
    for (const Link& link : chunk_links_[static_cast<std::size_t>(chunk)]) {
      neighbours_[static_cast<std::size_t>(cursor_[static_cast<std::size_t>(link.a)]++)] = link.b;
      neighbours_[static_cast<std::size_t>(cursor_[static_cast<std::size_t>(link.b)]++)] = link.a;
    }
  computeStats();
}

int CommGraph::find(int i) const {
  while (parent_[static_cast<std::size_t>(i)] != i) {
    parent_[static_cast<std::size_t>(i)] = parent_[static_cast<std::size_t>(parent_[static_cast<std::size_t>(i)])];
    i = parent_[static_cast<std::size_t>(i)];
  }
  return i;
}

void CommGraph::computeStats() {
  stats_ = CommGraphStats{};
  components_counted_ = false;
  if (robots_ == 0) return;
  stats_.degree_min = degree(0);
  std::int64_t directed = 0;
  for (int i = 0; i < robots_; ++i) {
    const int d = degree(i);
    directed += d;
    stats_.degree_min = std::min(stats_.degree_min, d);
    stats_.degree_max = std::max(stats_.degree_max, d);
  }
  stats_.links = directed / 2;
  stats_.degree_mean = static_cast<double>(directed) / robots_;
}

// Union-find over the links (each once, from its lower end), when first asked after a build:
// metrics want the count at sample times only, and it costs as much as finding the links.
void CommGraph::countComponents() const {
  components_counted_ = true;
  stats_.components = 0;
  parent_.resize(static_cast<std::size_t>(robots_));
  component_.assign(static_cast<std::size_t>(robots_), -1);
  for (int i = 0; i < robots_; ++i) parent_[static_cast<std::size_t>(i)] = i;
  for (int i = 0; i < robots_; ++i) {
    const int* nb = neighboursOf(i);
    for (int k = 0; k < degree(i); ++k) {
      if (nb[k] < i) continue;
      const int a = find(i), b = find(nb[k]);
      if (a != b) parent_[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);  // the smaller index is the root
    }
  }
  for (int i = 0; i < robots_; ++i) {
    const int root = find(i);
    if (component_[static_cast<std::size_t>(root)] < 0) component_[static_cast<std::size_t>(root)] = stats_.components++;
    component_[static_cast<std::size_t>(i)] = component_[static_cast<std::size_t>(root)];
  }
}

bool linkLost(const ConsensusOptions& options, std::uint64_t round, int i, int j) {
  if (options.loss <= 0.0) return false;
  const auto a = static_cast<std::uint64_t>(std::min(i, j)), b = static_cast<std::uint64_t>(std::max(i, j));
  const std::uint64_t h = Rng::streamSeed(Rng::streamSeed(options.seed ^ (round * 0x9E3779B97F4A7C15ull), a), b);
  return static_cast<double>(h >> 11) * 0x1.0p-53 < options.loss;
}

namespace {

double weight(const CommGraph& graph, const ConsensusOptions& options, int i, int j) {
  if (options.weights == ConsensusWeights::Uniform) return options.step;
  return 1.0 / (1.0 + std::max(graph.degree(i), graph.degree(j)));
}

// Robots in chunks fixed by N: each row is written by one chunk, from the other rows' old values.
constexpr int kRobotsPerChunk = 256;
// Columns in blocks: one block of every row (N x 256 bytes: 256 kB at N = 1,024) stays in a core's
// L2 cache while the rows are summed, instead of streaming whole 2-3 kB rows per neighbour.
constexpr Eigen::Index kColumnsPerBlock = kConsensusColumnBlock;

// out[c] = keep * own[c] + sum_k w[k] * rows[k][c] for c < count, neighbours in order. Cloned for
// AVX2 and dispatched at load time: the same multiplies and adds in the same order (no FMA), so the
// result is bitwise that of the SSE2 code on any machine.
__attribute__((target_clones("avx2", "default")))
void weightedSum(double keep, const double* __restrict__ own, const double* __restrict__ base, Eigen::Index stride,
                 const int* __restrict__ nb, const double* __restrict__ w, int neighbours, Eigen::Index count,
                 double* __restrict__ out) {
  double acc[kColumnsPerBlock];
  for (Eigen::Index c = 0; c < count; ++c) acc[c] = keep * own[c];
  for (int k = 0; k < neighbours; ++k) {
    const double wk = w[k];
    const double* __restrict__ row = base + static_cast<Eigen::Index>(nb[k]) * stride;
    for (Eigen::Index c = 0; c < count; ++c) acc[c] += wk * row[c];
  }
  for (Eigen::Index c = 0; c < count; ++c) out[c] = acc[c];
}

// The same for a full block of 32 columns, in eight 4-wide vectors held in registers (GCC vector
// extensions: two SSE2 halves each by default, one AVX2 register in the clone).
typedef double Vec4 __attribute__((vector_size(32)));
static_assert(kColumnsPerBlock == 32);

#define SWARM_LOAD4(v, p) std::memcpy(&(v), (p), sizeof(Vec4))
__attribute__((target_clones("avx2", "default")))
void weightedSumBlock(double keep, const double* __restrict__ own, const double* __restrict__ base, Eigen::Index stride,
                      const int* __restrict__ nb, const double* __restrict__ w, int neighbours, double* __restrict__ out) {
  Vec4 a0, a1, a2, a3, a4, a5, a6, a7;
  SWARM_LOAD4(a0, own), SWARM_LOAD4(a1, own + 4), SWARM_LOAD4(a2, own + 8), SWARM_LOAD4(a3, own + 12);
  SWARM_LOAD4(a4, own + 16), SWARM_LOAD4(a5, own + 20), SWARM_LOAD4(a6, own + 24), SWARM_LOAD4(a7, own + 28);
  a0 *= keep, a1 *= keep, a2 *= keep, a3 *= keep, a4 *= keep, a5 *= keep, a6 *= keep, a7 *= keep;
  for (int k = 0; k < neighbours; ++k) {
    const double wk = w[k];
    const double* row = base + static_cast<Eigen::Index>(nb[k]) * stride;
    Vec4 r0, r1, r2, r3, r4, r5, r6, r7;
    SWARM_LOAD4(r0, row), SWARM_LOAD4(r1, row + 4), SWARM_LOAD4(r2, row + 8), SWARM_LOAD4(r3, row + 12);
    SWARM_LOAD4(r4, row + 16), SWARM_LOAD4(r5, row + 20), SWARM_LOAD4(r6, row + 24), SWARM_LOAD4(r7, row + 28);
    a0 += wk * r0, a1 += wk * r1, a2 += wk * r2, a3 += wk * r3;
    a4 += wk * r4, a5 += wk * r5, a6 += wk * r6, a7 += wk * r7;
  }
  std::memcpy(out, &a0, sizeof(Vec4)), std::memcpy(out + 4, &a1, sizeof(Vec4));
  std::memcpy(out + 8, &a2, sizeof(Vec4)), std::memcpy(out + 12, &a3, sizeof(Vec4));
  std::memcpy(out + 16, &a4, sizeof(Vec4)), std::memcpy(out + 20, &a5, sizeof(Vec4));
  std::memcpy(out + 24, &a6, sizeof(Vec4)), std::memcpy(out + 28, &a7, sizeof(Vec4));
}
#undef SWARM_LOAD4

}  // namespace

std::int64_t consensusRound(const CommGraph& graph, const ConsensusOptions& options, std::uint64_t round,
                            CoefficientMatrix& x, ConsensusScratch& scratch) {
  const int n = graph.robots();
  if (x.rows() != n)
    throw ContractError("consensusRound: " + std::to_string(x.rows()) + " rows for a graph of " + std::to_string(n) +
                        " robots");
  const Eigen::Index m = x.cols();
  // This round's weight of every link (0 if lost) and each robot's own weight, once for all blocks.
  const std::size_t links = static_cast<std::size_t>(graph.offset(n));
  scratch.weights.resize(links);
  scratch.keep.resize(static_cast<std::size_t>(n));
  scratch.block.resize(2 * static_cast<std::size_t>(n) * kColumnsPerBlock);
  constexpr int kMaxChunks = 1024;
  const int chunks = chunkCount(n, kRobotsPerChunk, kMaxChunks);
  std::int64_t delivered[kMaxChunks] = {};
  const auto rows = [&](int chunk, int& begin, int& end) {
    begin = static_cast<int>(static_cast<std::int64_t>(n) * chunk / chunks);
    end = static_cast<int>(static_cast<std::int64_t>(n) * (chunk + 1) / chunks);
  };
  // Columns are independent: each block of every row is computed into a scratch block from the old
  // values and copied back in the next parallel run, while that run computes the next block (other
  // columns), so one N x M matrix and two N x 32 scratch blocks hold the whole round, in one run per
  // block plus one. Row i's weights are its own chunk's work, in the first run.
  const Eigen::Index blocks = (m + kColumnsPerBlock - 1) / kColumnsPerBlock;
  const std::size_t block_size = static_cast<std::size_t>(n) * kColumnsPerBlock;
  for (Eigen::Index block = 0; block <= blocks; ++block) {
    defaultThreadPool().run(chunks, [&](int chunk) {
      int begin = 0, end = 0;
      rows(chunk, begin, end);
      if (block == 0) {
        std::int64_t count = 0;
        for (int i = begin; i < end; ++i) {
          double keep = 1.0;
          const int* nb = graph.neighboursOf(i);
          double* w = scratch.weights.data() + graph.offset(i);
          for (int k = 0; k < graph.degree(i); ++k) {
            w[k] = linkLost(options, round, i, nb[k]) ? 0.0 : weight(graph, options, i, nb[k]);
            keep -= w[k];
            count += w[k] != 0.0;
          }
          scratch.keep[static_cast<std::size_t>(i)] = keep;
        }
        delivered[chunk] = count;
      } else {  // the last block's new values, back into x
        const Eigen::Index done = (block - 1) * kColumnsPerBlock, width = std::min(kColumnsPerBlock, m - done);
        const double* staged = scratch.block.data() + static_cast<std::size_t>((block - 1) % 2) * block_size;
        for (int i = begin; i < end; ++i)
          std::memcpy(x.row(i).data() + done, staged + static_cast<std::size_t>(i) * kColumnsPerBlock,
                      static_cast<std::size_t>(width) * sizeof(double));
      }
      if (block == blocks) return;
      const Eigen::Index first = block * kColumnsPerBlock, width = std::min(kColumnsPerBlock, m - first);
      double* const staged = scratch.block.data() + static_cast<std::size_t>(block % 2) * block_size;
      for (int i = begin; i < end; ++i) {
        const double keep = scratch.keep[static_cast<std::size_t>(i)];
        const double* w = scratch.weights.data() + graph.offset(i);
        double* out = staged + static_cast<std::size_t>(i) * kColumnsPerBlock;
        if (width == kColumnsPerBlock)
          weightedSumBlock(keep, x.row(i).data() + first, x.data() + first, m, graph.neighboursOf(i), w, graph.degree(i), out);
        else
          weightedSum(keep, x.row(i).data() + first, x.data() + first, m, graph.neighboursOf(i), w, graph.degree(i), width,
                      out);
      }
    });
  }
  std::int64_t total = 0;
  for (int c = 0; c < chunks; ++c) total += delivered[c];
  return total;
}

std::int64_t neighbourhoodMean(const CommGraph& graph, const ConsensusOptions& options, std::uint64_t round,
                               const CoefficientMatrix& own, const std::vector<unsigned char>* counted,
                               CoefficientMatrix& out) {
  const int n = graph.robots();
  if (own.rows() != n || out.rows() != n || out.cols() != own.cols() ||
      (counted != nullptr && static_cast<int>(counted->size()) != n))
    throw ContractError("neighbourhoodMean: shapes disagree with a graph of " + std::to_string(n) + " robots");
  const Eigen::Index m = own.cols();
  const auto isCounted = [&](int j) { return counted == nullptr || (*counted)[static_cast<std::size_t>(j)] != 0; };
  constexpr int kMaxChunks = 1024;
  const int chunks = chunkCount(n, kRobotsPerChunk, kMaxChunks);
  std::int64_t delivered[kMaxChunks] = {};
  defaultThreadPool().run(chunks, [&](int chunk) {
    std::int64_t count = 0;
    for (int i = static_cast<int>(static_cast<std::int64_t>(n) * chunk / chunks);
         i < static_cast<int>(static_cast<std::int64_t>(n) * (chunk + 1) / chunks); ++i) {
      double* o = out.row(i).data();
      for (Eigen::Index c = 0; c < m; ++c) o[c] = 0.0;
      int heard = 0;
      const auto add = [&](int j) {
        const double* x = own.row(j).data();
        for (Eigen::Index c = 0; c < m; ++c) o[c] += x[c];
        ++heard;
      };
      if (isCounted(i)) add(i);
      const int* nb = graph.neighboursOf(i);
      for (int k = 0; k < graph.degree(i); ++k) {
        if (linkLost(options, round, i, nb[k])) continue;
        ++count;
        if (isCounted(nb[k])) add(nb[k]);
      }
      if (heard == 0) {
        out.row(i) = own.row(i);
        continue;
      }
      const double scale = 1.0 / heard;
      for (Eigen::Index c = 0; c < m; ++c) o[c] *= scale;
    }
    delivered[chunk] = count;
  });
  std::int64_t total = 0;
  for (int c = 0; c < chunks; ++c) total += delivered[c];
  return total;
}

}  // namespace swarm::control
