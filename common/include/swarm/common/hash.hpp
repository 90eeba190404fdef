// FNV-1a over raw bytes, for pinning bitwise determinism in tests and summaries.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace swarm {

inline std::uint64_t hashBytes(const void* data, std::size_t size,
                               std::uint64_t hash = 0xcbf29ce484222325ull) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) {
    hash ^= bytes[i];
    hash *= 0x100000001b3ull;
  }
  return hash;
}

template <class Matrix>
std::uint64_t hashArray(const Matrix& m) {
  return hashBytes(m.data(), sizeof(typename Matrix::Scalar) * static_cast<std::size_t>(m.size()));
}

}  // namespace swarm
