// report/report.h: OUT/report.html from a run's output folder.
#include <pybind11/pybind11.h>
#include <pybind11/stl/filesystem.h>

#include "python/bindings.h"
#include "report/report.h"

namespace py = pybind11;

namespace meshcap::python {

void BindReport(py::module_& m) {
  m.def(
      "write_report",
      // Paths as strings: an empty pathlib.Path would arrive as "." (the working folder).
      [](const std::filesystem::path& out, const std::string& ground_truth,
         const std::string& html) {
        const std::filesystem::path page =
            html.empty() ? out / "report.html" : std::filesystem::path(html);
        ReportData data;
        size_t bytes = 0;
        {
          py::gil_scoped_release release;
          data = LoadReportData(out, ground_truth);
          bytes = WriteReport(data, page);
        }
        return py::dict(py::arg("path") = page.string(), py::arg("bytes") = bytes,
                        py::arg("ground_truth") = data.ground_truth.has_value(),
                        py::arg("note") = data.ground_truth_note);
      },
      py::arg("out"), py::kw_only(), py::arg("ground_truth") = "", py::arg("html") = "",
      "meshcap report: writes OUT/report.html (or `html`) from OUT's tracks.npz, anim.pc2, "
      "metrics.json and run.json; ground_truth: a ground_truth/ folder (default: the "
      "capture's). Returns dict path, bytes, ground_truth (used or not), note");
}

}  // namespace meshcap::python
