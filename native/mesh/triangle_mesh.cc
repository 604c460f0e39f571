#include "mesh/triangle_mesh.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <utility>

#include "mesh/geometry.h"
#include "util/error.h"

namespace meshcap {

TriangleMesh MakeTriangleMesh(Eigen::MatrixXd V, Eigen::MatrixXi F) {
  TriangleMesh mesh;
  mesh.V = std::move(V);
  mesh.F = std::move(F);
  mesh.polygons.resize(mesh.F.rows());
  mesh.triangle_polygon.resize(mesh.F.rows());
  for (int f = 0; f < mesh.F.rows(); ++f) {
    mesh.polygons[f] = {mesh.F(f, 0), mesh.F(f, 1), mesh.F(f, 2)};
    mesh.triangle_polygon[f] = f;
  }
  return mesh;
}

void TriangulatePolygons(TriangleMesh* mesh) {
  int count = 0;
  for (const auto& polygon : mesh->polygons) count += std::max(0, int(polygon.size()) - 2);
  mesh->F.resize(count, 3);
  mesh->triangle_polygon.resize(count);
  int next = 0;
  for (size_t p = 0; p < mesh->polygons.size(); ++p) {
    const auto& polygon = mesh->polygons[p];
    for (size_t k = 2; k < polygon.size(); ++k) {
      mesh->F.row(next) << polygon[0], polygon[k - 1], polygon[k];
      mesh->triangle_polygon[next++] = static_cast<int>(p);
    }
  }
}

void ValidateMesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::string& what) {
  if (V.cols() != 3) ThrowInvalid(what, ": V must be #V x 3, got ", V.rows(), " x ", V.cols());
  if (F.cols() != 3 && F.rows() > 0)
    ThrowInvalid(what, ": F must be #F x 3, got ", F.rows(), " x ", F.cols());
  if (!V.allFinite()) ThrowInvalid(what, ": V has non-finite coordinates");
  for (int f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c)
      if (F(f, c) < 0 || F(f, c) >= V.rows())
        ThrowInvalid(what, ": triangle ", f, " has vertex index ", F(f, c), " outside 0..",
                     V.rows() - 1);
}

MeshReport AnalyzeMesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  ValidateMesh(V, F, "mesh");
  MeshReport report;
  report.vertices = static_cast<int>(V.rows());
  report.triangles = static_cast<int>(F.rows());
  report.polygons = report.triangles;
  std::map<std::pair<int, int>, int> edge_use;
  std::vector<char> used(V.rows(), 0);
  for (int f = 0; f < F.rows(); ++f) {
    if (IsDegenerateTriangle(V, F, f)) ++report.degenerate_triangles;
    for (int c = 0; c < 3; ++c) {
      used[F(f, c)] = 1;
      const int a = F(f, c), b = F(f, (c + 1) % 3);
      if (a != b) ++edge_use[std::minmax(a, b)];
    }
  }
  for (const auto& [edge, uses] : edge_use) {
    if (uses == 1) ++report.boundary_edges;
    if (uses > 2) ++report.non_manifold_edges;
  }
  int labels = 0;
  const Eigen::VectorXi component = ConnectedComponents(static_cast<int>(V.rows()), F, &labels);
  std::vector<char> seen(labels, 0);
  for (int i = 0; i < V.rows(); ++i) {
    if (!used[i]) {
      ++report.isolated_vertices;
    } else if (!seen[component[i]]) {
      seen[component[i]] = 1;
      ++report.components;
    }
  }
  return report;
}

std::string MeshReport::ToString() const {
  std::ostringstream out;
  out << vertices << " vertices, " << triangles << " triangles (" << polygons << " faces), "
      << components << " component(s), " << degenerate_triangles << " degenerate triangle(s), "
      << non_manifold_edges << " non-manifold edge(s), " << boundary_edges << " boundary edge(s), "
      << isolated_vertices << " isolated vertex(es)";
  return out.str();
}

}  // namespace meshcap
