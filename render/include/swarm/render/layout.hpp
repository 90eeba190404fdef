// Which panels a frame shows, how they are arranged, and the scales every frame of a video shares.
#pragma once

#include <string>
#include <vector>

namespace swarm::render {

enum class Panel { Swarm, Density, Target, Field, Local };

// Scales fixed for a whole video (and across a figure's columns), so that colours and arrow
// lengths mean the same in every frame. 0 = taken from the snapshot being drawn.
struct DisplayScales {
  double speed_max_m_per_s = 0;    // top of the swarm's speed colour bar
  double arrow_speed_m_per_s = 0;  // the speed drawn as one arrow step of the field
  double density_max_per_m2 = 0;   // top of the density / target colour bar
};

struct Layout {
  std::vector<Panel> panels{Panel::Swarm, Panel::Density, Panel::Target, Panel::Field};
  int columns = 4;  // Grid: panels fill a grid row by row
  // Grid: as written. Auto: the arrangement (a grid of any shape, or one large panel with the
  // others beside it) that gives the panels the most area in the frame's aspect ratio. Focus: the
  // first panel large, the others in a grid beside it (right of it in a wide frame, below in a tall one).
  enum class Arrangement { Grid, Auto, Focus } arrangement = Arrangement::Grid;
  enum class RobotColoring { Speed, Palette } coloring = RobotColoring::Speed;
  bool overlay = true;  // banner with simulated time and L2 error
  DisplayScales scales;
};

// "swarm,density,target,field" (one row) or "swarm,density/target,field" ("/" starts a new row; every
// row must hold the same number of panels); "auto" (swarm, field, density, target arranged to fill the
// frame), "auto:PANELS" or "focus:PANELS" (PANELS comma-separated). Names are case-insensitive;
// "estimate" = density, "target" = "p_star", "field" = "velocity", "local" = one robot's own estimate
// (distributed estimators). Throws InputError naming the bad panel and the valid ones.
Layout parseLayout(const std::string& spec);

const char* panelName(Panel panel);

}  // namespace swarm::render
