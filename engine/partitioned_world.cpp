#include "box2d_bodies.hpp"
#include "internal.hpp"

#include <swarm/common/parallel.hpp>
#include <swarm/common/rng.hpp>
#include <swarm/engine/partitioned_world.hpp>
#include <swarm/engine/placement.hpp>

#include <box2d/box2d.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <limits>
#include <mutex>
#include <string>
#include <vector>

namespace swarm::engine {
namespace {

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// CPU time of the calling thread: what a strip's substep costs whatever else the machine runs.
double threadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// The backing ghosts (one to two diameters from the strip) are this much heavier than the robot,
// and get no force: a crowd behind them that yields a little within one substep. Measured on a dense
// crowd across a cut (docs/engine.md): mass 1 lets the strip's robots push in (border overlap 3.4x
// one world's), 3: 2.1x, 10: 1.13x, 30: 1.05x, 100: 1.09x, 1000: Box2D's sequential impulses fail
// at that mass ratio (overlaps of 1.6 r inside the strip). Kinematic backing did as well as 30 but
// starts continuous collision with every robot near it, each event a pass over all of the world's
// contacts: at 100,000 robots two strips then cost more than one.
constexpr double kHeavyGhostMass = 30.0;

// A strip's walls are cut into this many boxes each: a wall as long as the arena beside a strip of
// robots half as wide makes Box2D's broad-phase tree so loose that the first steps of 100,000
// robots in two strips cost 2.5x one world's (docs/performance.md). One region keeps one box a wall,
// as the single World does (its runs, and their pinned hashes, unchanged).
constexpr int kWallPiecesInStrips = 16;

// A strip must hold this many robots more than its share before the cuts move (a few robots of
// imbalance cost nothing; moving the cuts costs new bodies).
constexpr double kRebalanceMinExcess = 16.0;

// Box2D creates its contact-function table on the first contact ever made (b2Contact::s_initialized,
// a plain static). Strips step on several threads, so make one contact here first, on one thread.
void initialiseBox2dContactTable() {
  static std::once_flag once;
  std::call_once(once, [] {
    b2World world(b2Vec2(0.0f, 0.0f));
    b2BodyDef def;
    def.type = b2_dynamicBody;
    b2CircleShape disc;
    disc.m_radius = 0.5f;
    world.CreateBody(&def)->CreateFixture(&disc, 1.0f);
    def.position.Set(0.5f, 0.0f);
    world.CreateBody(&def)->CreateFixture(&disc, 1.0f);
    world.Step(0.001f, 1, 1);
  });
}

// A robot's state in Box2D units, as the owner left it after a substep.
struct BodyState {
  float px = 0, py = 0, angle = 0, vx = 0, vy = 0, w = 0;
};

struct Member {
  int id;
  b2Body* body;
  bool heavy = false;  // a backing ghost: kHeavyGhostMass times the robot's mass, no force
};

struct Export {
  int id;
  int dest;  // a strip that needs the robot: its new owner, or one that holds its ghost
};

// A strip's counters, as the rank that steps it last reported them (synchronise).
struct StripCounters {
  std::int64_t migrations = 0, rebalance_moves = 0, ghosts_created = 0;
  double step_s = 0.0, exchange_s = 0.0, cpu_s = 0.0, step_cpu_s = 0.0;
};

// Messages between ranks: plain values appended to a reused buffer (same build on every rank).
class ByteWriter {
 public:
  explicit ByteWriter(Bytes& bytes) : bytes_(bytes) {}
  template <class T>
  void put(const T& value) {
    const std::size_t at = bytes_.size();
    bytes_.resize(at + sizeof(T));
    std::memcpy(bytes_.data() + at, &value, sizeof(T));
  }
  std::size_t size() const { return bytes_.size(); }

 private:
  Bytes& bytes_;
};

class ByteReader {
 public:
  ByteReader(const Bytes& bytes, std::size_t begin, std::size_t end) : bytes_(bytes), at_(begin), end_(end) {}
  template <class T>
  T get() {
    if (at_ + sizeof(T) > end_)
      throw ContractError("PartitionedWorld: a message from another rank ends early (" + std::to_string(end_) + " bytes)");
    T value;
    std::memcpy(&value, bytes_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return value;
  }
  bool done() const { return at_ == end_; }

 private:
  const Bytes& bytes_;
  std::size_t at_, end_;
};

// A halo record's destination strip, with this bit set for a migrant (it carries the caller's row).
constexpr std::int32_t kMigrantBit = 0x40000000;

}  // namespace

struct PartitionedWorld::Impl {
  struct Region {
    Region() : world(b2Vec2(0.0f, 0.0f)) {}
    b2World world;
    b2Body* statics = nullptr;
    std::vector<Member> owned, ghosts;             // ascending ids
    std::vector<Member> owned_next, ghosts_next;   // the exchange's scratch
    std::vector<Member> promoted;                  // owned robots that arrived this substep
    std::vector<int> incoming;
    std::vector<Export> exports[2];                // double-buffered with the states
    double step_s = 0.0, exchange_s = 0.0;
    double cpu_s = 0.0, last_cpu_s = 0.0;  // this thread's CPU time in the strip's substeps
    double step_cpu_s = 0.0;               // of which inside b2World::Step
    std::int64_t migrations = 0, rebalance_moves = 0, ghosts_created = 0;
  };

  Impl(const WorldDescription& d, std::uint64_t seed, PartitionOptions o)
      : description(d), options(o), frame(d), scale(frame.scale), noise_seed(seed) {}

  // Along the cut axis, in Box2D units.
  float along(const BodyState& s) const { return axis == 0 ? s.px : s.py; }
  int stripOf(double x) const {  // cuts[0] = -inf, cuts[K] = +inf
    return static_cast<int>(std::upper_bound(cuts.begin() + 1, cuts.end() - 1, x) - (cuts.begin() + 1));
  }
  double distanceToStrip(double x, int q) const {
    return std::max({cuts[q] - x, x - cuts[q + 1], 0.0});
  }
  void exportRobot(int q, int id, double x, std::vector<Export>& out) const;
  void computeExports(int q, const std::vector<BodyState>& state, std::vector<Export>& out) const;
  b2BodyType ghostType(int id) const;
  bool heavyGhost(int id, double distance) const;
  void setHeavy(Member& m, bool heavy);
  b2BodyType ownedType(int id) const { return frozen[id] ? b2_staticBody : b2_dynamicBody; }
  b2Body* createBody(Region& g, int id, const BodyState& s, b2BodyType type, bool ghost);
  b2Body* withType(Region& g, b2Body* body, int id, b2BodyType type, bool ghost);
  void exchange(int q);
  void applyForces(int q, const PointArray& forces_N, double substep_s);
  void storeState(int id, const BodyState& s, std::vector<BodyState>& out);
  void copyOut(int q);
  void substep(int q, const PointArray& forces_N, double substep_s);
  void rebalanceIfNeeded();
  void chooseCuts(const std::vector<BodyState>& state);
  void stripContacts(int q, int& touching, float& deepest, std::vector<std::int32_t>* deferred) const;
  float crossOverlap(int a, int b) const;
  void updateContacts();
  std::size_t ownedCount(int q) const { return ranks != nullptr ? static_cast<std::size_t>(strip_owned[q]) : regions[q]->owned.size(); }
  bool isLocal(int q) const { return q >= first_local && q < end_local; }

  // Across ranks.
  void distributedSubstep(const PointArray& forces_N, double substep_s);
  void sendAndReceiveExports(const PointArray& forces_N);
  void unpackExports(int from_rank, const Bytes& message, int carried_columns);
  void gather(bool everything);
  void unpackGathered(bool everything, int touching, float deepest);
  void throwIfAnyRankFailed(const std::vector<char>& failed);
  void communicated(Clock::time_point since) { stats.communication_wall_s += secondsSince(since); }

  WorldDescription description;
  PartitionOptions options;
  detail::InternalFrame frame;
  double scale;
  std::uint64_t noise_seed;
  int n = 0, k = 1, axis = 0;
  double margin = 0.0;      // Box2D units
  double dynamic_depth = 0.0;  // Box2D units: ghosts closer to the strip are the robot, deeper ones backing
  double min_strip = 0.0;   // Box2D units
  double arena_lo = 0.0, arena_hi = 0.0;  // along the axis, Box2D units
  std::vector<double> cuts;  // K + 1, cuts[0] = -inf, cuts[K] = +inf
  int reach = 2;             // strips an export may come from (K after a rebalance)
  bool rebalanced = false;   // the cuts moved before this substep
  std::vector<std::unique_ptr<Region>> regions;
  std::vector<BodyState> states[2];
  int current = 0;           // states[current]: the state at the start of the next substep
  std::vector<int> owner;
  std::vector<char> frozen;
  std::vector<std::uint64_t> robot_seed;
  std::vector<double> noise_gain_kg_per_s;
  std::vector<double> scratch_along;
  std::int64_t substep_index = 0;
  PointArray positions_m, velocities_m_per_s;
  ContactStats contacts;
  bool contacts_stale = true;
  PartitionStats stats;

  // Across ranks (ranks != nullptr): this rank steps strips [first_local, end_local).
  StripExchange* ranks = nullptr;
  int rank = 0, rank_count = 1, first_local = 0, end_local = 1;
  std::vector<int> rank_of_strip;       // K
  std::vector<int> near_peers;          // ranks with a strip within 2 of one of this rank's
  std::vector<int> all_peers;           // every other rank: after a rebalance any strip may send to any
  std::vector<int> peer_slot;           // rank -> index in the peer list in use, or -1
  std::vector<std::int64_t> strip_owned;  // robots owned by each strip after the last substep
  PointArray* carried = nullptr;        // the caller's rows that move with a migrant
  PointArray remote_forces_N;           // N x 2: forces of the robots received this substep
  std::vector<char> from_remote;        // N: received this substep (its force is remote_forces_N's)
  std::vector<int> received_ids;
  std::vector<std::vector<int>> remote_incoming;  // per strip: robots other ranks export to it
  std::vector<Bytes> send_buffers, receive_buffers;
  std::vector<std::int64_t> reduction;  // K owned counts, R failure flags, ghosts
  Bytes gather_mine, gather_all;
  std::vector<std::size_t> gather_offsets;
  std::vector<std::int32_t> deferred_pairs, all_deferred_pairs;  // (a, b) across a cut, overlap after the gather
  std::vector<StripCounters> strip_counters;  // remote strips' counters, as of the last synchronise
  std::int64_t ghosts_everywhere = 0;         // ghost bodies in all strips after the last substep
  std::exception_ptr local_failure;
  bool peer_failed = false;  // a failure seen in a collective before the substep's sum
  bool stopped = false;      // a rank failed: the world is not usable any more
  std::vector<char> failed_ranks;
};

// -- construction helpers ------------------------------------------------------------------------

namespace {

double largestRadius_m(const WorldDescription& d) {
  double r = 0.0;
  for (const RobotBody& body : d.robots) r = std::max(r, body.radius_m);
  return r;
}

double longerSide_m(const WorldDescription& d) { return std::max(d.arena.width_m, d.arena.height_m); }

}  // namespace

double PartitionedWorld::ghostMargin_m(const WorldDescription& d, const PartitionOptions& o) {
  return o.margin_diameters * 2.0 * largestRadius_m(d);
}

// Twice the margin (a robot is a ghost in at most the strips next to its own), and more than a
// robot can move in one step (Box2D's translation clamp plus its position corrections), so a
// robot crosses at most one cut per substep.
double PartitionedWorld::minStripWidth_m(const WorldDescription& d, const PartitionOptions& o) {
  const double scale = detail::internalScale(d);
  const double step_reach_units = b2_maxTranslation + b2_maxLinearCorrection * d.solver.position_iterations;
  return std::max(2.0 * ghostMargin_m(d, o), 1.01 * step_reach_units / scale);
}

int PartitionedWorld::maxRegions(const WorldDescription& d, const PartitionOptions& o) {
  const double fit = std::floor(longerSide_m(d) / minStripWidth_m(d, o));
  return static_cast<int>(std::clamp(fit, 1.0, static_cast<double>(kMaxRegions)));
}

int PartitionedWorld::autoRegions(const WorldDescription& d) {
  const PartitionOptions defaults;
  const double by_robots = static_cast<double>(d.robots.size() / kAutoRobotsPerRegion);
  const double by_width = std::floor(longerSide_m(d) / (kAutoStripMargins * ghostMargin_m(d, defaults)));
  return std::max(1, static_cast<int>(std::min({by_robots, by_width, static_cast<double>(maxRegions(d, defaults))})));
}

namespace {

// robot_seed = Rng::streamSeed(noise_seed, robot), kept per robot.
void robotNoise(std::uint64_t robot_seed, std::int64_t substep, double& nx, double& ny) {
  Rng rng(Rng::streamSeed(robot_seed, static_cast<std::uint64_t>(substep)));
  nx = rng.normal();
  ny = rng.normal();
}

}  // namespace

void PartitionedWorld::noiseNormals(std::uint64_t noise_seed, int robot, std::int64_t substep, double& nx,
                                    double& ny) {
  robotNoise(Rng::streamSeed(noise_seed, static_cast<std::uint64_t>(robot)), substep, nx, ny);
}

// -- the exchange at the start of a substep ------------------------------------------------------

// The strips that need robot `id` of strip q at x: the one that contains it (if not q) and every
// other within the margin. Robots deep inside q need none.
void PartitionedWorld::Impl::exportRobot(int q, int id, double x, std::vector<Export>& out) const {
  if (x >= cuts[q] + margin && x < cuts[q + 1] - margin) return;
  const int c = stripOf(x);
  if (c != q) out.push_back({id, c});
  for (int t = c - 1; t >= 0 && distanceToStrip(x, t) < margin; --t)
    if (t != q) out.push_back({id, t});
  for (int t = c + 1; t < k && distanceToStrip(x, t) < margin; ++t)
    if (t != q) out.push_back({id, t});
}

void PartitionedWorld::Impl::computeExports(int q, const std::vector<BodyState>& state,
                                            std::vector<Export>& out) const {
  out.clear();
  for (const Member& m : regions[q]->owned) exportRobot(q, m.id, along(state[m.id]), out);
}

// Ghosts are robots' bodies (dynamic; static once frozen), or kinematic in GhostMode::Kinematic.
b2BodyType PartitionedWorld::Impl::ghostType(int id) const {
  if (frozen[id]) return b2_staticBody;
  return options.ghosts == GhostMode::Dynamic ? b2_dynamicBody : b2_kinematicBody;
}

// Within dynamic_depth of the strip a dynamic ghost is the robot itself (its mass, force and noise);
// deeper it is heavy: the backing the crowd behind gives within one substep.
bool PartitionedWorld::Impl::heavyGhost(int id, double distance) const {
  return ghostType(id) == b2_dynamicBody && distance >= dynamic_depth;
}

void PartitionedWorld::Impl::setHeavy(Member& m, bool heavy) {
  if (m.heavy == heavy) return;
  detail::setRobotMass(m.body, description.robots[m.id], frame, heavy ? kHeavyGhostMass : 1.0);  // keeps contacts
  m.heavy = heavy;
}

b2Body* PartitionedWorld::Impl::createBody(Region& g, int id, const BodyState& s, b2BodyType type, bool ghost) {
  b2Body* body = detail::createRobotBody(g.world, description.robots[id], b2Vec2(s.px, s.py), frame, type,
                                         static_cast<std::uintptr_t>(id) + 1);
  if (s.angle != 0.0f) body->SetTransform(b2Vec2(s.px, s.py), s.angle);
  body->SetLinearVelocity(b2Vec2(s.vx, s.vy));
  body->SetAngularVelocity(s.w);
  if (ghost) ++g.ghosts_created;
  return body;
}

// A body of another type is a new body: b2Body::SetType drops the contacts and does not tell the
// world to look for new ones before the next step (only CreateFixture does), so the pair would go
// unseen for a whole substep. A new body's contacts are found at the start of the step.
b2Body* PartitionedWorld::Impl::withType(Region& g, b2Body* body, int id, b2BodyType type, bool ghost) {
  if (body->GetType() == type) return body;
  g.world.DestroyBody(body);
  return createBody(g, id, states[current][id], type, ghost);
}

// Strip q's new owned and ghost sets from the state every strip left after the last substep, by
// one merge in id order of what it owned, its ghosts and the robots its neighbours export to it.
// Only strip q's world and lists are written (owner[id] only for robots q takes over), so the
// strips run this in parallel. Bodies are created and destroyed in id order: deterministic.
void PartitionedWorld::Impl::exchange(int q) {
  Region& g = *regions[q];
  const std::vector<BodyState>& state = states[current];
  g.incoming.clear();
  for (int s = std::max(0, q - reach); s <= std::min(k - 1, q + reach); ++s) {
    if (s == q || !isLocal(s)) continue;
    for (const Export& e : regions[s]->exports[current])
      if (e.dest == q) g.incoming.push_back(e.id);
  }
  if (ranks != nullptr) g.incoming.insert(g.incoming.end(), remote_incoming[q].begin(), remote_incoming[q].end());
  std::sort(g.incoming.begin(), g.incoming.end());

  g.owned_next.clear();
  g.ghosts_next.clear();
  g.promoted.clear();
  std::size_t a = 0, b = 0, c = 0;
  const int none = std::numeric_limits<int>::max();
  for (;;) {
    const int ia = a < g.owned.size() ? g.owned[a].id : none;
    const int ib = b < g.ghosts.size() ? g.ghosts[b].id : none;
    const int ic = c < g.incoming.size() ? g.incoming[c] : none;
    const int id = std::min({ia, ib, ic});
    if (id == none) break;
    const bool was_owned = ia == id, was_ghost = ib == id, exported = ic == id;
    b2Body* body = was_owned ? g.owned[a].body : was_ghost ? g.ghosts[b].body : nullptr;
    const bool was_heavy = was_ghost && g.ghosts[b].heavy;
    a += was_owned;
    b += was_ghost;
    c += exported;
    if (!was_owned && !exported) {
      // A ghost that no strip exports here any more: not in q and beyond the margin (its owner
      // exports it to every strip within it, and to q if it entered q). Its state is not read: across
      // ranks this rank may not hold it.
      g.world.DestroyBody(body);
      continue;
    }
    const double x = along(state[id]);
    if (stripOf(x) == q) {
      if (body == nullptr) {
        body = createBody(g, id, state[id], ownedType(id), false);
      } else if (!was_owned) {
        const b2Body* ghost = body;
        body = withType(g, body, id, ownedType(id), false);
        Member arrival{id, body, was_heavy && body == ghost};
        setHeavy(arrival, false);
        g.promoted.push_back(arrival);  // its ghost becomes the robot: teleported to the owner's state below
      }
      if (!was_owned) {
        owner[id] = q;
        ++(rebalanced ? g.rebalance_moves : g.migrations);
      }
      g.owned_next.push_back({id, body});
    } else if (const double distance = distanceToStrip(x, q); (was_owned || exported) && distance < margin) {
      Member ghost{id, body, was_heavy};
      if (body == nullptr) {
        ghost.body = createBody(g, id, state[id], ghostType(id), true);
      } else {
        ghost.body = withType(g, body, id, ghostType(id), true);
        if (ghost.body != body) ghost.heavy = false;  // a new body has the robot's mass
      }
      setHeavy(ghost, heavyGhost(id, distance));
      g.ghosts_next.push_back(ghost);
    } else if (body != nullptr) {
      g.world.DestroyBody(body);
    }
  }
  std::swap(g.owned, g.owned_next);
  std::swap(g.ghosts, g.ghosts_next);

  // Ghosts and arrivals start the substep at the owner's exact state.
  const auto teleport = [&](const Member& m) {
    if (frozen[m.id]) return;  // static, where it froze
    const BodyState& s = state[m.id];
    m.body->SetTransform(b2Vec2(s.px, s.py), s.angle);
    m.body->SetLinearVelocity(b2Vec2(s.vx, s.vy));
    m.body->SetAngularVelocity(s.w);
  };
  for (const Member& m : g.promoted) teleport(m);
  for (const Member& m : g.ghosts) teleport(m);
}

void PartitionedWorld::Impl::applyForces(int q, const PointArray& forces_N, double substep_s) {
  Region& g = *regions[q];
  const double sigma = description.noise.sigma_m2_per_s;
  const double noise_per_gain = std::sqrt(2.0 * sigma / substep_s);  // m/s
  const bool remote = ranks != nullptr;  // a robot received from another rank has its owner's force
  const auto push = [&](const Member& m) {
    if (frozen[m.id]) return;
    const PointArray& f = remote && from_remote[m.id] ? remote_forces_N : forces_N;
    double fx = f(m.id, 0);
    double fy = f(m.id, 1);
    if (sigma > 0.0) {
      const double noise_std_N = noise_gain_kg_per_s[m.id] * noise_per_gain;
      double nx = 0.0, ny = 0.0;
      robotNoise(robot_seed[m.id], substep_index, nx, ny);
      fx += noise_std_N * nx;
      fy += noise_std_N * ny;
    }
    m.body->ApplyForceToCenter(b2Vec2(static_cast<float>(fx * scale), static_cast<float>(fy * scale)), false);
  };
  for (const Member& m : g.owned) push(m);
  for (const Member& m : g.ghosts)
    if (m.body->GetType() == b2_dynamicBody && !m.heavy) push(m);
}

// A robot's state, and its position and velocity in scenario units from it (the same numbers on
// the rank that stepped it and on every rank it is gathered to).
void PartitionedWorld::Impl::storeState(int id, const BodyState& s, std::vector<BodyState>& out) {
  const double inv_scale = 1.0 / scale;
  out[id] = s;
  positions_m(id, 0) = frame.centre_m.x() + s.px * inv_scale;
  positions_m(id, 1) = frame.centre_m.y() + s.py * inv_scale;
  velocities_m_per_s(id, 0) = s.vx * inv_scale;
  velocities_m_per_s(id, 1) = s.vy * inv_scale;
}

void PartitionedWorld::Impl::copyOut(int q) {
  Region& g = *regions[q];
  std::vector<BodyState>& out = states[1 - current];
  for (const Member& m : g.owned) {
    const b2Vec2& p = m.body->GetPosition();
    const b2Vec2& v = m.body->GetLinearVelocity();
    storeState(m.id, BodyState{p.x, p.y, m.body->GetAngle(), v.x, v.y, m.body->GetAngularVelocity()}, out);
  }
  computeExports(q, out, g.exports[1 - current]);
}

void PartitionedWorld::Impl::substep(int q, const PointArray& forces_N, double substep_s) {
  Region& g = *regions[q];
  const double cpu0 = threadCpuSeconds();
  const auto t0 = Clock::now();
  exchange(q);
  applyForces(q, forces_N, substep_s);
  const auto t1 = Clock::now();
  const double cpu1 = threadCpuSeconds();
  g.world.Step(static_cast<float>(substep_s), description.solver.velocity_iterations,
               description.solver.position_iterations);
  g.step_cpu_s += threadCpuSeconds() - cpu1;
  const auto t2 = Clock::now();
  copyOut(q);
  g.step_s += std::chrono::duration<double>(t2 - t1).count();
  g.exchange_s += std::chrono::duration<double>(t1 - t0).count() + secondsSince(t2);
  g.last_cpu_s = threadCpuSeconds() - cpu0;
  g.cpu_s += g.last_cpu_s;
}

// -- cuts ------------------------------------------------------------------------------------------

// Cuts at the robot-count quantiles along the axis, then pushed apart to the minimum strip width.
void PartitionedWorld::Impl::chooseCuts(const std::vector<BodyState>& state) {
  cuts.assign(static_cast<std::size_t>(k) + 1, 0.0);
  cuts[0] = -std::numeric_limits<double>::infinity();
  cuts[k] = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) scratch_along[i] = along(state[i]);
  auto first = scratch_along.begin();
  for (int j = 1; j < k; ++j) {
    const auto nth = scratch_along.begin() + static_cast<std::ptrdiff_t>(static_cast<long long>(j) * n / k);
    std::nth_element(first, nth, scratch_along.end());
    // Half-way between the robots either side, so that no robot sits on the cut.
    cuts[j] = nth == first ? *nth : 0.5 * (*std::max_element(first, nth) + *nth);
    first = nth;
  }
  for (int j = 1; j < k; ++j) cuts[j] = std::max(cuts[j], (j == 1 ? arena_lo : cuts[j - 1]) + min_strip);
  for (int j = k - 1; j >= 1; --j) cuts[j] = std::min(cuts[j], (j == k - 1 ? arena_hi : cuts[j + 1]) - min_strip);
}

void PartitionedWorld::Impl::rebalanceIfNeeded() {
  std::size_t largest = 0;
  for (int q = 0; q < k; ++q) largest = std::max(largest, ownedCount(q));
  const double excess = static_cast<double>(largest) - static_cast<double>(n) / k;
  if (excess <= std::max(options.rebalance_threshold * n / k, kRebalanceMinExcess)) return;
  const auto t0 = Clock::now();
  const std::vector<double> before = cuts;
  if (ranks != nullptr) {
    gather(false);  // the cuts come from every robot's position
    if (peer_failed || local_failure) return;
  }
  chooseCuts(states[current]);
  if (cuts == before) {  // the width limit holds the cuts where they are: nothing to gain
    stats.serial_s += secondsSince(t0);
    return;
  }
  // Exports for the new cuts from the current state; this once, from any strip.
  defaultThreadPool().run(end_local - first_local, [this](int i) {
    const int q = first_local + i;
    computeExports(q, states[current], regions[q]->exports[current]);
  });
  reach = k;
  rebalanced = true;
  ++stats.rebalances;
  stats.serial_s += secondsSince(t0);
}

// -- contacts ----------------------------------------------------------------------------------

// Across a cut: the overlap of the two owners' positions (each world moved only one of them).
float PartitionedWorld::Impl::crossOverlap(int a, int b) const {
  const BodyState& sa = states[current][a];
  const BodyState& sb = states[current][b];
  const float dx = sb.px - sa.px, dy = sb.py - sa.py;
  const float radii = static_cast<float>((description.robots[a].radius_m + description.robots[b].radius_m) * scale);
  return radii - std::sqrt(dx * dx + dy * dy);
}

// Strip q's touching pairs. owner[id] == q exactly for q's robots (across ranks too: a robot that
// leaves for another rank's strip is marked so when it is sent). deferred: across ranks, the pairs
// across a cut, whose overlap needs the other owner's state (evaluated after the gather).
void PartitionedWorld::Impl::stripContacts(int q, int& touching, float& deepest, std::vector<std::int32_t>* deferred) const {
  for (b2Contact* c = regions[q]->world.GetContactList(); c != nullptr; c = c->GetNext()) {
    if (!c->IsTouching()) continue;
    const std::uintptr_t ua = c->GetFixtureA()->GetBody()->GetUserData().pointer;
    const std::uintptr_t ub = c->GetFixtureB()->GetBody()->GetUserData().pointer;
    const int a = static_cast<int>(ua) - 1, b = static_cast<int>(ub) - 1;  // -1: walls and obstacles
    const bool own_a = a >= 0 && owner[a] == q, own_b = b >= 0 && owner[b] == q;
    if (a < 0 || b < 0 || (own_a && own_b)) {
      if (own_a || own_b) {  // a robot of q against a static, or two robots of q
        ++touching;
        deepest = std::max(deepest, detail::contactPenetration(*c));
      }
      continue;
    }
    if (!(own_a || own_b) || owner[std::min(a, b)] != q) continue;  // ghost-ghost, or counted by the other strip
    ++touching;
    if (deferred != nullptr) {
      deferred->push_back(a);
      deferred->push_back(b);
    } else {
      deepest = std::max(deepest, crossOverlap(a, b));
    }
  }
}

void PartitionedWorld::Impl::updateContacts() {
  if (ranks != nullptr)
    throw ContractError("PartitionedWorld across ranks: contacts are those of the last synchronise(); call it after step()");
  int touching = 0;
  float deepest = 0.0f;
  for (int q = 0; q < k; ++q) stripContacts(q, touching, deepest, nullptr);
  contacts.touching_pairs = touching;
  contacts.max_penetration_m = deepest * (1.0 / scale);
  contacts_stale = false;
}

// -- the public face -----------------------------------------------------------------------------

PartitionedWorld::PartitionedWorld(const WorldDescription& description, const PointArray& initial_positions_m,
                                   std::uint64_t noise_seed, PartitionOptions options) {
  checkRobotPositions(description, initial_positions_m);  // validates the description too
  checkBox2dRange(description);
  const int max_regions = maxRegions(description, options);
  if (options.regions < 1 || options.regions > max_regions)
    throw InputError("physics-regions = " + std::to_string(options.regions) + ": allowed 1 to " +
                     std::to_string(max_regions) + " here (strips at least " +
                     formatNumber(minStripWidth_m(description, options)) + " m wide across the arena's " +
                     formatNumber(longerSide_m(description)) + " m side, at most " + std::to_string(kMaxRegions) + ")");
  if (!(options.margin_diameters >= 1.0) || !std::isfinite(options.margin_diameters))
    throw InputError("ghost margin = " + formatNumber(options.margin_diameters) +
                     " diameters: must be finite and >= 1 (a ghost must exist wherever it can touch)");
  if (!(options.rebalance_threshold > 0.0))
    throw InputError("rebalance threshold = " + formatNumber(options.rebalance_threshold) + ": must be > 0");
  if (options.ranks != nullptr && options.ranks->ranks() > options.regions)
    throw InputError("physics-regions = " + std::to_string(options.regions) + " across " +
                     std::to_string(options.ranks->ranks()) + " ranks: each rank steps at least one strip (allowed " +
                     std::to_string(options.ranks->ranks()) + " to " + std::to_string(max_regions) +
                     " here, or fewer ranks)");
  initialiseBox2dContactTable();

  impl_ = std::make_unique<Impl>(description, noise_seed, options);
  Impl& w = *impl_;
  w.n = static_cast<int>(description.robots.size());
  w.k = options.regions;
  w.axis = description.arena.width_m >= description.arena.height_m ? 0 : 1;  // cut across the longer side
  w.margin = ghostMargin_m(description, options) * w.scale;
  w.dynamic_depth = options.dynamic_depth_diameters * 2.0 * largestRadius_m(description) * w.scale;
  w.min_strip = minStripWidth_m(description, options) * w.scale;
  w.arena_hi = 0.5 * longerSide_m(description) * w.scale;
  w.arena_lo = -w.arena_hi;
  w.owner.assign(w.n, 0);
  w.frozen.assign(w.n, 0);
  w.robot_seed.resize(w.n);
  w.noise_gain_kg_per_s.resize(w.n);
  for (int i = 0; i < w.n; ++i) {
    w.robot_seed[i] = Rng::streamSeed(noise_seed, static_cast<std::uint64_t>(i));
    w.noise_gain_kg_per_s[i] = description.robots[i].mass_kg * description.noise.tracker_gain_per_s;
  }
  w.scratch_along.resize(w.n);
  w.positions_m.setZero(w.n, 2);
  w.velocities_m_per_s.setZero(w.n, 2);
  for (auto& s : w.states) s.resize(w.n);
  for (int i = 0; i < w.n; ++i) {
    const b2Vec2 p = w.frame.toInternal(initial_positions_m.row(i).transpose());
    w.states[0][i] = BodyState{p.x, p.y, 0, 0, 0, 0};
  }
  w.chooseCuts(w.states[0]);

  w.end_local = w.k;
  if (options.ranks != nullptr) {
    // Rank r steps strips [r K / R, (r + 1) K / R); every rank holds every robot's starting state.
    w.ranks = options.ranks;
    w.rank = w.ranks->rank();
    w.rank_count = w.ranks->ranks();
    const auto first = [&w](int r) { return static_cast<int>(static_cast<long long>(r) * w.k / w.rank_count); };
    w.first_local = first(w.rank);
    w.end_local = first(w.rank + 1);
    w.rank_of_strip.resize(w.k);
    for (int r = 0; r < w.rank_count; ++r)
      for (int q = first(r); q < first(r + 1); ++q) w.rank_of_strip[q] = r;
    for (int r = 0; r < w.rank_count; ++r) {
      if (r == w.rank) continue;
      w.all_peers.push_back(r);
      if (first(r) <= w.end_local - 1 + 2 && first(r + 1) - 1 >= w.first_local - 2) w.near_peers.push_back(r);
    }
    w.peer_slot.assign(w.rank_count, -1);
    w.strip_owned.assign(w.k, 0);
    w.remote_forces_N.setZero(w.n, 2);
    w.from_remote.assign(w.n, 0);
    w.received_ids.reserve(static_cast<std::size_t>(std::min(w.n, 4096)));
    w.remote_incoming.resize(w.k);
    w.strip_counters.resize(w.k);
    w.failed_ranks.assign(w.rank_count, 0);
    for (int i = 0; i < w.n; ++i) w.storeState(i, w.states[0][i], w.states[1]);  // copyOut rewrites its own
  }

  // Each strip builds its statics, then its robots and ghosts in id order (across ranks, this
  // rank's strips only; the others stay empty here).
  const std::size_t per_region = static_cast<std::size_t>(w.n / w.k);
  for (int q = 0; q < w.k; ++q) {
    w.regions.push_back(std::make_unique<Impl::Region>());
    if (!w.isLocal(q)) continue;
    Impl::Region* g = w.regions.back().get();
    g->world.SetAllowSleeping(false);
    g->statics = detail::buildStatics(g->world, description, w.frame, w.k > 1 ? kWallPiecesInStrips : 1);
    const std::size_t owned_capacity = std::min<std::size_t>(w.n, 2 * per_region + 64);
    const std::size_t band_capacity = std::min<std::size_t>(w.n, per_region / 2 + 256);
    g->owned.reserve(owned_capacity);
    g->owned_next.reserve(owned_capacity);
    g->promoted.reserve(band_capacity);
    g->ghosts.reserve(band_capacity);
    g->ghosts_next.reserve(band_capacity);
    g->incoming.reserve(2 * band_capacity);
    for (auto& e : g->exports) e.reserve(2 * band_capacity);
  }
  for (int i = 0; i < w.n; ++i) {
    const double x = w.along(w.states[0][i]);
    const int c = w.stripOf(x);
    w.owner[i] = c;
    if (w.ranks != nullptr) ++w.strip_owned[c];
    if (w.isLocal(c)) w.regions[c]->owned.push_back({i, nullptr});
    for (int t = 0; t < w.k; ++t)
      if (t != c && w.isLocal(t) && w.distanceToStrip(x, t) < w.margin) w.regions[t]->ghosts.push_back({i, nullptr});
  }
  defaultThreadPool().run(w.end_local - w.first_local, [&w](int i) {
    const int q = w.first_local + i;
    Impl::Region& g = *w.regions[q];
    std::size_t a = 0, b = 0;  // create in id order across both lists
    while (a < g.owned.size() || b < g.ghosts.size()) {
      const bool take_owned = b == g.ghosts.size() || (a < g.owned.size() && g.owned[a].id < g.ghosts[b].id);
      Member& m = take_owned ? g.owned[a++] : g.ghosts[b++];
      const BodyState& s = w.states[0][m.id];
      m.body = w.createBody(g, m.id, s, take_owned ? w.ownedType(m.id) : w.ghostType(m.id), !take_owned);
      if (!take_owned) w.setHeavy(m, w.heavyGhost(m.id, w.distanceToStrip(w.along(s), q)));
    }
    g.ghosts_created = 0;
    w.copyOut(q);  // into states[1], then swapped below
  });
  w.current = 1;  // copyOut wrote states[1] and exports[1]: the first substep starts there
  w.stats.regions = w.k;
  w.stats.axis = w.axis;
  w.stats.ghosts = options.ghosts;
  w.stats.ghost_margin_m = w.margin / w.scale;
  w.stats.min_strip_m = w.min_strip / w.scale;
  w.stats.region_step_s.assign(w.k, 0.0);
  w.stats.region_exchange_s.assign(w.k, 0.0);
  w.stats.region_cpu_s.assign(w.k, 0.0);
  w.stats.region_step_cpu_s.assign(w.k, 0.0);
  w.stats.ranks = w.rank_count;
  w.stats.rank_traffic.assign(w.rank_count, RankTraffic{});
  if (w.ranks != nullptr) w.contacts_stale = false;  // no contacts before the first step (Box2D finds them in Step)
}

PartitionedWorld::~PartitionedWorld() = default;

int PartitionedWorld::robotCount() const { return impl_->n; }
int PartitionedWorld::regionCount() const { return impl_->k; }
const WorldDescription& PartitionedWorld::description() const { return impl_->description; }

void PartitionedWorld::step(const PointArray& forces_N, double substep_s, int substeps) {
  Impl& w = *impl_;
  if (forces_N.rows() != w.n)
    throw ContractError("PartitionedWorld::step forces_N: " + std::to_string(forces_N.rows()) + " rows, need " +
                        std::to_string(w.n));
  if (!std::isfinite(substep_s) || substep_s <= 0.0)
    throw ContractError("PartitionedWorld::step substep_s = " + formatNumber(substep_s) + " s: must be finite and > 0");
  if (substeps < 0)
    throw ContractError("PartitionedWorld::step substeps = " + std::to_string(substeps) + ": must be >= 0");
  if (w.stopped) throw ContractError("PartitionedWorld::step after a rank failed");
  for (int s = 0; s < substeps; ++s) {
    if (w.ranks != nullptr) {
      w.distributedSubstep(forces_N, substep_s);
      continue;
    }
    if (w.k > 1) w.rebalanceIfNeeded();
    const auto t0 = Clock::now();
    defaultThreadPool().run(w.k, [&](int q) { w.substep(q, forces_N, substep_s); });
    w.stats.parallel_wall_s += secondsSince(t0);
    w.current = 1 - w.current;
    w.reach = 2;
    w.rebalanced = false;
    ++w.substep_index;
    std::size_t owned = 0, ghosts = 0;
    double slowest_cpu_s = 0.0;
    for (const auto& g : w.regions) {
      owned += g->owned.size();
      ghosts += g->ghosts.size();
      slowest_cpu_s = std::max(slowest_cpu_s, g->last_cpu_s);
    }
    w.stats.critical_cpu_s += slowest_cpu_s;
    if (owned != static_cast<std::size_t>(w.n))
      throw ContractError("PartitionedWorld: " + std::to_string(owned) + " robots owned after substep " +
                          std::to_string(w.substep_index) + ", need " + std::to_string(w.n));
    w.stats.ghost_substeps += static_cast<std::int64_t>(ghosts);
  }
  w.contacts_stale = true;
}

// -- across ranks ----------------------------------------------------------------------------------

// One substep of this rank's strips, with the same inputs as on threads: the robots other ranks
// export to them arrive first (state, force, carried row), the counts every strip owns after it
// are summed with every rank's failure flag.
void PartitionedWorld::Impl::distributedSubstep(const PointArray& forces_N, double substep_s) {
  if (k > 1) rebalanceIfNeeded();
  sendAndReceiveExports(forces_N);
  const auto t0 = Clock::now();
  if (!local_failure && !peer_failed) {
    try {
      defaultThreadPool().run(end_local - first_local, [&](int i) { substep(first_local + i, forces_N, substep_s); });
    } catch (...) {
      local_failure = std::current_exception();
    }
  }
  stats.parallel_wall_s += secondsSince(t0);
  for (const int id : received_ids) from_remote[id] = 0;
  received_ids.clear();
  for (int q = first_local; q < end_local; ++q) remote_incoming[q].clear();

  reduction.assign(static_cast<std::size_t>(k + rank_count + 1), 0);
  double slowest_cpu_s = 0.0;
  for (int q = first_local; q < end_local; ++q) {
    reduction[q] = static_cast<std::int64_t>(regions[q]->owned.size());
    reduction[k + rank_count] += static_cast<std::int64_t>(regions[q]->ghosts.size());
    slowest_cpu_s = std::max(slowest_cpu_s, regions[q]->last_cpu_s);
  }
  reduction[k + rank] = local_failure ? 1 : 0;
  const auto t1 = Clock::now();
  ranks->sum(reduction);
  communicated(t1);
  stats.rank_traffic[rank].reduce_bytes += static_cast<std::int64_t>(reduction.size() * sizeof(std::int64_t));
  for (int r = 0; r < rank_count; ++r) failed_ranks[r] = reduction[k + r] != 0 ? 1 : 0;
  throwIfAnyRankFailed(failed_ranks);

  current = 1 - current;
  reach = 2;
  rebalanced = false;
  ++substep_index;
  std::int64_t owned = 0;
  for (int q = 0; q < k; ++q) owned += strip_owned[q] = reduction[q];
  ghosts_everywhere = reduction[k + rank_count];
  stats.critical_cpu_s += slowest_cpu_s;
  if (owned != n)
    throw ContractError("PartitionedWorld: " + std::to_string(owned) + " robots owned after substep " +
                        std::to_string(substep_index) + ", need " + std::to_string(n));
  stats.ghost_substeps += ghosts_everywhere;
}

// After a collective that told every rank the same flags: all throw, the failed rank its own
// exception (also one found after the collective, which the others learn at the run's next meeting).
void PartitionedWorld::Impl::throwIfAnyRankFailed(const std::vector<char>& failed) {
  const auto first = std::find(failed.begin(), failed.end(), 1);
  if (first == failed.end() && !local_failure) return;
  stopped = true;
  if (local_failure) std::rethrow_exception(local_failure);
  throw RankFailed(static_cast<int>(first - failed.begin()));
}

// The exports of this rank's strips to another rank's, one message per peer rank: id, destination
// (kMigrantBit for the new owner), the state after the last substep, the force of this substep,
// and for a migrant its carried row. The receiver stores them where a neighbour strip of its own
// would have left them. A robot sent to its new owner is marked as that strip's here.
void PartitionedWorld::Impl::sendAndReceiveExports(const PointArray& forces_N) {
  const std::vector<int>& peers = rebalanced ? all_peers : near_peers;
  const std::vector<BodyState>& state = states[current];
  const int carried_columns = carried != nullptr ? static_cast<int>(carried->cols()) : 0;
  send_buffers.resize(peers.size());
  receive_buffers.resize(peers.size());
  for (std::size_t i = 0; i < peers.size(); ++i) {
    peer_slot[peers[i]] = static_cast<int>(i);
    send_buffers[i].clear();
  }
  try {
    for (int q = first_local; q < end_local && !local_failure && !peer_failed; ++q) {
      for (const Export& e : regions[q]->exports[current]) {
        if (isLocal(e.dest)) continue;
        const int slot = peer_slot[rank_of_strip[e.dest]];
        if (slot < 0)
          throw ContractError("PartitionedWorld: strip " + std::to_string(q) + " exports robot " + std::to_string(e.id) +
                              " to strip " + std::to_string(e.dest) + ", out of the reach of rank " + std::to_string(rank));
        const bool migrant = stripOf(along(state[e.id])) == e.dest;
        ByteWriter out(send_buffers[slot]);
        out.put<std::int32_t>(e.id);
        out.put<std::int32_t>(e.dest | (migrant ? kMigrantBit : 0));
        out.put(state[e.id]);
        out.put(forces_N(e.id, 0));
        out.put(forces_N(e.id, 1));
        if (migrant) {
          for (int c = 0; c < carried_columns; ++c) out.put((*carried)(e.id, c));
          owner[e.id] = e.dest;
        }
      }
    }
  } catch (...) {
    local_failure = std::current_exception();
  }
  if (local_failure)
    for (Bytes& b : send_buffers) b.clear();
  std::int64_t bytes = 0;
  for (const Bytes& b : send_buffers) bytes += static_cast<std::int64_t>(b.size());
  stats.rank_traffic[rank].halo_bytes += bytes;
  stats.rank_traffic[rank].halo_messages += static_cast<std::int64_t>(peers.size());
  const auto t0 = Clock::now();
  ranks->exchange(peers, send_buffers, receive_buffers);
  communicated(t0);
  for (std::size_t i = 0; i < peers.size(); ++i) peer_slot[peers[i]] = -1;
  try {
    for (std::size_t i = 0; i < peers.size(); ++i) unpackExports(peers[i], receive_buffers[i], carried_columns);
  } catch (...) {
    if (!local_failure) local_failure = std::current_exception();
  }
}

void PartitionedWorld::Impl::unpackExports(int from_rank, const Bytes& message, int carried_columns) {
  ByteReader in(message, 0, message.size());
  while (!in.done()) {
    const int id = in.get<std::int32_t>();
    const std::int32_t dest_and_bit = in.get<std::int32_t>();
    const int dest = dest_and_bit & ~kMigrantBit;
    if (id < 0 || id >= n || !isLocal(dest))
      throw ContractError("PartitionedWorld: rank " + std::to_string(from_rank) + " sent robot " + std::to_string(id) +
                          " for strip " + std::to_string(dest) + " to rank " + std::to_string(rank));
    states[current][id] = in.get<BodyState>();
    remote_forces_N(id, 0) = in.get<double>();
    remote_forces_N(id, 1) = in.get<double>();
    if ((dest_and_bit & kMigrantBit) != 0)
      for (int c = 0; c < carried_columns; ++c) (*carried)(id, c) = in.get<double>();
    if (!from_remote[id]) {
      from_remote[id] = 1;
      received_ids.push_back(id);
    }
    remote_incoming[dest].push_back(id);
  }
}

// Every rank's robots (id, state, by owning strip) to every rank; with `everything`, also the
// strips' counters, this rank's traffic and its contacts (the pairs across a cut deferred until
// every owner's state is here). The first word is this rank's failure flag.
void PartitionedWorld::Impl::gather(bool everything) {
  gather_mine.clear();
  ByteWriter out(gather_mine);
  out.put<std::int32_t>(local_failure ? 1 : 0);
  int touching = 0;
  float deepest = 0.0f;
  if (!local_failure) {
    for (int q = first_local; q < end_local; ++q) {
      const Region& g = *regions[q];
      out.put<std::int32_t>(static_cast<std::int32_t>(g.owned.size()));
      for (const Member& m : g.owned) {
        out.put<std::int32_t>(m.id);
        out.put(states[current][m.id]);
      }
    }
    if (everything) {
      deferred_pairs.clear();
      for (int q = first_local; q < end_local; ++q) {
        const Region& g = *regions[q];
        out.put(StripCounters{g.migrations, g.rebalance_moves, g.ghosts_created, g.step_s, g.exchange_s, g.cpu_s,
                              g.step_cpu_s});
        stripContacts(q, touching, deepest, &deferred_pairs);
      }
      out.put<std::int32_t>(touching);
      out.put(deepest);
      out.put<std::int32_t>(static_cast<std::int32_t>(deferred_pairs.size()));
      for (const std::int32_t id : deferred_pairs) out.put(id);
      RankTraffic& mine = stats.rank_traffic[rank];
      mine.gather_bytes += static_cast<std::int64_t>(out.size() + sizeof(RankTraffic));
      out.put(mine);
    } else {
      stats.rank_traffic[rank].gather_bytes += static_cast<std::int64_t>(out.size());
    }
  }
  const auto t0 = Clock::now();
  ranks->allgather(gather_mine, gather_all, gather_offsets);
  communicated(t0);

  std::fill(failed_ranks.begin(), failed_ranks.end(), 0);
  for (int r = 0; r < rank_count; ++r) {
    ByteReader in(gather_all, gather_offsets[r], gather_offsets[r + 1]);
    failed_ranks[r] = in.get<std::int32_t>() != 0 ? 1 : 0;
  }
  if (std::find(failed_ranks.begin(), failed_ranks.end(), 1) != failed_ranks.end()) {
    peer_failed = true;  // the substep's sum (or the synchronise, below) stops every rank
    return;
  }
  try {
    unpackGathered(everything, touching, deepest);
  } catch (...) {
    local_failure = std::current_exception();
  }
}

void PartitionedWorld::Impl::unpackGathered(bool everything, int touching, float deepest) {
  all_deferred_pairs.clear();
  for (int r = 0; r < rank_count; ++r) {
    ByteReader in(gather_all, gather_offsets[r], gather_offsets[r + 1]);
    in.get<std::int32_t>();
    const int first_strip = static_cast<int>(static_cast<long long>(r) * k / rank_count);
    const int end_strip = static_cast<int>(static_cast<long long>(r + 1) * k / rank_count);
    for (int q = first_strip; q < end_strip; ++q) {
      const int count = in.get<std::int32_t>();
      for (int j = 0; j < count; ++j) {
        const int id = in.get<std::int32_t>();
        const BodyState s = in.get<BodyState>();
        if (id < 0 || id >= n) throw ContractError("PartitionedWorld: rank " + std::to_string(r) + " sent robot " + std::to_string(id));
        if (r == rank) continue;
        storeState(id, s, states[current]);
        owner[id] = q;
      }
    }
    if (!everything) continue;
    for (int q = first_strip; q < end_strip; ++q) {
      const StripCounters counters = in.get<StripCounters>();
      if (r != rank) strip_counters[q] = counters;
    }
    touching += r == rank ? 0 : in.get<std::int32_t>();
    if (r == rank) in.get<std::int32_t>();
    const float their_deepest = in.get<float>();
    deepest = std::max(deepest, their_deepest);
    const int pair_ids = in.get<std::int32_t>();
    for (int j = 0; j < pair_ids; ++j) all_deferred_pairs.push_back(in.get<std::int32_t>());
    const RankTraffic traffic = in.get<RankTraffic>();
    if (r != rank) stats.rank_traffic[r] = traffic;
  }
  if (!everything) return;
  for (std::size_t j = 0; j + 1 < all_deferred_pairs.size(); j += 2)
    deepest = std::max(deepest, crossOverlap(all_deferred_pairs[j], all_deferred_pairs[j + 1]));
  contacts.touching_pairs = touching;
  contacts.max_penetration_m = deepest * (1.0 / scale);
  contacts_stale = false;
}

void PartitionedWorld::carryAcrossRanks(PointArray* per_robot) {
  if (per_robot != nullptr && per_robot->rows() != impl_->n)
    throw ContractError("PartitionedWorld::carryAcrossRanks: " + std::to_string(per_robot->rows()) + " rows, need " +
                        std::to_string(impl_->n));
  impl_->carried = per_robot;
}

void PartitionedWorld::synchronise() {
  Impl& w = *impl_;
  if (w.ranks == nullptr) return;
  if (w.stopped) throw ContractError("PartitionedWorld::synchronise after a rank failed");
  w.gather(true);
  if (w.local_failure || w.peer_failed) w.throwIfAnyRankFailed(w.failed_ranks);
}

void PartitionedWorld::noteLocalFailure(std::exception_ptr error) {
  Impl& w = *impl_;
  if (!error) return;
  if (w.ranks == nullptr) std::rethrow_exception(error);  // one process: nobody to tell
  if (!w.local_failure) w.local_failure = error;
}

int PartitionedWorld::ranks() const { return impl_->rank_count; }
bool PartitionedWorld::regionIsLocal(int region) const { return impl_->isLocal(region); }

const PointArray& PartitionedWorld::positions() const { return impl_->positions_m; }
const PointArray& PartitionedWorld::velocities() const { return impl_->velocities_m_per_s; }
const ContactStats& PartitionedWorld::contacts() const {
  if (impl_->contacts_stale) impl_->updateContacts();
  return impl_->contacts;
}
double PartitionedWorld::box2dStepSeconds() const { return impl_->stats.parallel_wall_s; }

const PartitionStats& PartitionedWorld::stats() const {
  Impl& w = *impl_;
  PartitionStats& s = w.stats;
  s.substeps = w.substep_index;
  s.migrations = s.rebalance_moves = s.ghosts_created = 0;
  for (int q = 0; q < w.k; ++q) {
    const Impl::Region& g = *w.regions[q];
    const StripCounters c = w.isLocal(q) ? StripCounters{g.migrations, g.rebalance_moves, g.ghosts_created, g.step_s,
                                                         g.exchange_s, g.cpu_s, g.step_cpu_s}
                                         : w.strip_counters[q];  // as the other rank last reported it
    s.migrations += c.migrations;
    s.rebalance_moves += c.rebalance_moves;
    s.ghosts_created += c.ghosts_created;
    s.region_step_s[q] = c.step_s;
    s.region_exchange_s[q] = c.exchange_s;
    s.region_cpu_s[q] = c.cpu_s;
    s.region_step_cpu_s[q] = c.step_cpu_s;
  }
  s.cuts_m.clear();
  for (int j = 1; j < w.k; ++j) s.cuts_m.push_back(w.cuts[j] / w.scale + (w.axis == 0 ? w.frame.centre_m.x() : w.frame.centre_m.y()));
  return s;
}

void PartitionedWorld::freezeRobot(int index) {
  Impl& w = *impl_;
  if (index < 0 || index >= w.n)
    throw ContractError("PartitionedWorld::freezeRobot index " + std::to_string(index) + ": need 0 to " +
                        std::to_string(w.n - 1));
  if (w.frozen[index]) return;
  if (w.contacts_stale) w.updateContacts();  // the stats of the step, before bodies change type
  w.frozen[index] = 1;
  for (auto& g : w.regions) {
    for (auto* list : {&g->owned, &g->ghosts}) {
      const auto it = std::lower_bound(list->begin(), list->end(), index,
                                       [](const Member& m, int id) { return m.id < id; });
      if (it != list->end() && it->id == index) it->body->SetType(b2_staticBody);  // zeroes its velocity
    }
  }
  BodyState& s = w.states[w.current][index];
  s.vx = s.vy = s.w = 0.0f;
  w.velocities_m_per_s.row(index).setZero();
}

bool PartitionedWorld::isFrozen(int index) const {
  return index >= 0 && index < impl_->n && impl_->frozen[index] != 0;
}

double PartitionedWorld::maxSafeSpeed(double substep_s) const { return b2_maxTranslation / (impl_->scale * substep_s); }
double PartitionedWorld::noiseSpeedBound() const { return engine::noiseSpeedBound(impl_->description.noise); }
int PartitionedWorld::box2dStepsPerSubstep(double substep_s) const {
  return box2dStepsForNoise(impl_->description.noise, impl_->scale, substep_s);
}

int PartitionedWorld::regionOf(int robot) const {
  if (robot < 0 || robot >= impl_->n)
    throw ContractError("PartitionedWorld::regionOf robot " + std::to_string(robot) + ": need 0 to " +
                        std::to_string(impl_->n - 1));
  return impl_->owner[robot];
}

int PartitionedWorld::ghostCount() const {
  if (impl_->ranks != nullptr) return static_cast<int>(impl_->ghosts_everywhere);
  std::size_t ghosts = 0;
  for (const auto& g : impl_->regions) ghosts += g->ghosts.size();
  return static_cast<int>(ghosts);
}

}  // namespace swarm::engine
