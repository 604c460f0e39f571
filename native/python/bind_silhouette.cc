// meshcap._core silhouettes and visual hull: SilhouetteOptions, compute_silhouette (numpy in and
// out), SilhouetteExtractor (per capture camera and frame), VisualHullOptions, VisualHull,
// carve_visual_hull (from an extractor's frame or from masks).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cstring>
#include <memory>

#include "io/capture.h"
#include "io/frame_reader.h"
#include "python/bindings.h"
#include "python/progress.h"
#include "silhouette/silhouette.h"
#include "silhouette/visual_hull.h"
#include "util/error.h"

namespace py = pybind11;

namespace meshcap::python {

namespace {

using Image = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>;

cv::Mat ColourHeader(const Image& image, const char* name) {
  if (image.ndim() != 3 || image.shape(2) != 3)
    ThrowInvalid(name, ": expected an HxWx3 uint8 BGR image");
  return cv::Mat(int(image.shape(0)), int(image.shape(1)), CV_8UC3,
                 const_cast<uint8_t*>(image.data()));
}

cv::Mat MaskHeader(const Image& image, const char* name) {
  if (image.ndim() != 2) ThrowInvalid(name, ": expected an HxW uint8 mask");
  return cv::Mat(int(image.shape(0)), int(image.shape(1)), CV_8U,
                 const_cast<uint8_t*>(image.data()));
}

// An 8-bit mask (HxW) or BGR image (HxWx3) as a numpy array of its own.
py::array_t<uint8_t> ToNumpy(const cv::Mat& image) {
  std::vector<py::ssize_t> shape{image.rows, image.cols};
  if (image.channels() > 1) shape.push_back(image.channels());
  py::array_t<uint8_t> out(shape);
  const size_t row = size_t(image.cols) * image.channels();
  for (int y = 0; y < image.rows; ++y) std::memcpy(out.mutable_data(y), image.ptr(y), row);
  return out;
}

// Owns the capture and reader that a SilhouetteExtractor refers to.
struct PyExtractor {
  PyExtractor(Capture c, const SilhouetteOptions& options, size_t cache_bytes)
      : capture(std::move(c)),
        reader(std::make_unique<FrameReader>(capture, FrameReaderOptions{.cache_bytes = cache_bytes})),
        extractor(std::make_unique<SilhouetteExtractor>(capture, *reader, options)) {}
  int CameraIndex(const py::object& camera) const {
    if (py::isinstance<py::str>(camera)) return capture.CameraIndex(camera.cast<std::string>());
    return camera.cast<int>();
  }
  // The silhouette, or the image, of a camera (index or name) at a frame, without the GIL.
  cv::Mat Read(const py::object& camera, int frame, bool silhouette) {
    const int index = CameraIndex(camera);
    py::gil_scoped_release release;
    return silhouette ? extractor->Compute(index, frame) : reader->Frame(index, frame);
  }
  Capture capture;
  std::unique_ptr<FrameReader> reader;
  std::unique_ptr<SilhouetteExtractor> extractor;
};

ProgressCallback WithGil(const py::object& progress) {
  if (progress.is_none()) return nullptr;
  return [held = HoldUnderGil(progress)](const Progress& p) {
    py::gil_scoped_acquire acquire;
    return (*held)(p.stage, p.fraction).cast<bool>();
  };
}

}  // namespace

void BindSilhouette(py::module_& m) {
  py::class_<SilhouetteOptions>(m, "SilhouetteOptions",
                                "Background subtraction thresholds (see silhouette.h)")
      .def(py::init<>())
      .def_readwrite("blur_sigma", &SilhouetteOptions::blur_sigma)
      .def_readwrite("min_difference", &SilhouetteOptions::min_difference)
      .def_readwrite("chroma_threshold", &SilhouetteOptions::chroma_threshold)
      .def_readwrite("averaged_chroma_threshold", &SilhouetteOptions::averaged_chroma_threshold)
      .def_readwrite("shadow_min_brightness", &SilhouetteOptions::shadow_min_brightness)
      .def_readwrite("highlight_max_brightness", &SilhouetteOptions::highlight_max_brightness)
      .def_readwrite("boundary_band", &SilhouetteOptions::boundary_band)
      .def_readwrite("boundary_alpha", &SilhouetteOptions::boundary_alpha)
      .def_readwrite("boundary_window", &SilhouetteOptions::boundary_window)
      .def_readwrite("outline_sigma", &SilhouetteOptions::outline_sigma)
      .def_readwrite("multiview_depth", &SilhouetteOptions::multiview_depth)
      .def_readwrite("multiview_band", &SilhouetteOptions::multiview_band)
      .def_readwrite("outline_level", &SilhouetteOptions::outline_level)
      .def_readwrite("open_radius", &SilhouetteOptions::open_radius)
      .def_readwrite("close_radius", &SilhouetteOptions::close_radius)
      .def_readwrite("scale_with_resolution", &SilhouetteOptions::scale_with_resolution)
      .def_readwrite("min_component_fraction", &SilhouetteOptions::min_component_fraction)
      .def_readwrite("min_component_area", &SilhouetteOptions::min_component_area)
      .def_readwrite("max_hole_fraction", &SilhouetteOptions::max_hole_fraction)
      .def_readwrite("min_silhouette_area", &SilhouetteOptions::min_silhouette_area)
      .def_readwrite("background_samples", &SilhouetteOptions::background_samples)
      .def_readwrite("background_refine_passes", &SilhouetteOptions::background_refine_passes)
      .def_readwrite("background_refine_dilation",
                     &SilhouetteOptions::background_refine_dilation)
      .def_readwrite("background_quantile", &SilhouetteOptions::background_quantile)
      .def_readwrite("background_min_free", &SilhouetteOptions::background_min_free)
      .def("check", [](const SilhouetteOptions& o) {
        std::string error;
        if (!o.Check(&error)) throw std::invalid_argument(error);
      });

  m.def(
      "compute_silhouette",
      [](const Image& frame, const Image& background, const SilhouetteOptions& options) {
        std::string error;
        if (!options.Check(&error)) throw std::invalid_argument(error);
        const cv::Mat f = ColourHeader(frame, "frame");
        const cv::Mat b = ColourHeader(background, "background");
        cv::Mat mask;
        {
          py::gil_scoped_release release;
          mask = ComputeSilhouette(f, MakeBackgroundModel(b, options), options);
        }
        return ToNumpy(mask);
      },
      py::arg("frame"), py::arg("background"), py::arg("options") = SilhouetteOptions(),
      "Silhouette (HxW uint8, 255 = subject) of an HxWx3 uint8 BGR frame against a clean plate");
  m.def(
      "mask_iou",
      [](const Image& a, const Image& b) {
        return MaskIoU(MaskHeader(a, "a"), MaskHeader(b, "b"));
      },
      py::arg("a"), py::arg("b"), "Intersection over union of two masks (non-zero = subject)");

  py::class_<PyExtractor>(m, "SilhouetteExtractor",
                          "Silhouettes of a capture's cameras and frames (plates, estimated "
                          "backgrounds or masks/), with a bounded frame cache")
      .def(py::init([](const Capture& capture, const SilhouetteOptions& options,
                       size_t cache_bytes) {
             return std::make_unique<PyExtractor>(capture, options, cache_bytes);
           }),
           py::arg("capture"), py::arg("options") = SilhouetteOptions(),
           py::arg("cache_bytes") = size_t{512} << 20)
      .def(
          "compute",
          [](PyExtractor& self, const py::object& camera, int frame) {
            return ToNumpy(self.Read(camera, frame, /*silhouette=*/true));
          },
          py::arg("camera"), py::arg("frame"),
          "HxW uint8 silhouette (255 = subject) of a camera (index or name) at a frame")
      .def(
          "frame",
          [](PyExtractor& self, const py::object& camera, int frame) {
            return ToNumpy(self.Read(camera, frame, /*silhouette=*/false));
          },
          py::arg("camera"), py::arg("frame"),
          "HxWx3 uint8 BGR image of a camera (index or name) at a frame, from its image folder "
          "or video, as the silhouettes read it")
      .def("source",
           [](const PyExtractor& self, const py::object& camera) {
             return self.extractor->Source(self.CameraIndex(camera));
           })
      .def_property_readonly("warnings",
                             [](const PyExtractor& self) { return self.extractor->warnings(); })
      .def_property_readonly("capture", [](const PyExtractor& self) { return self.capture; });

  py::class_<VisualHullOptions>(m, "VisualHullOptions", "Voxel carving options (visual_hull.h)")
      .def(py::init<>())
      .def_readwrite("voxel_size", &VisualHullOptions::voxel_size)
      .def_readwrite("has_bounds", &VisualHullOptions::has_bounds)
      .def_readwrite("bounds_min", &VisualHullOptions::bounds_min)
      .def_readwrite("bounds_max", &VisualHullOptions::bounds_max)
      .def_readwrite("coarse_resolution", &VisualHullOptions::coarse_resolution)
      .def_readwrite("block_size", &VisualHullOptions::block_size)
      .def_readwrite("footprint", &VisualHullOptions::footprint)
      .def_readwrite("pixel_slack", &VisualHullOptions::pixel_slack)
      .def_readwrite("outside_image_carves", &VisualHullOptions::outside_image_carves)
      .def_readwrite("max_misses", &VisualHullOptions::max_misses)
      .def_readwrite("min_views", &VisualHullOptions::min_views)
      .def_readwrite("max_voxels", &VisualHullOptions::max_voxels)
      .def_readwrite("surface_smoothing", &VisualHullOptions::surface_smoothing);

  py::class_<VisualHull>(m, "VisualHull")
      .def_readonly("V", &VisualHull::V, "#V x 3 float64 surface vertices, world metres")
      .def_readonly("F", &VisualHull::F, "#F x 3 int32 triangles, outward (counter-clockwise)")
      .def_readonly("volume", &VisualHull::volume, "cubic metres (kept voxels)")
      .def_readonly("centroid", &VisualHull::centroid)
      .def_readonly("axes", &VisualHull::axes, "3x3, columns = principal axes, by variance")
      .def_readonly("axis_stddev", &VisualHull::axis_stddev)
      .def_readonly("occupied", &VisualHull::occupied)
      .def_readonly("voxel_size", &VisualHull::voxel_size)
      .def_readonly("origin", &VisualHull::origin)
      .def_readonly("dims", &VisualHull::dims)
      .def_property_readonly(
          "occupancy",
          [](const VisualHull& hull) {
            py::array_t<uint8_t> out({hull.dims.z(), hull.dims.y(), hull.dims.x()});
            std::memcpy(out.mutable_data(), hull.occupancy.data(), hull.occupancy.size());
            return out;
          },
          "uint8 [nz, ny, nx] (voxel (i, j, k) at origin + voxel_size * (i, j, k))")
      .def("contains", &VisualHull::Contains, py::arg("point"), py::arg("tolerance") = 0.0);

  m.def(
      "carve_visual_hull",
      [](PyExtractor& extractor, int frame, const VisualHullOptions& options,
         const py::object& progress) {
        const ProgressCallback callback = WithGil(progress);
        py::gil_scoped_release release;
        return CarveVisualHull(*extractor.extractor, frame, options, callback);
      },
      py::arg("extractor"), py::arg("frame"), py::arg("options") = VisualHullOptions(),
      py::arg("progress") = py::none(),
      "Visual hull of one frame; progress(stage, fraction) -> bool (False cancels)");
  m.def(
      "carve_visual_hull_from_masks",
      [](const std::vector<Camera>& cameras, const std::vector<Image>& masks,
         const VisualHullOptions& options) {
        std::vector<cv::Mat> headers;
        for (const Image& mask : masks) headers.push_back(MaskHeader(mask, "mask"));
        py::gil_scoped_release release;
        return CarveVisualHull(cameras, headers, options);
      },
      py::arg("cameras"), py::arg("masks"), py::arg("options") = VisualHullOptions(),
      "Visual hull of HxW uint8 masks (non-zero = subject), one per camera");
}

}  // namespace meshcap::python
