// The one seeded random engine: xoshiro256++ seeded through splitmix64, with a
// polar-method normal sampler. Written out here (not std::normal_distribution) so that
// a seed gives bitwise-identical streams on every standard library.
#pragma once

#include <cmath>
#include <cstdint>

namespace swarm {

class Rng {
 public:
  explicit Rng(std::uint64_t seed) { reseed(seed); }

  void reseed(std::uint64_t seed) {
    std::uint64_t x = seed;
    for (auto& word : state_) word = splitMix64(x);
    has_spare_normal_ = false;
  }

  std::uint64_t nextU64() {
    const std::uint64_t result = rotl(state_[0] + state_[3], 23) + state_[0];
    const std::uint64_t t = state_[1] << 17;
    state_[2] ^= state_[0];
    state_[3] ^= state_[1];
    state_[1] ^= state_[2];
    state_[0] ^= state_[3];
    state_[2] ^= t;
    state_[3] = rotl(state_[3], 45);
    return result;
  }

  // Uniform on [0, 1), 53 random bits.
  double uniform() { return static_cast<double>(nextU64() >> 11) * 0x1.0p-53; }

  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

  // Standard normal, Marsaglia polar method.
  double normal() {
    if (has_spare_normal_) {
      has_spare_normal_ = false;
      return spare_normal_;
    }
    double u, v, s;
    do {
      u = 2.0 * uniform() - 1.0;
      v = 2.0 * uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double scale = std::sqrt(-2.0 * std::log(s) / s);
    spare_normal_ = v * scale;
    has_spare_normal_ = true;
    return u * scale;
  }

  // Standard normal by the Marsaglia-Tsang ziggurat (128 layers): about 4x faster than
  // normal(), a different stream (does not touch the polar method's spare). One 64-bit draw
  // per sample almost always: low 7 bits pick the layer, the high 32 bits the signed abscissa.
  double normalFast();

  // An independent stream derived from this one (for a sub-system that needs its own).
  Rng split() { return Rng(nextU64()); }

  // The seed of stream `index` of a family derived from `seed` (per-chunk streams for
  // parallel loops): a function of (seed, index) only, so streams do not depend on threads.
  static std::uint64_t streamSeed(std::uint64_t seed, std::uint64_t index) {
    std::uint64_t a = index + 0x5851F42D4C957F2Dull;
    const std::uint64_t mixed_index = splitMix64(a);
    std::uint64_t b = seed ^ mixed_index;
    return splitMix64(b);
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  static std::uint64_t splitMix64(std::uint64_t& x) {
    std::uint64_t z = (x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }

  std::uint64_t state_[4]{};
  double spare_normal_ = 0.0;
  bool has_spare_normal_ = false;
};

namespace detail {

struct ZigguratTables {
  std::uint32_t kn[128];
  double wn[128];
  double fn[128];
  ZigguratTables() {
    const double m1 = 2147483648.0;  // 2^31
    const double vn = 9.91256303526217e-3;
    double dn = 3.442619855899, tn = dn;
    const double q = vn / std::exp(-0.5 * dn * dn);
    kn[0] = static_cast<std::uint32_t>((dn / q) * m1);
    kn[1] = 0;
    wn[0] = q / m1;
    wn[127] = dn / m1;
    fn[0] = 1.0;
    fn[127] = std::exp(-0.5 * dn * dn);
    for (int i = 126; i >= 1; --i) {
      dn = std::sqrt(-2.0 * std::log(vn / dn + std::exp(-0.5 * dn * dn)));
      kn[i + 1] = static_cast<std::uint32_t>((dn / tn) * m1);
      tn = dn;
      fn[i] = std::exp(-0.5 * dn * dn);
      wn[i] = dn / m1;
    }
  }
};

inline const ZigguratTables& zigguratTables() {
  static const ZigguratTables tables;
  return tables;
}

}  // namespace detail

inline double Rng::normalFast() {
  constexpr double kR = 3.442619855899;
  const detail::ZigguratTables& t = detail::zigguratTables();
  for (;;) {
    const std::uint64_t bits = nextU64();
    const int iz = static_cast<int>(bits & 127u);
    const auto hz = static_cast<std::int32_t>(static_cast<std::uint32_t>(bits >> 32));
    const std::uint32_t abs_hz =
        hz < 0 ? static_cast<std::uint32_t>(-static_cast<std::int64_t>(hz)) : static_cast<std::uint32_t>(hz);
    const double x = hz * t.wn[iz];
    if (abs_hz < t.kn[iz]) return x;  // inside the layer's rectangle: ~98.8% of draws
    if (iz == 0) {                    // the tail beyond r (Marsaglia's method)
      double tx, ty;
      do {
        tx = -std::log(1.0 - uniform()) / kR;
        ty = -std::log(1.0 - uniform());
      } while (ty + ty < tx * tx);
      return hz > 0 ? kR + tx : -kR - tx;
    }
    // The wedge between the rectangle and the curve.
    if (t.fn[iz] + uniform() * (t.fn[iz - 1] - t.fn[iz]) < std::exp(-0.5 * x * x)) return x;
  }
}

}  // namespace swarm
