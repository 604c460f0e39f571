#include "mesh/mesh_io.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <limits>

#include "mesh/geometry.h"
#include "mesh/primitives.h"
#include "test_support.h"

namespace meshcap {
namespace {

using testing::ScratchDir;
using testing::WriteText;

// A quad and a triangle; vertex 4 (listed first in faces) is deliberately out of order, and
// vertex 1 has two different UVs (a seam).
constexpr char kObj[] = R"(# test
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0.5 0.5 1
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vt 0.25 0.75
vt 0.9 0.1
f 5/5 2/6 3/3
f 1/1 2/2 3/3 4/4
)";

TEST(ReadMesh, KeepsObjVertexOrderPolygonsAndCornerUvs) {
  const auto dir = ScratchDir("mesh_io_obj");
  WriteText(dir / "a.obj", kObj);
  const MeshReadResult result = ReadMesh(dir / "a.obj");
  const TriangleMesh& mesh = result.mesh;
  ASSERT_EQ(mesh.V.rows(), 5);
  EXPECT_EQ(mesh.V.row(4), Eigen::RowVector3d(0.5, 0.5, 1));
  EXPECT_EQ(mesh.V.row(1), Eigen::RowVector3d(1, 0, 0));
  ASSERT_EQ(mesh.polygons.size(), 2u);
  EXPECT_EQ(mesh.polygons[0], (std::vector<int>{4, 1, 2}));
  EXPECT_EQ(mesh.polygons[1], (std::vector<int>{0, 1, 2, 3}));
  ASSERT_EQ(mesh.F.rows(), 3);  // the quad is fan-triangulated for the solvers
  EXPECT_EQ(mesh.F.row(1), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(mesh.F.row(2), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(mesh.triangle_polygon, Eigen::Vector3i(0, 1, 1));
  ASSERT_TRUE(mesh.has_uvs());
  auto uv = [&](int f, int k) { return Eigen::RowVector2d(mesh.UV.row(mesh.polygon_uvs[f][k])); };
  EXPECT_NEAR((uv(0, 0) - Eigen::RowVector2d(0.25, 0.75)).norm(), 0, 1e-7);
  EXPECT_NEAR((uv(0, 1) - Eigen::RowVector2d(0.9, 0.1)).norm(), 0, 1e-7);  // vertex 1, seam
  EXPECT_NEAR((uv(1, 1) - Eigen::RowVector2d(1, 0)).norm(), 0, 1e-7);      // vertex 1 again
  EXPECT_NEAR((uv(1, 3) - Eigen::RowVector2d(0, 1)).norm(), 0, 1e-7);
}

TEST(WriteMesh, ObjRoundTripKeepsVertexOrderAndUvs) {
  const auto dir = ScratchDir("mesh_io_obj_rt");
  WriteText(dir / "a.obj", kObj);
  const TriangleMesh a = ReadTriangleMesh(dir / "a.obj");
  WriteMesh(dir / "b.obj", a);
  const TriangleMesh b = ReadTriangleMesh(dir / "b.obj");
  ASSERT_EQ(b.V.rows(), a.V.rows());
  EXPECT_LT((b.V - a.V).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(b.polygons, a.polygons);
  ASSERT_EQ(b.polygon_uvs.size(), a.polygon_uvs.size());
  for (size_t f = 0; f < a.polygons.size(); ++f)
    for (size_t k = 0; k < a.polygons[f].size(); ++k)
      EXPECT_LT((b.UV.row(b.polygon_uvs[f][k]) - a.UV.row(a.polygon_uvs[f][k])).norm(), 1e-7)
          << f << " " << k;
}

TEST(WriteMesh, PlyRoundTripKeepsVertexOrderAndVertexUvs) {
  const auto dir = ScratchDir("mesh_io_ply");
  TriangleMesh mesh = MakeIcosphere(0.5, 1);
  // Shuffle-like reordering so that order matters: reverse the vertices.
  const int n = static_cast<int>(mesh.V.rows());
  mesh.V = mesh.V.colwise().reverse().eval();
  for (int f = 0; f < mesh.F.rows(); ++f)
    for (int c = 0; c < 3; ++c) mesh.F(f, c) = n - 1 - mesh.F(f, c);
  mesh = MakeTriangleMesh(mesh.V, mesh.F);
  mesh.UV = mesh.V.leftCols(2).array() + 0.5;  // one UV per vertex
  mesh.polygon_uvs = mesh.polygons;
  for (bool binary : {false, true}) {
    const auto path = dir / (binary ? "b.ply" : "a.ply");
    WriteMesh(path, mesh, {.binary = binary});
    const TriangleMesh back = ReadTriangleMesh(path);
    ASSERT_EQ(back.V.rows(), n);
    EXPECT_LT((back.V - mesh.V).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_EQ(back.F, mesh.F);
    ASSERT_TRUE(back.has_uvs()) << path;
    for (size_t f = 0; f < mesh.polygons.size(); ++f)
      for (int k = 0; k < 3; ++k)
        EXPECT_LT((back.UV.row(back.polygon_uvs[f][k]) - mesh.UV.row(mesh.polygon_uvs[f][k])).norm(),
                  1e-6);
  }
}

TEST(WriteMesh, OffAndStlRoundTripsKeepTheGeometry) {
  const auto dir = ScratchDir("mesh_io_off_stl");
  const TriangleMesh sphere = MakeIcosphere(1.0, 2);
  const double volume = SignedVolume(sphere.V, sphere.F);
  WriteMesh(dir / "a.off", sphere);
  const TriangleMesh off = ReadTriangleMesh(dir / "a.off");
  EXPECT_LT((off.V - sphere.V).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_EQ(off.F, sphere.F);
  for (bool binary : {false, true}) {
    const auto path = dir / (binary ? "b.stl" : "a.stl");
    WriteMesh(path, sphere, {.binary = binary});
    // STL stores triangle corners only: equal positions are merged back into shared vertices.
    const MeshReadResult stl = ReadMesh(path);
    EXPECT_EQ(stl.mesh.V.rows(), sphere.V.rows()) << path;
    EXPECT_EQ(stl.mesh.F.rows(), sphere.F.rows());
    EXPECT_NEAR(SignedVolume(stl.mesh.V, stl.mesh.F), volume, 1e-5);
    EXPECT_TRUE(stl.report.closed());
  }
}

// A full disk (a file size limit) while the surface is written: the previous file stays whole
// and no temporary is left.
TEST(WriteMesh, AFailedWriteKeepsThePreviousFile) {
  const auto dir = ScratchDir("mesh_io_full");
  WriteText(dir / "hull.ply", "previous hull");
  const TriangleMesh sphere = MakeIcosphere(1.0, 4);  // 2562 vertices: about 60 KB
  std::string message;
  {
    testing::FileSizeLimit limit(4096);
    message = testing::InvalidArgumentMessage(
        [&] { WriteMesh(dir / "hull.ply", sphere, {.binary = true}); });
  }
  EXPECT_EQ(message.rfind((dir / "hull.ply").string() + ": writing failed", 0), 0u) << message;
  EXPECT_EQ(testing::ReadFile(dir / "hull.ply"), "previous hull");
  EXPECT_EQ(testing::ListFolder(dir), std::vector<std::string>{"hull.ply"});
  WriteMesh(dir / "hull.ply", sphere, {.binary = true});
  EXPECT_EQ(ReadTriangleMesh(dir / "hull.ply").V.rows(), sphere.V.rows());
}

TEST(ReadMesh, KeepsNonManifoldAndRepeatedIndexFacesWithoutDuplicatingVertices) {
  const auto dir = ScratchDir("mesh_io_nonmanifold");
  // Three triangles on edge 1-2, a face repeating vertex 2 (OpenMesh's OBJ reader drops it: a
  // warning), and unused vertices 6 and 7.
  WriteText(dir / "nm.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 0 0 1\nv 3 3 3\nv 9 9 9\n"
            "f 1 2 3\nf 2 4 3\nf 2 3 5\nf 2 2 6\n");
  const MeshReadResult result = ReadMesh(dir / "nm.obj");
  EXPECT_EQ(result.mesh.V.rows(), 7);
  EXPECT_EQ(result.mesh.F.rows(), 3);
  EXPECT_EQ(result.warnings.size(), 1u);
  EXPECT_EQ(result.report.non_manifold_edges, 1);
  EXPECT_EQ(result.report.degenerate_triangles, 0);
  EXPECT_EQ(result.report.isolated_vertices, 2);
  EXPECT_EQ(result.report.components, 1);
}

TEST(ReadMesh, NamesTheFileOnErrors) {
  const auto dir = ScratchDir("mesh_io_errors");
  try {
    ReadMesh(dir / "missing.obj");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("missing.obj"), std::string::npos);
  }
  WriteText(dir / "a.xyz", "1 2 3\n");
  EXPECT_THROW(ReadMesh(dir / "a.xyz"), std::invalid_argument);
  WriteText(dir / "empty.obj", "# nothing\n");
  EXPECT_THROW(ReadMesh(dir / "empty.obj"), std::invalid_argument);
}

TEST(ReadMesh, ANonFiniteCoordinateNamesTheFileAndLine) {
  const auto dir = ScratchDir("mesh_io_nan");
  auto message = [](const std::filesystem::path& path) {
    try {
      ReadMesh(path);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  WriteText(dir / "a.obj", "v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n");
  EXPECT_NE(message(dir / "a.obj").find("a.obj: line 3: vertex coordinate 'nan' is not a finite"),
            std::string::npos)
      << message(dir / "a.obj");
  WriteText(dir / "a.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
            "end_header\n0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n");
  EXPECT_NE(message(dir / "a.ply").find("a.ply: line 11: vertex coordinate 'inf'"),
            std::string::npos)
      << message(dir / "a.ply");
  WriteText(dir / "a.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 nan\n3 0 1 2\n");
  EXPECT_NE(message(dir / "a.off").find("a.off: line 5:"), std::string::npos)
      << message(dir / "a.off");
  // The same files with finite numbers read.
  WriteText(dir / "b.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
            "end_header\n0 0 0\n1 1e-3 0\n0 1 0\n3 0 1 2\n");
  EXPECT_EQ(ReadMesh(dir / "b.ply").mesh.F.rows(), 1);
  WriteText(dir / "b.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_EQ(ReadMesh(dir / "b.off").mesh.V.rows(), 3);
  // A PLY whose first element is not the vertices: its two-value lines are no coordinates.
  WriteText(dir / "c.ply",
            "ply\nformat ascii 1.0\nelement camera 1\nproperty float a\nproperty float b\n"
            "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
            "1 2\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_NE(message(dir / "c.ply").find("no error"), std::string::npos) << message(dir / "c.ply");
}

std::string ReadError(const std::filesystem::path& path) {
  try {
    ReadMesh(path);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "no error";
}

// Binary STL of `corners` (three per facet).
void WriteBinaryStl(const std::filesystem::path& path,
                    const std::vector<Eigen::Vector3f>& corners) {
  std::ofstream out(path, std::ios::binary);
  const std::string header(80, ' ');
  out.write(header.data(), 80);
  const uint32_t facets = static_cast<uint32_t>(corners.size() / 3);
  out.write(reinterpret_cast<const char*>(&facets), 4);
  for (uint32_t f = 0; f < facets; ++f) {
    const float normal[3] = {0, 0, 1};
    out.write(reinterpret_cast<const char*>(normal), 12);
    for (int k = 0; k < 3; ++k)
      out.write(reinterpret_cast<const char*>(corners[3 * f + k].data()), 12);
    const uint16_t attributes = 0;
    out.write(reinterpret_cast<const char*>(&attributes), 2);
  }
}

TEST(ReadMesh, ANonFiniteCoordinateInABinaryFileNamesTheFileAndVertex) {
  const auto dir = ScratchDir("mesh_io_nan_binary");
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // The STL reader merged the NaN corner with an unrelated vertex (8 cm away here).
  WriteBinaryStl(dir / "a.stl", {{0, 0, 0}, {1, 0, 0}, {0, 1, 0},
                                 {1, 0, 0}, {1, 1, 0}, {nan, 1, 0},
                                 {0, 0, 0}, {0.08f, 0, 0}, {0, 0, 1}});
  EXPECT_NE(ReadError(dir / "a.stl").find("a.stl: facet 1, vertex 2: coordinate nan is not a "
                                          "finite number"),
            std::string::npos)
      << ReadError(dir / "a.stl");
  WriteBinaryStl(dir / "b.stl", {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}});
  EXPECT_EQ(ReadMesh(dir / "b.stl").mesh.V.rows(), 3);
  // ASCII STL: by line.
  WriteText(dir / "c.stl",
            "solid c\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
            "vertex 0 inf 0\nendloop\nendfacet\nendsolid c\n");
  EXPECT_NE(ReadError(dir / "c.stl").find("c.stl: line 6: vertex coordinate 'inf'"),
            std::string::npos)
      << ReadError(dir / "c.stl");
  // Binary PLY: refused later as "mesh: V has non-finite coordinates", without the file.
  {
    std::ofstream out(dir / "d.ply", std::ios::binary);
    out << "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
           "property float y\nproperty float z\nelement face 1\n"
           "property list uchar int vertex_indices\nend_header\n";
    const float xyz[9] = {0, 0, 0, 1, 0, nan, 0, 1, 0};
    out.write(reinterpret_cast<const char*>(xyz), sizeof(xyz));
    const unsigned char three = 3;
    const int32_t face[3] = {0, 1, 2};
    out.write(reinterpret_cast<const char*>(&three), 1);
    out.write(reinterpret_cast<const char*>(face), sizeof(face));
  }
  EXPECT_NE(ReadError(dir / "d.ply").find("d.ply: vertex 1 has a non-finite coordinate (1, 0, "
                                          "nan)"),
            std::string::npos)
      << ReadError(dir / "d.ply");
}

TEST(ReadMesh, AnObjFaceIndexThatIsNotAVertexNamesTheFileAndLine) {
  const auto dir = ScratchDir("mesh_io_obj_index");
  const std::string vertices = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n";
  // These were dropped with "skipped 1 face(s) with fewer than 3 distinct vertices".
  WriteText(dir / "a.obj", vertices + "f 1 two 3\n");
  EXPECT_NE(ReadError(dir / "a.obj").find("a.obj: line 6: face vertex index 'two' is not a "
                                          "whole number"),
            std::string::npos)
      << ReadError(dir / "a.obj");
  WriteText(dir / "b.obj", vertices + "f 1 2 2147483653\n");
  EXPECT_NE(ReadError(dir / "b.obj").find("b.obj: line 6: face vertex index 2147483653 is out "
                                          "of range (the file has 4 vertices)"),
            std::string::npos)
      << ReadError(dir / "b.obj");
  WriteText(dir / "c.obj", vertices + "f 1 2 99999999999999999999\n");
  EXPECT_NE(ReadError(dir / "c.obj").find("c.obj: line 6: face vertex index "
                                          "'99999999999999999999' is not a whole number"),
            std::string::npos)
      << ReadError(dir / "c.obj");
  WriteText(dir / "d.obj", vertices + "f 1/x 2 3\n");
  EXPECT_NE(ReadError(dir / "d.obj").find("line 6: face texture coordinate index 'x'"),
            std::string::npos)
      << ReadError(dir / "d.obj");
  WriteText(dir / "e.obj", vertices + "f 0 1 2\n");
  EXPECT_NE(ReadError(dir / "e.obj").find("line 6: face vertex index 0"), std::string::npos)
      << ReadError(dir / "e.obj");
  // Relative, v//vn and v/vt/vn corners are fine; a repeated index is still only skipped.
  WriteText(dir / "f.obj", vertices + "vt 0 0\nvn 0 0 1\nf -1 -2 -3\nf 1//1 2//1 4//1\n"
                                      "f 1/1/1 3/1/1 4/1/1\nf 1 1 2\n");
  const MeshReadResult fine = ReadMesh(dir / "f.obj");
  EXPECT_EQ(fine.mesh.F.rows(), 4);
  ASSERT_EQ(fine.warnings.size(), 1u);
  EXPECT_NE(fine.warnings[0].find("skipped 1 face(s)"), std::string::npos) << fine.warnings[0];
}

}  // namespace
}  // namespace meshcap
