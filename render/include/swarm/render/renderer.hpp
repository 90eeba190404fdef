// Off-screen OpenGL renderer (OSMesa, core profile >= 3.3). Create and use on ONE thread.
#pragma once

#include <memory>

#include "swarm/render/layout.hpp"
#include "swarm/render/scene.hpp"
#include "swarm/render/snapshot.hpp"

namespace swarm::render {

class Renderer {
 public:
  // Throws std::runtime_error with a clear message if OSMesa/GL setup or the font fails.
  // msaa_samples: 0 = no multisampling (discs are still anti-aliased in their shader; lines and arrows
  // are not). 4x smooths every edge but costs ~4-5x the frame time on llvmpipe; used for figures.
  // $SWARM_RENDER_MSAA overrides it.
  Renderer(int width_px, int height_px, int msaa_samples = 0);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // The returned image stays valid until the next call.
  const Image& renderFrame(const Snapshot& snapshot, const Layout& layout);
  // Draws a prepared scene (its size must equal the renderer's).
  const Image& renderScene(const Scene& scene);

  int width() const;
  int height() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace swarm::render
