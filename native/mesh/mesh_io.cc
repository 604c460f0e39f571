#include "mesh/mesh_io.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <utility>

#include <OpenMesh/Core/IO/IOManager.hh>
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/IO/exporter/BaseExporter.hh>
#include <OpenMesh/Core/IO/importer/BaseImporter.hh>
#include <OpenMesh/Core/Mesh/BaseKernel.hh>

#include "util/error.h"
#include "util/output_files.h"

namespace meshcap {

namespace {

namespace OM = OpenMesh;
using OM::FaceHandle;
using OM::HalfedgeHandle;
using OM::VertexHandle;
using StatusInfo = OM::Attributes::StatusInfo;

std::string Extension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

// A binary STL's facets: 50 bytes each after an 84-byte header, the count at byte 80. OpenMesh
// reads a file whose size fits that layout as binary, any other as ASCII.
bool IsBinaryStl(const std::filesystem::path& path, uint32_t* facets) {
  std::error_code error;
  const auto size = std::filesystem::file_size(path, error);
  if (error || size < 84) return false;
  std::ifstream in(path, std::ios::binary);
  unsigned char bytes[4] = {0, 0, 0, 0};
  in.seekg(80);
  in.read(reinterpret_cast<char*>(bytes), 4);
  *facets = bytes[0] | bytes[1] << 8 | bytes[2] << 16 | static_cast<uint32_t>(bytes[3]) << 24;
  return in && size == 84 + 50ull * *facets;
}

// The STL reader merges corners by position: a NaN corner joins some unrelated vertex (its
// comparisons are all false), so the binary facets are checked here, naming facet and corner.
void CheckBinaryStlCoordinates(const std::filesystem::path& path, uint32_t facets) {
  std::ifstream in(path, std::ios::binary);
  in.seekg(84);
  std::vector<char> record(50);
  for (uint32_t facet = 0; facet < facets && in.read(record.data(), 50); ++facet)
    for (int corner = 0; corner < 3; ++corner)
      for (int axis = 0; axis < 3; ++axis) {
        float value;  // little-endian float32 (the format's byte order and the host's)
        std::memcpy(&value, record.data() + 12 + 12 * corner + 4 * axis, 4);
        if (!std::isfinite(value))
          ThrowInvalid(path.string(), ": facet ", facet, ", vertex ", corner, ": coordinate ",
                       value, " is not a finite number");
      }
}

// One corner of an OBJ face, "v", "v/vt", "v//vn" or "v/vt/vn": each index a whole number, the
// vertex index not 0 and within the file's vertices (negative ones count back from the last
// vertex read). OpenMesh drops a face whose index does not parse or overflows an int, leaving
// only "skipped faces with fewer than 3 distinct vertices".
void CheckObjCorner(const std::filesystem::path& path, int line, const std::string& corner,
                    long long vertices_so_far, std::vector<std::pair<int, long long>>* ahead) {
  size_t begin = 0;
  for (int part = 0; part < 3 && begin <= corner.size(); ++part) {
    const size_t slash = std::min(corner.find('/', begin), corner.size());
    const std::string text = corner.substr(begin, slash - begin);
    begin = slash + 1;
    if (text.empty() && part > 0) continue;  // "v//vn", "v/"
    errno = 0;
    char* end = nullptr;
    const long long index = std::strtoll(text.c_str(), &end, 10);
    const char* what = part == 0 ? "vertex" : part == 1 ? "texture coordinate" : "normal";
    if (text.empty() || *end != '\0' || errno == ERANGE)
      ThrowInvalid(path.string(), ": line ", line, ": face ", what, " index '", text,
                   "' is not a whole number (in '", corner, "')");
    if (part != 0) continue;
    if (index == 0)
      ThrowInvalid(path.string(), ": line ", line,
                   ": face vertex index 0 (OBJ indices start at 1, or count back from -1)");
    if (index < 0 && -index > vertices_so_far)
      ThrowInvalid(path.string(), ": line ", line, ": face vertex index ", index,
                   " counts back past the first vertex (", vertices_so_far, " read so far)");
    if (index > vertices_so_far) ahead->emplace_back(line, index);  // checked at the end
  }
}

// OpenMesh's text readers drop an OBJ vertex whose coordinates do not parse (so later faces
// point past the end) and lose their place in an ASCII PLY or OFF; a NaN corner of an STL is
// merged with an unrelated vertex. The vertex lines (and OBJ's face indices) are checked first,
// naming the line; a binary STL names the facet.
void CheckFileCoordinates(const std::filesystem::path& path, const std::string& ext) {
  if (uint32_t facets = 0; ext == ".stl" && IsBinaryStl(path, &facets))
    return CheckBinaryStlCoordinates(path, facets);
  std::ifstream in(path, std::ios::binary);
  std::string line;
  int number = 0;
  auto check = [&](std::istringstream& fields) {
    for (int axis = 0; axis < 3; ++axis) {
      std::string token;
      fields >> token;
      char* end = nullptr;
      const double value = std::strtod(token.c_str(), &end);
      if (token.empty() || *end != '\0' || !std::isfinite(value))
        ThrowInvalid(path.string(), ": line ", number, ": vertex coordinate '", token,
                     "' is not a finite number");
    }
  };
  if (ext == ".stl") {  // ASCII: "vertex x y z" lines
    while (std::getline(in, line)) {
      ++number;
      std::istringstream fields(line);
      std::string tag;
      if (fields >> tag && tag == "vertex") check(fields);
    }
    return;
  }
  if (ext == ".obj") {
    long long vertices = 0;
    std::vector<std::pair<int, long long>> ahead;  // (line, index) past the vertices read so far
    while (std::getline(in, line)) {
      ++number;
      std::istringstream fields(line);
      std::string tag;
      if (!(fields >> tag)) continue;
      if (tag == "v") {
        check(fields);
        ++vertices;
      } else if (tag == "f") {
        std::string corner;
        while (fields >> corner) CheckObjCorner(path, number, corner, vertices, &ahead);
      }
    }
    for (const auto& [at, index] : ahead)
      if (index > vertices)
        ThrowInvalid(path.string(), ": line ", at, ": face vertex index ", index,
                     " is out of range (the file has ", vertices, " vertices)");
    return;
  }
  // PLY (ASCII only) and OFF: the vertex count, then that many vertex lines.
  long long vertices = -1;
  if (ext == ".ply") {
    bool vertex_first = true;  // else the vertex lines are not the first after the header
    while (std::getline(in, line)) {
      ++number;
      std::istringstream fields(line);
      std::string word, kind;
      fields >> word;
      if (word == "format" && fields >> kind && kind != "ascii") return;  // binary: no text
      if (word == "element" && fields >> kind) {
        if (kind == "vertex" && vertex_first) fields >> vertices;
        vertex_first = vertex_first && kind == "vertex";
      }
      if (word == "end_header") break;
    }
  } else {  // .off: "OFF", then "V F E" (comments and blank lines skipped)
    while (vertices < 0 && std::getline(in, line)) {
      ++number;
      std::istringstream fields(line);
      std::string first;
      if (!(fields >> first) || first[0] == '#' || first.rfind("OFF", 0) == 0) continue;
      vertices = std::atoll(first.c_str());
    }
  }
  for (long long v = 0; v < vertices && std::getline(in, line); ++v) {
    ++number;
    std::istringstream fields(line);
    const size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') {  // blank or a comment
      --v;
      continue;
    }
    check(fields);
  }
}

// Records what the reader parses, in file order, without building a half-edge structure.
class RawImporter : public OM::IO::BaseImporter {
 public:
  std::vector<Eigen::Vector3d> points;
  std::vector<std::vector<int>> faces;
  std::vector<std::vector<Eigen::Vector2d>> face_uvs;  // per face corner, empty if none
  std::vector<Eigen::Vector2d> vertex_uvs;
  std::vector<char> has_vertex_uv;
  int skipped_faces = 0;

  VertexHandle add_vertex(const OM::Vec3f& p) override { return add_vertex(OM::Vec3d(p)); }
  VertexHandle add_vertex(const OM::Vec3d& p) override {
    points.emplace_back(p[0], p[1], p[2]);
    vertex_uvs.emplace_back(0, 0);
    has_vertex_uv.push_back(0);
    return VertexHandle(static_cast<int>(points.size()) - 1);
  }
  VertexHandle add_vertex() override { return add_vertex(OM::Vec3d(0, 0, 0)); }
  HalfedgeHandle add_edge(VertexHandle, VertexHandle) override { return HalfedgeHandle(); }
  FaceHandle add_face(const VHandles& indices) override {
    if (indices.size() < 3) {
      ++skipped_faces;
      return FaceHandle();
    }
    std::vector<int> face(indices.size());
    for (size_t i = 0; i < indices.size(); ++i) face[i] = indices[i].idx();
    faces.push_back(std::move(face));
    face_uvs.emplace_back();
    return FaceHandle(static_cast<int>(faces.size()) - 1);
  }
  FaceHandle add_face(HalfedgeHandle) override { return FaceHandle(); }
  void add_face_texcoords(FaceHandle fh, VertexHandle vh,
                          const std::vector<OM::Vec2f>& uvs) override {
    if (!fh.is_valid() || fh.idx() >= static_cast<int>(faces.size())) return;
    const auto& face = faces[fh.idx()];
    // uvs[i] belongs to the i-th corner counted from the corner of vh (OpenMesh's convention).
    const auto start = std::find(face.begin(), face.end(), vh.idx());
    const size_t first = start == face.end() ? 0 : size_t(start - face.begin());
    auto& corners = face_uvs[fh.idx()];
    corners.assign(face.size(), Eigen::Vector2d(0, 0));
    for (size_t i = 0; i < uvs.size() && i < face.size(); ++i)
      corners[(first + i) % face.size()] = Eigen::Vector2d(uvs[i][0], uvs[i][1]);
  }
  void add_face_texcoords(FaceHandle, VertexHandle, const std::vector<OM::Vec3f>&) override {}
  void set_face_texindex(FaceHandle, int) override {}
  void set_point(VertexHandle vh, const OM::Vec3f& p) override {
    if (vh.is_valid() && vh.idx() < static_cast<int>(points.size()))
      points[vh.idx()] = Eigen::Vector3d(p[0], p[1], p[2]);
  }
  void set_halfedge(VertexHandle, HalfedgeHandle) override {}
  void set_normal(VertexHandle, const OM::Vec3f&) override {}
  void set_normal(VertexHandle, const OM::Vec3d&) override {}
  void set_color(VertexHandle, const OM::Vec3uc&) override {}
  void set_color(VertexHandle, const OM::Vec4uc&) override {}
  void set_color(VertexHandle, const OM::Vec3f&) override {}
  void set_color(VertexHandle, const OM::Vec4f&) override {}
  void set_texcoord(VertexHandle vh, const OM::Vec2f& uv) override {
    if (!vh.is_valid() || vh.idx() >= static_cast<int>(points.size())) return;
    vertex_uvs[vh.idx()] = Eigen::Vector2d(uv[0], uv[1]);
    has_vertex_uv[vh.idx()] = 1;
  }
  void set_status(VertexHandle, const StatusInfo&) override {}
  void set_next(HalfedgeHandle, HalfedgeHandle) override {}
  void set_face(HalfedgeHandle, FaceHandle) override {}
  void request_face_texcoords2D() override {}
  void set_texcoord(HalfedgeHandle, const OM::Vec2f&) override {}
  void set_texcoord(VertexHandle, const OM::Vec3f&) override {}
  void set_texcoord(HalfedgeHandle, const OM::Vec3f&) override {}
  void set_status(HalfedgeHandle, const StatusInfo&) override {}
  void set_color(OM::EdgeHandle, const OM::Vec3uc&) override {}
  void set_color(OM::EdgeHandle, const OM::Vec4uc&) override {}
  void set_color(OM::EdgeHandle, const OM::Vec3f&) override {}
  void set_color(OM::EdgeHandle, const OM::Vec4f&) override {}
  void set_status(OM::EdgeHandle, const StatusInfo&) override {}
  void set_normal(FaceHandle, const OM::Vec3f&) override {}
  void set_normal(FaceHandle, const OM::Vec3d&) override {}
  void set_color(FaceHandle, const OM::Vec3uc&) override {}
  void set_color(FaceHandle, const OM::Vec4uc&) override {}
  void set_color(FaceHandle, const OM::Vec3f&) override {}
  void set_color(FaceHandle, const OM::Vec4f&) override {}
  void set_status(FaceHandle, const StatusInfo&) override {}
  void add_texture_information(int, std::string) override {}
  size_t n_vertices() const override { return points.size(); }
  size_t n_faces() const override { return faces.size(); }
  size_t n_edges() const override { return 0; }
};

// Presents a TriangleMesh to OpenMesh's writers. Half-edge handles are corner ids:
// corner_offset_[f] + k is corner k of face f.
class RawExporter : public OM::IO::BaseExporter {
 public:
  RawExporter(const TriangleMesh& mesh, bool triangles_only, bool corner_uvs, bool vertex_uvs)
      : mesh_(mesh), corner_uvs_(corner_uvs), vertex_uvs_(vertex_uvs) {
    if (triangles_only || mesh.polygons.empty()) {
      faces_.resize(mesh.F.rows());
      for (int f = 0; f < mesh.F.rows(); ++f) faces_[f] = {mesh.F(f, 0), mesh.F(f, 1), mesh.F(f, 2)};
      uv_faces_ = nullptr;
    } else {
      faces_ = mesh.polygons;
      uv_faces_ = mesh.has_uvs() ? &mesh.polygon_uvs : nullptr;
    }
    triangles_ = std::all_of(faces_.begin(), faces_.end(),
                             [](const std::vector<int>& f) { return f.size() == 3; });
    corner_offset_.resize(faces_.size() + 1, 0);
    for (size_t f = 0; f < faces_.size(); ++f)
      corner_offset_[f + 1] = corner_offset_[f] + static_cast<int>(faces_[f].size());
    if (uv_faces_ == nullptr) corner_uvs_ = false;
    if (!mesh.has_uvs()) vertex_uvs_ = false;
    if (vertex_uvs_) {
      // First corner's UV per vertex (PLY stores one UV per vertex).
      vertex_uv_.assign(mesh.V.rows(), Eigen::Vector2d(0, 0));
      std::vector<char> set(mesh.V.rows(), 0);
      for (size_t f = 0; f < mesh.polygons.size(); ++f)
        for (size_t k = 0; k < mesh.polygons[f].size(); ++k) {
          const int v = mesh.polygons[f][k];
          if (!set[v] && f < mesh.polygon_uvs.size() && k < mesh.polygon_uvs[f].size()) {
            vertex_uv_[v] = mesh.UV.row(mesh.polygon_uvs[f][k]).transpose();
            set[v] = 1;
          }
        }
    }
  }

  OM::Vec3f point(VertexHandle vh) const override { return OM::Vec3f(pointd(vh)); }
  OM::Vec3d pointd(VertexHandle vh) const override {
    return OM::Vec3d(mesh_.V(vh.idx(), 0), mesh_.V(vh.idx(), 1), mesh_.V(vh.idx(), 2));
  }
  bool is_point_double() const override { return true; }
  OM::Vec3f normal(VertexHandle) const override { return OM::Vec3f(0, 0, 0); }
  OM::Vec3d normald(VertexHandle) const override { return OM::Vec3d(0, 0, 0); }
  bool is_normal_double() const override { return false; }
  OM::Vec3uc color(VertexHandle) const override { return OM::Vec3uc(0, 0, 0); }
  OM::Vec4uc colorA(VertexHandle) const override { return OM::Vec4uc(0, 0, 0, 0); }
  OM::Vec3ui colori(VertexHandle) const override { return OM::Vec3ui(0, 0, 0); }
  OM::Vec4ui colorAi(VertexHandle) const override { return OM::Vec4ui(0, 0, 0, 0); }
  OM::Vec3f colorf(VertexHandle) const override { return OM::Vec3f(0, 0, 0); }
  OM::Vec4f colorAf(VertexHandle) const override { return OM::Vec4f(0, 0, 0, 0); }
  OM::Vec2f texcoord(VertexHandle vh) const override {
    if (!vertex_uvs_) return OM::Vec2f(0, 0);
    return OM::Vec2f(float(vertex_uv_[vh.idx()][0]), float(vertex_uv_[vh.idx()][1]));
  }
  OM::Vec2f texcoord(HalfedgeHandle heh) const override {
    if (!corner_uvs_ || !heh.is_valid()) return OM::Vec2f(0, 0);
    const auto [f, k] = CornerOf(heh.idx());
    const int uv = (*uv_faces_)[f][k];
    return OM::Vec2f(float(mesh_.UV(uv, 0)), float(mesh_.UV(uv, 1)));
  }
  StatusInfo status(VertexHandle) const override { return {}; }
  unsigned int get_vhandles(FaceHandle fh, std::vector<VertexHandle>& out) const override {
    const auto& face = faces_[fh.idx()];
    out.clear();
    for (int v : face) out.emplace_back(v);
    return static_cast<unsigned int>(face.size());
  }
  HalfedgeHandle getHeh(FaceHandle fh, VertexHandle vh) const override {
    const auto& face = faces_[fh.idx()];
    const auto it = std::find(face.begin(), face.end(), vh.idx());
    if (it == face.end()) return HalfedgeHandle();
    return HalfedgeHandle(corner_offset_[fh.idx()] + static_cast<int>(it - face.begin()));
  }
  unsigned int get_face_texcoords(std::vector<OM::Vec2f>& out) const override {
    out.clear();
    if (!corner_uvs_) return 0;
    for (int c = 0; c < corner_offset_.back(); ++c) out.push_back(texcoord(HalfedgeHandle(c)));
    return static_cast<unsigned int>(out.size());
  }
  OM::Vec3f normal(FaceHandle) const override { return OM::Vec3f(0, 0, 0); }
  OM::Vec3d normald(FaceHandle) const override { return OM::Vec3d(0, 0, 0); }
  OM::Vec3uc color(FaceHandle) const override { return OM::Vec3uc(0, 0, 0); }
  OM::Vec4uc colorA(FaceHandle) const override { return OM::Vec4uc(0, 0, 0, 0); }
  OM::Vec3ui colori(FaceHandle) const override { return OM::Vec3ui(0, 0, 0); }
  OM::Vec4ui colorAi(FaceHandle) const override { return OM::Vec4ui(0, 0, 0, 0); }
  OM::Vec3f colorf(FaceHandle) const override { return OM::Vec3f(0, 0, 0); }
  OM::Vec4f colorAf(FaceHandle) const override { return OM::Vec4f(0, 0, 0, 0); }
  StatusInfo status(FaceHandle) const override { return {}; }
  OM::Vec3uc color(OM::EdgeHandle) const override { return OM::Vec3uc(0, 0, 0); }
  OM::Vec4uc colorA(OM::EdgeHandle) const override { return OM::Vec4uc(0, 0, 0, 0); }
  OM::Vec3ui colori(OM::EdgeHandle) const override { return OM::Vec3ui(0, 0, 0); }
  OM::Vec4ui colorAi(OM::EdgeHandle) const override { return OM::Vec4ui(0, 0, 0, 0); }
  OM::Vec3f colorf(OM::EdgeHandle) const override { return OM::Vec3f(0, 0, 0); }
  OM::Vec4f colorAf(OM::EdgeHandle) const override { return OM::Vec4f(0, 0, 0, 0); }
  StatusInfo status(OM::EdgeHandle) const override { return {}; }
  int get_halfedge_id(VertexHandle) override { return -1; }
  int get_halfedge_id(FaceHandle) override { return -1; }
  int get_next_halfedge_id(HalfedgeHandle) override { return -1; }
  int get_to_vertex_id(HalfedgeHandle) override { return -1; }
  int get_face_id(HalfedgeHandle) override { return -1; }
  StatusInfo status(HalfedgeHandle) const override { return {}; }
  size_t n_vertices() const override { return mesh_.V.rows(); }
  size_t n_faces() const override { return faces_.size(); }
  size_t n_edges() const override { return 0; }
  bool is_triangle_mesh() const override { return triangles_; }
  bool has_vertex_texcoords() const override { return vertex_uvs_; }
  // The PLY writer looks for custom properties here; there are none.
  const OM::BaseKernel* kernel() override { return &kernel_; }

 private:
  std::pair<int, int> CornerOf(int corner) const {
    const auto it = std::upper_bound(corner_offset_.begin(), corner_offset_.end(), corner);
    const int f = static_cast<int>(it - corner_offset_.begin()) - 1;
    return {f, corner - corner_offset_[f]};
  }

  const TriangleMesh& mesh_;
  std::vector<std::vector<int>> faces_;
  const std::vector<std::vector<int>>* uv_faces_ = nullptr;
  std::vector<int> corner_offset_;
  std::vector<Eigen::Vector2d> vertex_uv_;
  bool corner_uvs_, vertex_uvs_;
  bool triangles_ = true;
  OM::BaseKernel kernel_;
};

}  // namespace

MeshReadResult ReadMesh(const std::filesystem::path& path) {
  CheckMeshExtension(path);
  if (!std::filesystem::is_regular_file(path)) ThrowInvalid(path.string(), ": no such mesh file");
  CheckFileCoordinates(path, Extension(path));
  RawImporter importer;
  OM::IO::Options options = OM::IO::Options::FaceTexCoord | OM::IO::Options::VertexTexCoord;
  if (!OM::IO::IOManager().read(path.string(), importer, options))
    ThrowInvalid(path.string(), ": OpenMesh could not read this mesh");
  if (importer.points.empty()) ThrowInvalid(path.string(), ": the mesh has no vertices");
  // Binary PLY coordinates are not text: checked as read.
  for (size_t i = 0; i < importer.points.size(); ++i)
    if (!importer.points[i].allFinite())
      ThrowInvalid(path.string(), ": vertex ", i, " has a non-finite coordinate (",
                   importer.points[i][0], ", ", importer.points[i][1], ", ",
                   importer.points[i][2], ")");

  MeshReadResult result;
  TriangleMesh& mesh = result.mesh;
  const int n = static_cast<int>(importer.points.size());
  mesh.V.resize(n, 3);
  for (int i = 0; i < n; ++i) mesh.V.row(i) = importer.points[i].transpose();
  mesh.polygons = std::move(importer.faces);
  for (size_t f = 0; f < mesh.polygons.size(); ++f)
    for (int v : mesh.polygons[f])
      if (v < 0 || v >= n)
        ThrowInvalid(path.string(), ": face ", f, " refers to vertex ", v, " outside 0..", n - 1);

  // UVs: per corner when the reader gave them (OBJ), else per vertex (PLY u v).
  const bool corner_uvs = options.face_has_texcoord() &&
                          std::any_of(importer.face_uvs.begin(), importer.face_uvs.end(),
                                      [](const auto& c) { return !c.empty(); });
  const bool vertex_uvs = !corner_uvs && options.vertex_has_texcoord() &&
                          std::any_of(importer.has_vertex_uv.begin(), importer.has_vertex_uv.end(),
                                      [](char c) { return c != 0; });
  if (corner_uvs) {
    std::map<std::pair<double, double>, int> index;
    std::vector<Eigen::Vector2d> table;
    mesh.polygon_uvs.resize(mesh.polygons.size());
    for (size_t f = 0; f < mesh.polygons.size(); ++f) {
      const auto& corners = importer.face_uvs[f];
      for (size_t k = 0; k < mesh.polygons[f].size(); ++k) {
        const Eigen::Vector2d uv = k < corners.size() ? corners[k] : Eigen::Vector2d(0, 0);
        const auto [it, added] = index.emplace(std::make_pair(uv[0], uv[1]), int(table.size()));
        if (added) table.push_back(uv);
        mesh.polygon_uvs[f].push_back(it->second);
      }
    }
    mesh.UV.resize(table.size(), 2);
    for (size_t i = 0; i < table.size(); ++i) mesh.UV.row(i) = table[i].transpose();
  } else if (vertex_uvs) {
    mesh.UV.resize(n, 2);
    for (int i = 0; i < n; ++i) mesh.UV.row(i) = importer.vertex_uvs[i].transpose();
    mesh.polygon_uvs = mesh.polygons;
  }
  TriangulatePolygons(&mesh);
  result.report = AnalyzeMesh(mesh.V, mesh.F);
  result.report.polygons = static_cast<int>(mesh.polygons.size());
  // OpenMesh's OBJ reader silently drops faces that repeat a vertex: count the "f" lines.
  int dropped = importer.skipped_faces;
  if (Extension(path) == ".obj") {
    std::ifstream in(path);
    std::string line;
    int face_lines = 0;
    while (std::getline(in, line)) face_lines += line.rfind("f ", 0) == 0 ? 1 : 0;
    dropped = std::max(dropped, face_lines - static_cast<int>(mesh.polygons.size()));
  }
  if (dropped > 0)
    result.warnings.push_back(Concat(path.string(), ": skipped ", dropped,
                                     " face(s) with fewer than 3 distinct vertices"));
  return result;
}

void CheckMeshExtension(const std::filesystem::path& path) {
  const std::string ext = Extension(path);
  if (ext != ".obj" && ext != ".ply" && ext != ".off" && ext != ".stl")
    ThrowInvalid(path.string(), ": unknown mesh format '", ext, "' (use .obj, .ply, .off or .stl)");
}

TriangleMesh ReadTriangleMesh(const std::filesystem::path& path) { return ReadMesh(path).mesh; }

void WriteMesh(const std::filesystem::path& path, const TriangleMesh& mesh,
               const MeshWriteOptions& options) {
  CheckMeshExtension(path);
  ValidateMesh(mesh.V, mesh.F, path.string());
  const std::string ext = Extension(path);
  const bool stl = ext == ".stl";
  const bool corner_uvs = options.uvs && mesh.has_uvs() && ext == ".obj";
  const bool vertex_uvs = options.uvs && mesh.has_uvs() && ext == ".ply";
  RawExporter exporter(mesh, stl, corner_uvs, vertex_uvs);
  OM::IO::Options write_options = OM::IO::Options::Default;
  if (options.binary && (ext == ".ply" || stl)) write_options += OM::IO::Options::Binary;
  if (corner_uvs) write_options += OM::IO::Options::FaceTexCoord;
  if (vertex_uvs) write_options += OM::IO::Options::VertexTexCoord;
  if (!path.parent_path().empty()) std::filesystem::create_directories(path.parent_path());
  // Through a stream, complete or not at all: the previous file stays when writing fails.
  AtomicFile file(path);
  if (!OM::IO::IOManager().write(file.stream(), ext, exporter, write_options, options.precision))
    ThrowInvalid(path.string(), ": OpenMesh could not write this mesh");
  file.Commit();
}

}  // namespace meshcap
