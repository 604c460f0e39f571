#include "mesh/primitives.h"

#include <cmath>

#include "mesh/geometry.h"

namespace meshcap {

TriangleMesh MakeCube(double size) {
  Eigen::MatrixXd V(8, 3);
  for (int i = 0; i < 8; ++i) V.row(i) << (i & 1) * size, ((i >> 1) & 1) * size, ((i >> 2) & 1) * size;
  Eigen::MatrixXi F(12, 3);
  F << 0, 2, 1, 1, 2, 3,  // z = 0, normal -z
      4, 5, 6, 5, 7, 6,   // z = 1, +z
      0, 1, 4, 1, 5, 4,   // y = 0, -y
      2, 6, 3, 3, 6, 7,   // y = 1, +y
      0, 4, 2, 2, 4, 6,   // x = 0, -x
      1, 3, 5, 3, 7, 5;   // x = 1, +x
  return MakeTriangleMesh(V, F);
}

TriangleMesh MakeIcosphere(double radius, int levels) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  Eigen::MatrixXd V(12, 3);
  V << -1, t, 0, 1, t, 0, -1, -t, 0, 1, -t, 0, 0, -1, t, 0, 1, t, 0, -1, -t, 0, 1, -t, t, 0, -1,
      t, 0, 1, -t, 0, -1, -t, 0, 1;
  Eigen::MatrixXi F(20, 3);
  F << 0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4, 11, 10, 2, 10, 7, 6, 7,
      1, 8, 3, 9, 4, 3, 4, 2, 3, 2, 6, 3, 6, 8, 3, 8, 9, 4, 9, 5, 2, 4, 11, 6, 2, 10, 8, 6, 7, 9,
      8, 1;
  V.rowwise().normalize();
  for (int level = 0; level < levels; ++level) {
    Eigen::MatrixXd V2;
    Eigen::MatrixXi F2;
    MidpointSubdivide(V, F, &V2, &F2);
    V2.rowwise().normalize();
    V = std::move(V2);
    F = std::move(F2);
  }
  return MakeTriangleMesh(V * radius, F);
}

TriangleMesh MakeCylinder(double radius, double height, int segments, int rings) {
  const int ring_vertices = segments * (rings + 1);
  Eigen::MatrixXd V(ring_vertices + 2, 3);
  for (int r = 0; r <= rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const double angle = 2.0 * M_PI * s / segments;
      V.row(r * segments + s) << radius * std::cos(angle), radius * std::sin(angle),
          height * r / rings;
    }
  const int bottom = ring_vertices, top = ring_vertices + 1;
  V.row(bottom) << 0, 0, 0;
  V.row(top) << 0, 0, height;
  Eigen::MatrixXi F(2 * segments * rings + 2 * segments, 3);
  int f = 0;
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const int a = r * segments + s, b = r * segments + (s + 1) % segments;
      const int c = a + segments, d = b + segments;
      F.row(f++) << a, b, d;
      F.row(f++) << a, d, c;
    }
  for (int s = 0; s < segments; ++s) {
    F.row(f++) << bottom, (s + 1) % segments, s;
    F.row(f++) << top, rings * segments + s, rings * segments + (s + 1) % segments;
  }
  return MakeTriangleMesh(V, F);
}

}  // namespace meshcap
