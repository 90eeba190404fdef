// Everything the scenario layer uses from render/.
#pragma once

#include "swarm/render/frame_output.hpp"
#include "swarm/render/layout.hpp"
#include "swarm/render/plots.hpp"
#include "swarm/render/png_writer.hpp"
#include "swarm/render/renderer.hpp"
#include "swarm/render/scene.hpp"
#include "swarm/render/snapshot.hpp"
#include "swarm/render/svg.hpp"
