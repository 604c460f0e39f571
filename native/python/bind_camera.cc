#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "camera/camera.h"
#include "python/bindings.h"

namespace py = pybind11;

namespace meshcap::python {

void BindCamera(py::module_& m) {
  py::class_<Camera>(m, "Camera", "Calibrated pinhole camera (OpenCV model, cam_from_world R, t)")
      .def(py::init<>())
      .def_readwrite("name", &Camera::name)
      .def_readwrite("width", &Camera::width)
      .def_readwrite("height", &Camera::height)
      .def_readwrite("K", &Camera::K)
      .def_readwrite("dist", &Camera::dist)
      .def_readwrite("R", &Camera::R)
      .def_readwrite("t", &Camera::t)
      .def_property_readonly("center", &Camera::Center)
      .def(
          "project",
          [](const Camera& camera, py::array_t<double, py::array::c_style | py::array::forcecast>
                                       points) {
            // points: N x 3 world -> N x 2 pixels (NaN behind the camera)
            if (points.ndim() != 2 || points.shape(1) != 3)
              throw std::invalid_argument("project: expected an N x 3 array of world points");
            const auto n = points.shape(0);
            py::array_t<double> pixels({n, static_cast<py::ssize_t>(2)});
            auto in = points.unchecked<2>();
            auto out = pixels.mutable_unchecked<2>();
            for (py::ssize_t i = 0; i < n; ++i) {
              Eigen::Vector2d pixel(NAN, NAN);
              camera.Project({in(i, 0), in(i, 1), in(i, 2)}, &pixel);
              out(i, 0) = pixel.x();
              out(i, 1) = pixel.y();
            }
            return pixels;
          },
          py::arg("points"), "Project N x 3 world points to N x 2 pixels (NaN behind camera)")
      .def("ray_direction", &Camera::RayDirection, py::arg("pixel"))
      .def("__repr__", [](const Camera& c) {
        return "<meshcap.Camera '" + c.name + "' " + std::to_string(c.width) + "x" +
               std::to_string(c.height) + ">";
      });
}

}  // namespace meshcap::python
