// meshcap._core: scan I/O, mesh measures, constraint selection and the Laplacian deformer.
// Arrays: V  #V x 3 and positions H x 3 accept float32 or float64 (C order); F  #F x 3 ints.
// Deformed vertices come back as float32 #V x 3, ready for Blender's foreach_set("co", ...).
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <optional>

#include "deform/constraint_selection.h"
#include "deform/deform_metrics.h"
#include "deform/laplacian_deformer.h"
#include "mesh/geometry.h"
#include "mesh/mesh_io.h"
#include "python/bindings.h"
#include "python/progress.h"
#include "util/error.h"

namespace py = pybind11;

namespace meshcap::python {

namespace {

using ArrayD = py::array_t<double, py::array::c_style | py::array::forcecast>;
using ArrayI = py::array_t<int, py::array::c_style | py::array::forcecast>;

Eigen::MatrixXd ToMatrix(const ArrayD& a, const char* name, int cols) {
  if (a.ndim() != 2 || (cols > 0 && a.shape(1) != cols))
    ThrowInvalid(name, " must be an N x ", cols, " array");
  Eigen::MatrixXd m(a.shape(0), a.shape(1));
  auto r = a.unchecked<2>();
  for (py::ssize_t i = 0; i < a.shape(0); ++i)
    for (py::ssize_t j = 0; j < a.shape(1); ++j) m(i, j) = r(i, j);
  return m;
}

Eigen::MatrixXi ToIndexMatrix(const ArrayI& a, const char* name) {
  if (a.ndim() != 2 || a.shape(1) != 3) ThrowInvalid(name, " must be an N x 3 integer array");
  Eigen::MatrixXi m(a.shape(0), 3);
  auto r = a.unchecked<2>();
  for (py::ssize_t i = 0; i < a.shape(0); ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = r(i, j);
  return m;
}

Eigen::VectorXd ToVector(const ArrayD& a, const char* name) {
  if (a.ndim() != 1) ThrowInvalid(name, " must be a 1-D array");
  Eigen::VectorXd v(a.shape(0));
  auto r = a.unchecked<1>();
  for (py::ssize_t i = 0; i < a.shape(0); ++i) v[i] = r(i);
  return v;
}

// V and F checked together (shapes, finite positions, indices in range): the geometry functions
// behind the bindings index V by F unchecked.
std::pair<Eigen::MatrixXd, Eigen::MatrixXi> ToMesh(const ArrayD& V, const ArrayI& F,
                                                    const char* v_name = "V") {
  std::pair<Eigen::MatrixXd, Eigen::MatrixXi> mesh{ToMatrix(V, v_name, 3), ToIndexMatrix(F, "F")};
  ValidateMesh(mesh.first, mesh.second, std::string(v_name) + " and F");
  return mesh;
}

py::array_t<float> ToFloat32(const Eigen::MatrixXd& m) {
  py::array_t<float> out({m.rows(), m.cols()});
  auto w = out.mutable_unchecked<2>();
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j) w(i, j) = static_cast<float>(m(i, j));
  return out;
}

py::dict ReportDict(const MeshReport& r) {
  return py::dict(py::arg("vertices") = r.vertices, py::arg("triangles") = r.triangles,
                  py::arg("polygons") = r.polygons,
                  py::arg("degenerate_triangles") = r.degenerate_triangles,
                  py::arg("non_manifold_edges") = r.non_manifold_edges,
                  py::arg("boundary_edges") = r.boundary_edges,
                  py::arg("isolated_vertices") = r.isolated_vertices,
                  py::arg("components") = r.components, py::arg("closed") = r.closed());
}

}  // namespace

void BindDeform(py::module_& m) {
  m.def(
      "read_mesh",
      [](const std::filesystem::path& path) {
        MeshReadResult result;
        {
          py::gil_scoped_release release;
          result = ReadMesh(path);
        }
        const TriangleMesh& mesh = result.mesh;
        return py::dict(py::arg("V") = mesh.V, py::arg("F") = mesh.F,
                        py::arg("UV") = mesh.UV, py::arg("polygons") = mesh.polygons,
                        py::arg("polygon_uvs") = mesh.polygon_uvs,
                        py::arg("triangle_polygon") = mesh.triangle_polygon,
                        py::arg("report") = ReportDict(result.report),
                        py::arg("warnings") = result.warnings);
      },
      py::arg("path"),
      "Read OBJ/PLY/OFF/STL keeping the file's vertex order: dict V (float64 #V x 3), F (int "
      "#F x 3, polygons fan-triangulated), UV, polygons, polygon_uvs, triangle_polygon, report, "
      "warnings");
  m.def(
      "write_mesh",
      [](const std::filesystem::path& path, const ArrayD& V, const ArrayI& F, bool binary) {
        TriangleMesh mesh = MakeTriangleMesh(ToMatrix(V, "V", 3), ToIndexMatrix(F, "F"));
        py::gil_scoped_release release;
        WriteMesh(path, mesh, {.binary = binary});
      },
      py::arg("path"), py::arg("V"), py::arg("F"), py::arg("binary") = false,
      "Write a triangle mesh (format from the extension)");
  m.def(
      "analyze_mesh",
      [](const ArrayD& V, const ArrayI& F) {
        return ReportDict(AnalyzeMesh(ToMatrix(V, "V", 3), ToIndexMatrix(F, "F")));
      },
      py::arg("V"), py::arg("F"), "Counts of degenerate triangles, non-manifold edges, ...");
  m.def(
      "signed_volume",
      [](const ArrayD& V, const ArrayI& F) {
        const auto [Vm, Fm] = ToMesh(V, F);
        return SignedVolume(Vm, Fm);
      },
      py::arg("V"), py::arg("F"), "Signed enclosed volume [m^3] (outward faces: positive)");
  m.def(
      "mean_triangle_quality",
      [](const ArrayD& V, const ArrayI& F) {
        const auto [Vm, Fm] = ToMesh(V, F);
        return MeanTriangleQuality(Vm, Fm);
      },
      py::arg("V"), py::arg("F"),
      "Mean Frobenius-norm distortion (a^2+b^2+c^2)/(4 sqrt(3) A) - 1; 0 = equilateral");
  m.def(
      "deform_metrics",
      [](const ArrayD& V_scan, const ArrayD& V, const ArrayI& F) {
        const auto [scan, Fm] = ToMesh(V_scan, F, "V_scan");
        const Eigen::MatrixXd Vm = ToMesh(V, F).first;
        if (Vm.rows() != scan.rows())
          ThrowInvalid("deform_metrics: V has ", Vm.rows(), " vertices, V_scan ", scan.rows());
        const DeformMetrics d = ComputeDeformMetrics(scan, Vm, Fm);
        return py::dict(py::arg("volume") = d.volume, py::arg("volume_change") = d.volume_change,
                        py::arg("triangle_quality") = d.triangle_quality);
      },
      py::arg("V_scan"), py::arg("V"), py::arg("F"),
      "volume, volume_change (relative to the scan, signed) and triangle_quality");
  m.def(
      "select_constraints",
      [](const ArrayD& positions, const ArrayD& confidence, const ArrayD& V, double t_dist,
         uint64_t seed, double max_vertex_distance) {
        const Eigen::MatrixXd P = ToMatrix(positions, "positions", 3);
        const Eigen::VectorXd c = ToVector(confidence, "confidence");
        const Eigen::MatrixXd Vm = ToMatrix(V, "V", 3);
        ConstraintSelection s;
        {
          py::gil_scoped_release release;
          s = SelectConstraints(P, c, Vm,
                                {.t_dist = t_dist, .seed = seed,
                                 .max_vertex_distance = max_vertex_distance});
        }
        return py::make_tuple(py::array_t<int>(s.tracks.size(), s.tracks.data()),
                              py::array_t<int>(s.target_vertices.size(),
                                               s.target_vertices.data()));
      },
      py::arg("positions"), py::arg("confidence"), py::arg("V"), py::arg("t_dist") = 0.15,
      py::arg("seed") = 0, py::arg("max_vertex_distance") = 0.0,
      "Paper's T_DIST selection: (track indices, target vertex ids), pairwise > t_dist apart");

  py::enum_<ConfidenceWeighting>(m, "ConfidenceWeighting")
      .value("PROPORTIONAL", ConfidenceWeighting::kProportional)
      .value("UNIFORM", ConfidenceWeighting::kUniform);
  py::class_<DeformOptions>(m, "DeformOptions")
      .def(py::init<>())
      .def_readwrite("weight", &DeformOptions::weight)
      .def_readwrite("weighting", &DeformOptions::weighting)
      .def_readwrite("confidence_scale", &DeformOptions::confidence_scale)
      .def_readwrite("rotation_hops", &DeformOptions::rotation_hops)
      .def_readwrite("twist_planarity", &DeformOptions::twist_planarity)
      .def_readwrite("keep_offsets", &DeformOptions::keep_offsets)
      .def_readwrite("bridge_weight", &DeformOptions::bridge_weight)
      .def_readwrite("weld_distance", &DeformOptions::weld_distance)
      .def_readwrite("rigid_iterations", &DeformOptions::rigid_iterations)
      .def_readwrite("preserve_volume", &DeformOptions::preserve_volume)
      .def_readwrite("threads", &DeformOptions::threads)
      .def("check", [](const DeformOptions& o) {
        std::string error;
        return o.Check(&error) ? std::string() : error;
      });

  py::class_<LaplacianDeformer>(m, "LaplacianDeformer")
      .def(py::init<DeformOptions>(), py::arg("options") = DeformOptions())
      .def(
          "precompute",
          [](LaplacianDeformer& self, const ArrayD& V, const ArrayI& F,
             const std::vector<int>& target_vertices, std::optional<ArrayD> reference_positions) {
            const Eigen::MatrixXd Vm = ToMatrix(V, "V", 3);
            const Eigen::MatrixXi Fm = ToIndexMatrix(F, "F");
            const Eigen::MatrixXd R = reference_positions
                                          ? ToMatrix(*reference_positions, "reference_positions", 3)
                                          : Eigen::MatrixXd();
            py::gil_scoped_release release;
            self.Precompute(Vm, Fm, target_vertices, R);
          },
          py::arg("V"), py::arg("F"), py::arg("target_vertices"),
          py::arg("reference_positions") = py::none(),
          "Factor once per mesh and target set (reference_positions H x 3 default: the targets)")
      .def(
          "solve",
          [](LaplacianDeformer& self, const ArrayD& positions, const ArrayD& confidence) {
            const Eigen::MatrixXd P = ToMatrix(positions, "positions", 3);
            const Eigen::VectorXd c = ToVector(confidence, "confidence");
            Eigen::MatrixXd V;
            {
              py::gil_scoped_release release;
              V = self.Solve(P, c);
            }
            return ToFloat32(V);
          },
          py::arg("positions"), py::arg("confidence"),
          "One frame: H x 3 positions, H confidences (<= 0 or NaN = missing) -> float32 #V x 3")
      .def(
          "restore_volume",
          [](const LaplacianDeformer& self, const ArrayD& refined) {
            const Eigen::MatrixXd R = ToMatrix(refined, "refined", 3);
            Eigen::MatrixXd V;
            {
              py::gil_scoped_release release;
              V = self.RestoreVolume(R);
            }
            return ToFloat32(V);
          },
          py::arg("refined"),
          "A refinement (#V x 3) of the last solve with the scan's volume again, its displacement "
          "kept (with preserve_volume; else returned as is) -> float32 #V x 3")
      .def(
          "solve_weighted",
          [](LaplacianDeformer& self, const ArrayD& positions, const ArrayD& weights,
             const py::object& pinned) {
            const Eigen::MatrixXd P = ToMatrix(positions, "positions", 3);
            const Eigen::VectorXd w = ToVector(weights, "weights");
            std::vector<char> pin;
            if (!pinned.is_none())
              for (const py::handle flag : pinned) pin.push_back(flag.cast<bool>() ? 1 : 0);
            Eigen::MatrixXd V;
            {
              py::gil_scoped_release release;
              V = self.SolveWeighted(P, w, pin);
            }
            return ToFloat32(V);
          },
          py::arg("positions"), py::arg("weights"), py::arg("pinned") = py::none(),
          "One frame with the weights given (A_jj, <= 0 or NaN position = missing) instead of "
          "confidences; pinned (H bools) puts those target vertices onto their positions (no "
          "reference offset). Reuses the factorisation: -> float32 #V x 3")
      .def(
          "weights",
          [](const LaplacianDeformer& self, const ArrayD& positions, const ArrayD& confidence) {
            return self.Weights(ToMatrix(positions, "positions", 3),
                                ToVector(confidence, "confidence"));
          },
          py::arg("positions"), py::arg("confidence"),
          "The weights solve() gives these confidences (H)")
      .def(
          "hold_unweighted",
          [](const LaplacianDeformer& self, const ArrayD& confidence, const ArrayD& hold,
             std::optional<ArrayD> weighted) {
            return self.HoldUnweighted(
                ToVector(confidence, "confidence"), ToVector(hold, "hold"),
                weighted ? ToVector(*weighted, "weighted") : Eigen::VectorXd());
          },
          py::arg("confidence"), py::arg("hold"), py::arg("weighted") = py::none(),
          "confidence (H) with hold (H) on every mesh component where no point has a weighted "
          "value > 0 (default: the confidences), as a bake holds such a component "
          "(held_tracks' hold)")
      .def(
          "solve_sequence",
          [](LaplacianDeformer& self, const ArrayD& positions, const ArrayD& confidence,
             const py::object& progress) {
            if (positions.ndim() != 3 || positions.shape(2) != 3)
              ThrowInvalid("positions must be T x H x 3");
            if (confidence.ndim() != 2 || confidence.shape(0) != positions.shape(0) ||
                confidence.shape(1) != positions.shape(1))
              ThrowInvalid("confidence must be T x H like positions");
            const py::ssize_t T = positions.shape(0), H = positions.shape(1);
            std::vector<Eigen::MatrixXd> P(T, Eigen::MatrixXd(H, 3));
            std::vector<Eigen::VectorXd> C(T, Eigen::VectorXd(H));
            auto p = positions.unchecked<3>();
            auto c = confidence.unchecked<2>();
            for (py::ssize_t t = 0; t < T; ++t)
              for (py::ssize_t h = 0; h < H; ++h) {
                for (int k = 0; k < 3; ++k) P[t](h, k) = p(t, h, k);
                C[t][h] = c(t, h);
              }
            std::optional<py::error_already_set> callback_error;
            const ProgressCallback callback = WrapProgress(progress, &callback_error);
            std::vector<Eigen::MatrixXd> frames;
            try {
              py::gil_scoped_release release;
              frames = self.SolveSequence(P, C, callback);
            } catch (const Cancelled&) {
              if (callback_error) throw *callback_error;
              throw;
            }
            const py::ssize_t n = self.vertex_count();
            py::array_t<float> out({T, n, py::ssize_t(3)});
            auto w = out.mutable_unchecked<3>();
            for (py::ssize_t t = 0; t < T; ++t)
              for (py::ssize_t i = 0; i < n; ++i)
                for (int k = 0; k < 3; ++k) w(t, i, k) = static_cast<float>(frames[t](i, k));
            return out;
          },
          py::arg("positions"), py::arg("confidence"), py::arg("progress") = py::none(),
          "Every frame: positions T x H x 3, confidence T x H -> float32 T x #V x 3; "
          "progress(dict(stage, frame, fraction)) returning False cancels")
      .def_property_readonly("vertex_count", &LaplacianDeformer::vertex_count)
      .def_property_readonly("target_count", &LaplacianDeformer::target_count)
      .def_property_readonly("precomputed", &LaplacianDeformer::precomputed)
      .def_property_readonly("solver_vertex_count", &LaplacianDeformer::solver_vertex_count)
      .def_property_readonly("bridges", &LaplacianDeformer::bridges)
      .def_property_readonly("tree", &LaplacianDeformer::tree);
}

}  // namespace meshcap::python
