// A Scene as an SVG document (written by the project itself, no library): the vector twin of the
// PNG the CPU rasteriser or the GL renderer draws from the same scene. Heat maps are embedded PNG
// images (one pixel per cell, drawn pixelated); text uses the DejaVu Sans font by name, with the
// same metrics as the raster text; a scene with more discs than max_vector_discs embeds its
// rasterised picture (at 2x) under the text instead of one <circle> per robot.
#pragma once

#include <cstddef>
#include <string>

#include "swarm/render/scene.hpp"

namespace swarm::render {

struct SvgOptions {
  std::size_t max_vector_discs = 200000;
};

std::string sceneToSvg(const Scene& scene, const SvgOptions& options = {});
// Atomic like writePng: path.tmp-<pid>-<n>, then rename. Throws std::runtime_error naming the path.
void writeSvg(const std::string& path, const Scene& scene, const SvgOptions& options = {});

// Base64 of bytes (RFC 4648, with padding), for data: URIs.
std::string base64(const unsigned char* data, std::size_t size);

}  // namespace swarm::render
