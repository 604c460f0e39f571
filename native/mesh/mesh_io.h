// Reading and writing scans (OBJ, PLY, OFF, STL; chosen by the file extension) through
// OpenMesh's format readers and writers.
//
// Vertex order is kept exactly as in the file: OpenMesh's readers feed a raw importer here, not a
// half-edge mesh, so nothing is merged, reordered or duplicated (a half-edge mesh would duplicate
// the vertices of non-manifold faces and drop faces with repeated indices). Exception: STL has no
// shared vertices, so its reader merges equal positions; vertices are then numbered in order of
// first appearance. Polygons are kept for writing and fan-triangulated into F for the solvers.
//
// UVs: OBJ keeps per-corner UVs (vt) both ways; PLY stores per-vertex UVs (u, v), so a mesh with
// UV seams loses them on PLY export (the first corner's UV wins); OFF and STL have none.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "mesh/triangle_mesh.h"

namespace meshcap {

struct MeshReadResult {
  TriangleMesh mesh;
  MeshReport report;
  std::vector<std::string> warnings;  // e.g. faces with fewer than 3 vertices that were skipped
};

// Throws std::invalid_argument naming the file when it is missing, has an unknown extension or
// cannot be parsed, or has no vertices.
MeshReadResult ReadMesh(const std::filesystem::path& path);
TriangleMesh ReadTriangleMesh(const std::filesystem::path& path);  // ReadMesh(path).mesh

struct MeshWriteOptions {
  bool binary = false;  // binary PLY/STL (ignored for OBJ/OFF); default ASCII
  int precision = 9;    // significant digits of ASCII coordinates; 9 round-trips float32
  bool uvs = true;      // write UVs when the mesh has them and the format can store them
};

// Throws std::invalid_argument unless the path ends in .obj, .ply, .off or .stl (any case):
// a command checks its output's name before the work that leads to it.
void CheckMeshExtension(const std::filesystem::path& path);

// Writes `mesh` (its polygons, or F when polygons is empty). STL always gets triangles.
// Complete or not at all (util/output_files.h): on failure the previous file stays and
// std::invalid_argument names the file.
void WriteMesh(const std::filesystem::path& path, const TriangleMesh& mesh,
               const MeshWriteOptions& options = {});

}  // namespace meshcap
