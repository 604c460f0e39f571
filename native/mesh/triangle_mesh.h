// The scan as plain Eigen data, and a report of its defects.
//
// Conventions: V  #V by 3 vertex positions (world metres, Z up); F  #F by 3 vertex indices per
// triangle, counter-clockwise seen from outside (outward normals). Vertex order is the order of
// the scan file and every output (anim.pc2, vertices.npy) refers to it.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace meshcap {

struct TriangleMesh {
  Eigen::MatrixXd V;  // #V x 3 vertex positions
  Eigen::MatrixXi F;  // #F x 3 triangles for the solvers (polygons fan-triangulated)

  // Original faces as read (polygons, any size >= 3), written back on export.
  std::vector<std::vector<int>> polygons;
  // Texture coordinates: UV #UV x 2, and per polygon corner an index into UV (same shape as
  // `polygons`). Both empty when the file has none.
  Eigen::MatrixXd UV;
  std::vector<std::vector<int>> polygon_uvs;
  // #F: index into `polygons` of the polygon each triangle came from.
  Eigen::VectorXi triangle_polygon;

  bool has_uvs() const { return UV.rows() > 0; }
};

// Builds a mesh from triangles only (polygons = triangles, no UVs).
TriangleMesh MakeTriangleMesh(Eigen::MatrixXd V, Eigen::MatrixXi F);
// Fan-triangulates `polygons` into F and triangle_polygon (the rest is left alone).
void TriangulatePolygons(TriangleMesh* mesh);

// Counts of the defects the solvers handle (see geometry.h for what "degenerate" means).
struct MeshReport {
  int vertices = 0;
  int triangles = 0;
  int polygons = 0;
  int degenerate_triangles = 0;  // repeated index or area <= kDegenerateAreaRatio * sum(edge^2)
  int non_manifold_edges = 0;    // undirected edges used by more than 2 triangles
  int boundary_edges = 0;        // undirected edges used by exactly 1 triangle
  int isolated_vertices = 0;     // vertices used by no triangle
  int components = 0;            // connected components of the used vertices (via triangles)
  bool closed() const { return boundary_edges == 0 && non_manifold_edges == 0; }
  std::string ToString() const;
};

// Throws std::invalid_argument (naming `what`) for a wrong shape, non-finite positions or an
// index out of range.
void ValidateMesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::string& what);
MeshReport AnalyzeMesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);

}  // namespace meshcap
