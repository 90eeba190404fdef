// Paper-style figures written as PNG.
#pragma once

#include <string>
#include <vector>

#include "swarm/render/snapshot.hpp"

namespace swarm::render {

// Fig. 1b: l2_error vs t, log y axis (decades 10^k with minor ticks), labelled axes. Software-drawn.
void writeErrorPlot(const std::string& path, const std::vector<double>& t_s, const std::vector<double>& l2_error,
                    const std::string& title = "");
Image drawErrorPlot(const std::vector<double>& t_s, const std::vector<double>& l2_error, const std::string& title,
                    int width_px = 960, int height_px = 540);

// Fig. 2: rows swarm / estimated density / velocity field, one column per snapshot, time labelled.
void writeSnapshotFigure(const std::string& path, const std::vector<Snapshot>& snapshots, int panel_px = 400);
Image drawSnapshotFigure(const std::vector<Snapshot>& snapshots, int panel_px = 400);

}  // namespace swarm::render
