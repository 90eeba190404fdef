// Spec strings through makeTargetDensity: only InputError may come out, and every density it
// returns keeps the contract. image: specs are rejected up front to keep the fuzzer off the
// filesystem (png_target_fuzz covers the image path).
#include "density_check.hpp"

#include <swarm/control/target.hpp>

#include <cstddef>
#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string spec(reinterpret_cast<const char*>(data), size);
  if (spec.rfind("image:", 0) == 0) return -1;  // -1: not added to the corpus
  const swarm::control::Grid grid{24, 16, 1.5, 1.0};  // small, and not square
  try {
    swarm::fuzz::checkDensity(grid, swarm::control::makeTargetDensity(spec, grid, {}, {}));
  } catch (const swarm::InputError&) {
  }
  return 0;
}
