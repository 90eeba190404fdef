// Paper-style figures as scenes, written as PNG and SVG (svg.hpp): the error plot (the paper's
// Fig. 1b) and the snapshot figure (Fig. 2), drawn on the CPU (no GL).
#pragma once

#include <string>
#include <vector>

#include "swarm/render/layout.hpp"
#include "swarm/render/scene.hpp"
#include "swarm/render/snapshot.hpp"

namespace swarm::render {

// --- Fig. 1b: the L2 error against time ---------------------------------------------------------

struct ErrorPlotOptions {
  std::string title;
  std::string y_label = "L2 error \u2016p\u0302 \u2212 p*\u2016 (1/m)";
  std::vector<double> switch_times_s;  // target switches, drawn as dashed vertical lines
  std::string switch_kind = "switch";  // in the legend as "target <kind>" ("knot" for an interpolated sequence)
  int width_px = 960, height_px = 540;
};

// Log y axis: decades labelled 10^k over two decades or more, labels between decades below that
// (a range 1.4..2.7 reads 1.5, 2, 2.5); non-positive values leave gaps. Throws InputError for
// mismatched series or a size below 200x150.
Scene errorPlotScene(const std::vector<double>& t_s, const std::vector<double>& l2_error, const ErrorPlotOptions& options);
Image drawErrorPlot(const std::vector<double>& t_s, const std::vector<double>& l2_error, const std::string& title,
                    int width_px = 960, int height_px = 540);
// Writes path (PNG) and path with .svg.
void writeErrorPlot(const std::string& path, const std::vector<double>& t_s, const std::vector<double>& l2_error,
                    const ErrorPlotOptions& options);
void writeErrorPlot(const std::string& path, const std::vector<double>& t_s, const std::vector<double>& l2_error,
                    const std::string& title = "");

// --- scales -------------------------------------------------------------------------------------------

// The field speed a single frame would draw one arrow step long: the 95th percentile of the speeds at
// the arrow positions, over 0.9 (0 without a field). Runs fix one scale for all frames from it.
double fieldArrowSpeed(const GridField& vx, const GridField& vy);

// --- Fig. 2: snapshots in columns, chosen rows ------------------------------------------------------

enum class FigureRow { Swarm, Density, Target, Field, Error };

// "swarm,density,target,field,error" (any subset, in any order, each once). Throws InputError
// naming the bad row and the valid ones.
std::vector<FigureRow> parseFigureRows(const std::string& spec);
const char* figureRowName(FigureRow row);

struct FigureOptions {
  std::vector<FigureRow> rows{FigureRow::Swarm, FigureRow::Density, FigureRow::Field};
  int panel_px = 400;          // side of one arena panel; the type is 6% of it (24 px at 400)
  // Scales shared by every column (0 = from the snapshots: the largest speed, the largest density, the
  // median over the columns of the field's 95th-percentile speed).
  DisplayScales scales;
  Layout::RobotColoring coloring = Layout::RobotColoring::Speed;
  // The error row: the run's error curve with the columns' times marked and the switches dashed.
  std::vector<double> error_t_s, error_values;
  std::vector<double> switch_times_s;
  std::string switch_kind = "switch";  // written at each switch line ("knot" for an interpolated sequence)
  std::string error_label = "\u2016p\u0302 \u2212 p*\u2016 (1/m)";
};

// One column per snapshot (its time on top), one row per FigureRow (its name at the left); axis ticks
// in metres on the outer panels; every row's colour bar (or the arrow legend) drawn once at its right,
// on one scale for all columns; obstacles on every panel. Throws InputError without snapshots, for a
// panel size outside 64..4096, or an error row without error data.
Scene figureScene(const std::vector<Snapshot>& snapshots, const FigureOptions& options);
Image drawSnapshotFigure(const std::vector<Snapshot>& snapshots, const FigureOptions& options);
Image drawSnapshotFigure(const std::vector<Snapshot>& snapshots, int panel_px = 400);
// Writes path (PNG) and path with .svg.
void writeSnapshotFigure(const std::string& path, const std::vector<Snapshot>& snapshots, const FigureOptions& options);
void writeSnapshotFigure(const std::string& path, const std::vector<Snapshot>& snapshots, int panel_px = 400);

}  // namespace swarm::render
