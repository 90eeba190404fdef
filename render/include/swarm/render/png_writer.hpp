// Fast PNG writer on zlib (Up filter, deflate level 1).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "swarm/render/snapshot.hpp"

namespace swarm::render {

// Encodes `image` into `out` (replaced). Scratch buffers are thread_local, so repeated calls reuse them.
void encodePng(const Image& image, std::vector<std::uint8_t>& out);

// Atomic: writes path.tmp-<pid>-<n> and renames it. Throws std::runtime_error naming the path on failure.
void writePng(const std::string& path, const Image& image);

}  // namespace swarm::render
