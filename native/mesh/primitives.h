// Closed test and benchmark meshes with known geometry (outward, counter-clockwise faces).
#pragma once

#include "mesh/triangle_mesh.h"

namespace meshcap {

// Axis-aligned cube [0, size]^3 as 12 triangles, 8 vertices.
TriangleMesh MakeCube(double size = 1.0);
// Icosphere of radius `radius` about the origin: an icosahedron subdivided `levels` times with
// the vertices pushed onto the sphere (20 * 4^levels triangles).
TriangleMesh MakeIcosphere(double radius, int levels);
// Closed cylinder along +Z from z = 0 to `height`, `segments` around and `rings` along, capped by
// triangle fans: a crude human-sized body for benchmarks.
TriangleMesh MakeCylinder(double radius, double height, int segments, int rings);

}  // namespace meshcap
