// Line charts from Python with the renderer the executables plot with (render/line_plot.hpp), so
// examples draw their figures without matplotlib, which swarmfield does not depend on.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bindings.hpp"

#include <swarm/render/line_plot.hpp>

#include <string>
#include <vector>

namespace py = pybind11;

namespace swarm::python {

void bindPlots(py::module_& m) {
  m.def(
      "_write_line_plot",
      [](const std::string& path, const py::list& series, const std::string& title, const std::string& x_label,
         const std::string& y_label, bool log_y, int width, int height) {
        std::vector<render::PlotSeries> curves;
        for (const py::handle& item : series) {
          const py::dict d = py::reinterpret_borrow<py::dict>(item);
          render::PlotSeries s;
          s.label = d.contains("label") ? d["label"].cast<std::string>() : "";
          s.x = d["x"].cast<std::vector<double>>();
          s.y = d["y"].cast<std::vector<double>>();
          if (d.contains("y_low")) s.y_low = d["y_low"].cast<std::vector<double>>();
          if (d.contains("y_high")) s.y_high = d["y_high"].cast<std::vector<double>>();
          if (s.x.size() != s.y.size())
            throw InputError("write_line_plot: series '" + s.label + "' has " + std::to_string(s.x.size()) +
                             " x values and " + std::to_string(s.y.size()) + " y values");
          curves.push_back(std::move(s));
        }
        render::LinePlotOptions options;
        options.title = title;
        options.x_label = x_label;
        options.y_label = y_label;
        options.log_y = log_y;
        options.width_px = width;
        options.height_px = height;
        py::gil_scoped_release release;
        render::writeLinePlot(path, curves, options);
      },
      py::arg("path"), py::arg("series"), py::arg("title"), py::arg("x_label"), py::arg("y_label"), py::arg("log_y"),
      py::arg("width"), py::arg("height"));
}

}  // namespace swarm::python
