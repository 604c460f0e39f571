#include "mesh/decimate.h"

#include <algorithm>
#include <numeric>

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/System/omstream.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

#include "util/error.h"

namespace meshcap {

Decimation Decimate(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, int target_vertices,
                    int target_faces, const std::vector<int>& keep) {
  if (target_vertices < 0 || target_faces < 0 || (target_vertices == 0 && target_faces == 0))
    ThrowInvalid("Decimate: give a positive vertex or face count");
  using Mesh = OpenMesh::TriMesh_ArrayKernelT<>;
  Mesh mesh;
  mesh.request_vertex_status();
  OpenMesh::VPropHandleT<int> original;
  mesh.add_property(original);
  std::vector<Mesh::VertexHandle> handles;
  handles.reserve(V.rows());
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    handles.push_back(mesh.add_vertex(Mesh::Point(V(i, 0), V(i, 1), V(i, 2))));
    mesh.property(original, handles.back()) = static_cast<int>(i);
  }
  // OpenMesh reports each face it refuses on its error stream: a real scan can have thousands.
  struct Quiet {
    const bool was = omerr().is_enabled();
    Quiet() { omerr().disable(); }
    ~Quiet() { if (was) omerr().enable(); }
  } quiet;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int c = 0; c < 3; ++c)
      if (F(f, c) < 0 || F(f, c) >= V.rows())
        ThrowInvalid("Decimate: face ", f, " refers to vertex ", F(f, c), " of ", V.rows());
    if (F(f, 0) == F(f, 1) || F(f, 1) == F(f, 2) || F(f, 0) == F(f, 2)) continue;
    mesh.add_face(handles[F(f, 0)], handles[F(f, 1)], handles[F(f, 2)]);  // invalid: left out
  }
  for (int k : keep) {
    if (k < 0 || k >= V.rows()) ThrowInvalid("Decimate: kept vertex ", k, " of ", V.rows());
    mesh.status(handles[k]).set_locked(true);
  }
  mesh.request_face_normals();  // the normal-flipping check compares them
  mesh.update_face_normals();
  OpenMesh::Decimater::DecimaterT<Mesh> decimater(mesh);
  OpenMesh::Decimater::ModQuadricT<Mesh>::Handle quadric;
  OpenMesh::Decimater::ModNormalFlippingT<Mesh>::Handle normal_flipping;
  decimater.add(quadric);
  decimater.add(normal_flipping);
  if (!decimater.initialize()) throw Error("Decimate: OpenMesh's decimater did not initialise");
  decimater.decimate_to_faces(target_vertices, target_faces);
  mesh.garbage_collection();

  // Garbage collection fills the holes from the end: put the survivors back in input order.
  std::vector<int> order(mesh.n_vertices()), position(mesh.n_vertices());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return mesh.property(original, mesh.vertex_handle(a)) <
           mesh.property(original, mesh.vertex_handle(b));
  });
  Decimation out;
  out.vertices.resize(order.size());
  for (size_t k = 0; k < order.size(); ++k) {
    out.vertices[k] = mesh.property(original, mesh.vertex_handle(order[k]));
    position[order[k]] = static_cast<int>(k);
  }
  out.F.resize(mesh.n_faces(), 3);
  for (const auto& f : mesh.faces()) {
    int k = 0;
    for (const auto& v : f.vertices()) out.F(f.idx(), k++) = position[v.idx()];
  }
  return out;
}

}  // namespace meshcap
