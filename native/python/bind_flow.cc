// meshcap._core.compute_flow / flow_validity_mask / read_flo / write_flo (numpy in and out).
#include <pybind11/numpy.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cstring>

#include "flow/flow.h"
#include "io/flo.h"
#include "python/bindings.h"
#include "util/error.h"

namespace py = pybind11;

namespace meshcap::python {

namespace {

// Zero-copy cv::Mat header on a C-contiguous HxW or HxWxC uint8/float32 image (C = 1 or 3).
cv::Mat ImageHeader(const py::array& array, const char* name) {
  if (array.ndim() != 2 && array.ndim() != 3) {
    ThrowInvalid(name, ": expected an HxW or HxWx3 image, got ", array.ndim(), " dimensions");
  }
  const int channels = array.ndim() == 3 ? int(array.shape(2)) : 1;
  if (channels != 1 && channels != 3)
    ThrowInvalid(name, ": expected 1 or 3 channels, got ", channels);
  int depth = -1;
  if (array.dtype().is(py::dtype::of<uint8_t>())) depth = CV_8U;
  if (array.dtype().is(py::dtype::of<float>())) depth = CV_32F;
  if (depth < 0) ThrowInvalid(name, ": dtype must be uint8 or float32");
  if (!(array.flags() & py::array::c_style)) ThrowInvalid(name, ": array must be C-contiguous");
  return cv::Mat(int(array.shape(0)), int(array.shape(1)), CV_MAKETYPE(depth, channels),
                 const_cast<void*>(array.data()));
}

py::array_t<float> FlowToNumpy(const cv::Mat& flow) {
  py::array_t<float> out({flow.rows, flow.cols, 2});
  for (int y = 0; y < flow.rows; ++y) {
    std::memcpy(out.mutable_data(y), flow.ptr<float>(y), sizeof(float) * 2 * flow.cols);
  }
  return out;
}

cv::Mat FlowHeader(const py::array_t<float, py::array::c_style | py::array::forcecast>& flow,
                   const char* name) {
  if (flow.ndim() != 3 || flow.shape(2) != 2) ThrowInvalid(name, ": expected an HxWx2 flow");
  return cv::Mat(int(flow.shape(0)), int(flow.shape(1)), CV_32FC2, const_cast<float*>(flow.data()));
}

}  // namespace

void BindFlow(py::module_& m) {
  m.def(
      "compute_flow",
      [](const py::array& a, const py::array& b, const std::string& backend,
         const py::kwargs& kwargs) {
        FlowOptions options;
        options.backend = ParseFlowBackend(backend);
        for (const auto& [key, value] : kwargs) {
          SetFlowOption(&options, key.cast<std::string>(), value.cast<double>());
        }
        const cv::Mat ma = ImageHeader(a, "a"), mb = ImageHeader(b, "b");
        cv::Mat flow;
        {
          py::gil_scoped_release release;
          flow = ComputeFlow(ma, mb, options);
        }
        return FlowToNumpy(flow);
      },
      py::arg("a"), py::arg("b"), py::arg("backend") = "fast",
      "Dense optical flow a -> b: a(x) ~ b(x + u(x)). a, b: HxW or HxWx3 uint8 (or float32 in "
      "0..255), colour in OpenCV's BGR order. backend: 'fast' (DIS) or 'brox'. Keyword arguments "
      "set FlowOptions fields by name (alpha=..., outer_iterations=...). Returns HxWx2 float32 "
      "(dx, dy) in pixels. ValueError for bad input or options.");
  m.def(
      "flow_validity_mask",
      [](const py::array_t<float, py::array::c_style | py::array::forcecast>& forward,
         const py::array_t<float, py::array::c_style | py::array::forcecast>& backward,
         const py::array& a, const py::array& b, double max_fb_error, double max_warp_error,
         const std::optional<py::array_t<uint8_t, py::array::c_style | py::array::forcecast>>&
             silhouette_b) {
        FlowValidityOptions options;
        options.max_fb_error = max_fb_error;
        options.max_warp_error = max_warp_error;
        const cv::Mat f = FlowHeader(forward, "forward"), r = FlowHeader(backward, "backward");
        const cv::Mat ma = ImageHeader(a, "a"), mb = ImageHeader(b, "b");
        cv::Mat silhouette;
        if (silhouette_b) {
          if (silhouette_b->ndim() != 2) ThrowInvalid("silhouette_b: expected an HxW uint8 mask");
          silhouette = cv::Mat(int(silhouette_b->shape(0)), int(silhouette_b->shape(1)), CV_8UC1,
                               const_cast<uint8_t*>(silhouette_b->data()));
        }
        cv::Mat mask;
        {
          py::gil_scoped_release release;
          mask = FlowValidityMask(f, r, ma, mb, options, silhouette);
        }
        py::array_t<uint8_t> out({mask.rows, mask.cols});
        for (int y = 0; y < mask.rows; ++y) {
          std::memcpy(out.mutable_data(y), mask.ptr<uint8_t>(y), mask.cols);
        }
        return out;
      },
      py::arg("forward"), py::arg("backward"), py::arg("a"), py::arg("b"),
      py::arg("max_fb_error") = FlowValidityOptions().max_fb_error,
      py::arg("max_warp_error") = FlowValidityOptions().max_warp_error,
      py::arg("silhouette_b") = py::none(),
      "HxW uint8 mask, 255 where the flow a -> b passes the forward-backward check [px], the warp "
      "test [grey levels] and lands inside silhouette_b (if given).");
  m.def(
      "read_flo", [](const std::filesystem::path& path) { return FlowToNumpy(ReadFlo(path)); },
      py::arg("path"), "Read a Middlebury .flo file: HxWx2 float32, NaN where unknown");
  m.def(
      "write_flo",
      [](const std::filesystem::path& path,
         const py::array_t<float, py::array::c_style | py::array::forcecast>& flow) {
        WriteFlo(path, FlowHeader(flow, "flow"));
      },
      py::arg("path"), py::arg("flow"), "Write an HxWx2 float32 flow as Middlebury .flo");
}

}  // namespace meshcap::python
