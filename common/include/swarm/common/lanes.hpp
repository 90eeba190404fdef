// Four doubles as one GCC vector: one AVX2 register inside a target_clones("avx2") function, two
// SSE2 halves otherwise, the same IEEE operations either way. Passed by reference (a vector by
// value changes the ABI between the clones). Header-only.
#pragma once

#include <cstring>

namespace swarm {

using Lanes = double __attribute__((vector_size(32)));
using LaneInts = long long __attribute__((vector_size(32)));

inline void loadLanes(const double* p, Lanes& v) { std::memcpy(&v, p, sizeof v); }
inline void storeLanes(double* p, const Lanes& v) { std::memcpy(p, &v, sizeof v); }

// e^x in each lane, for x clamped to [-708, 709] (e^x stays a normal double). x = k ln 2 + r with
// k = round(x / ln 2) and ln 2 split in two (Cody and Waite: k ln2_hi is exact), |r| <= ln 2 / 2;
// e^r by its Taylor series to r^13 in Horner form (the first term left out is below 2e-18), times
// 2^k written into the exponent bits. Adds and multiplies only (no FMA), so every instruction set
// gives the same bits. Within 2 ulp of std::exp (tests/common/lanes_test.cpp).
[[gnu::always_inline]] inline void expLanes(const Lanes& x_in, Lanes& out) {
  constexpr double kLog2e = 1.4426950408889634;
  constexpr double kLn2Hi = 6.93147180369123816490e-01;  // 0x3fe62e42fee00000: 21 trailing zero bits
  constexpr double kLn2Lo = 1.90821492927058770002e-10;
  constexpr double kShifter = 6755399441055744.0;        // 1.5 * 2^52: t + kShifter rounds t to an integer
  Lanes x = x_in;
  const Lanes lo = {-708.0, -708.0, -708.0, -708.0}, hi = {709.0, 709.0, 709.0, 709.0};
  x = x < lo ? lo : x;
  x = x > hi ? hi : x;
  const Lanes shifted = x * kLog2e + kShifter;
  const Lanes k = shifted - kShifter;
  const Lanes r = (x - k * kLn2Hi) - k * kLn2Lo;
  constexpr double c[14] = {1.0,
                            1.0,
                            1.0 / 2,
                            1.0 / 6,
                            1.0 / 24,
                            1.0 / 120,
                            1.0 / 720,
                            1.0 / 5040,
                            1.0 / 40320,
                            1.0 / 362880,
                            1.0 / 3628800,
                            1.0 / 39916800,
                            1.0 / 479001600,
                            1.0 / 6227020800.0};
  Lanes p = r * c[13] + c[12];
  for (int i = 11; i >= 0; --i) p = p * r + c[i];
  LaneInts bits;
  std::memcpy(&bits, &shifted, sizeof bits);
  constexpr long long kShifterBits = 0x4338000000000000LL;  // the bits of kShifter: k is bits - these
  const LaneInts exponent = (bits - kShifterBits + 1023) << 52;
  Lanes scale;
  std::memcpy(&scale, &exponent, sizeof scale);
  out = p * scale;
}

}  // namespace swarm
