#include <pybind11/eigen.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "io/calibration.h"
#include "io/calibration_import.h"
#include "io/capture.h"
#include "io/capture_check.h"
#include "python/bindings.h"
#include "python/progress.h"

namespace py = pybind11;

namespace meshcap::python {

void BindIo(py::module_& m) {
  py::class_<Calibration>(m, "Calibration")
      .def(py::init<>())
      .def_readwrite("fps", &Calibration::fps)
      .def_readwrite("cameras", &Calibration::cameras)
      .def_readonly("warnings", &Calibration::warnings)
      .def("find", &Calibration::Find, py::return_value_policy::reference_internal);
  m.def("read_calibration", &ReadCalibrationJson, py::arg("path"),
        "Read calibration.json (meshcap.calibration.v1); ValueError names file, camera, field");
  m.def(
      "read_calibration_any",
      [](const std::filesystem::path& path, double fps, double scale,
         std::pair<int, int> size, std::pair<int, int> resize,
         const std::filesystem::path& fit_frames) {
        const CalibrationImportOptions options{
            .fps = fps, .translation_scale = scale, .width = size.first, .height = size.second,
            .resize_width = resize.first, .resize_height = resize.second,
            .fit_frames = fit_frames};
        std::string error;
        if (!options.Check(&error)) throw std::invalid_argument(error);
        return ReadCalibrationAny(path, options);
      },
      py::arg("path"), py::kw_only(), py::arg("fps") = CalibrationImportOptions{}.fps,
      py::arg("scale") = CalibrationImportOptions{}.translation_scale,
      py::arg("size") = std::pair<int, int>{0, 0}, py::arg("resize") = std::pair<int, int>{0, 0},
      py::arg("fit_frames") = std::filesystem::path(),
      "What `meshcap calib convert` reads: calibration.json, a Pose2Sim/Anipose .toml, EasyMocap "
      "intri.yml + extri.yml or their folder; size = (W, H) for EasyMocap files without it, "
      "resize = (W, H) rescales every camera to resized frames, fit_frames = a capture folder "
      "each camera to its frames there; ValueError names file, camera");
  m.def("write_calibration", &WriteCalibrationJson, py::arg("calibration"), py::arg("path"));

  py::enum_<FrameSourceKind>(m, "FrameSourceKind")
      .value("IMAGE_FOLDER", FrameSourceKind::kImageFolder)
      .value("VIDEO", FrameSourceKind::kVideo);
  py::class_<CameraSource>(m, "CameraSource")
      .def_readonly("name", &CameraSource::name)
      .def_readonly("kind", &CameraSource::kind)
      .def_readonly("frames", &CameraSource::frames)
      .def_readonly("video", &CameraSource::video)
      .def_readonly("background", &CameraSource::background)
      .def_readonly("masks", &CameraSource::masks)
      .def_readonly("frame_count", &CameraSource::frame_count);
  py::class_<Capture>(m, "Capture")
      .def_readonly("root", &Capture::root)
      .def_readonly("calibration", &Capture::calibration)
      .def_readonly("cameras", &Capture::cameras)
      .def_readonly("frame_count", &Capture::frame_count)
      .def_readonly("scan", &Capture::scan)
      .def_readonly("has_ground_truth", &Capture::has_ground_truth)
      .def_readonly("warnings", &Capture::warnings);
  m.def(
      "open_capture",
      [](const std::filesystem::path& root, bool trim) {
        py::gil_scoped_release release;
        return OpenCapture(root, {.trim = trim});
      },
      py::arg("root"), py::arg("trim") = false,
      "Open and validate a capture folder (SPEC section 1)");
  m.def(
      "check_capture",
      [](const std::filesystem::path& root, bool trim, const py::object& progress) {
        return WithProgress(progress, [&](const ProgressCallback& callback) {
          // Frame 0, plates and mask 0 judged with the rest, not stopping the opening.
          return CheckCaptureImages(
              OpenCapture(root, {.trim = trim, .check_frame_sizes = false}), callback);
        });
      },
      py::arg("root"), py::arg("trim") = false, py::arg("progress") = py::none(),
      "Decode every frame, plate and mask of a capture as a run would; returns one message per "
      "unusable image (file, camera, frame), [] when all are fine. progress(dict) -> False "
      "cancels (meshcap.CancelledError)");
}

}  // namespace meshcap::python
