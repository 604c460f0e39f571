#include "silhouette/visual_hull.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <map>
#include <mutex>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "silhouette/silhouette.h"
#include "util/error.h"

namespace meshcap {

bool VisualHullOptions::Check(std::string* error) const {
  auto fail = [&](const char* message) {
    if (error) *error = std::string("VisualHullOptions.") + message;
    return false;
  };
  if (!(voxel_size > 0 && std::isfinite(voxel_size))) return fail("voxel_size must be positive");
  if (has_bounds && !(bounds_min.array() < bounds_max.array()).all())
    return fail("bounds_min must be below bounds_max on every axis");
  if (coarse_resolution < 4 || coarse_resolution > 1024)
    return fail("coarse_resolution must be in [4, 1024]");
  if (block_size < 1 || block_size > 64) return fail("block_size must be in [1, 64]");
  if (!(footprint >= 0 && footprint <= 1)) return fail("footprint must be in [0, 1]");
  if (!(pixel_slack >= 0 && pixel_slack <= 100)) return fail("pixel_slack must be in [0, 100]");
  if (min_views < 1) return fail("min_views must be >= 1");
  if (max_misses < 0) return fail("max_misses must be >= 0");
  if (max_voxels < 1) return fail("max_voxels must be positive");
  if (surface_smoothing < 0 || surface_smoothing > 10)
    return fail("surface_smoothing must be in [0, 10]");
  return true;
}

bool VisualHull::Contains(const Eigen::Vector3d& point, double tolerance) const {
  if (voxel_size <= 0) return false;
  const Eigen::Vector3d g = (point - origin) / voxel_size;
  const double reach = 0.5 + std::max(0.0, tolerance) / voxel_size;
  // Voxels i with |g - i| <= reach on every axis.
  const Eigen::Vector3i lo = (g.array() - reach).ceil().cast<int>();
  const Eigen::Vector3i hi = (g.array() + reach).floor().cast<int>();
  for (int k = lo.z(); k <= hi.z(); ++k)
    for (int j = lo.y(); j <= hi.y(); ++j)
      for (int i = lo.x(); i <= hi.x(); ++i)
        if (Occupied(i, j, k)) return true;
  return false;
}

namespace {

// One camera's silhouette, prepared for sphere-vs-silhouette tests.
struct View {
  const Camera* camera;
  cv::Mat dist_out;  // CV_32F pixels to the nearest subject pixel (0 on the subject)
  cv::Mat dist_in;   // CV_32F pixels to the nearest background pixel (0 off the subject)
};

enum class Test { kOutside, kInside, kPartial, kAbstain };

// Classifies a world sphere (centre, radius in metres) against one view, with a radius scale
// for the silhouette test and the pixel slack. A region (coarse cell or block) that reaches
// across the camera's plane cannot be decided (kPartial): its part in front may hold the
// subject, and the coarse cells are large enough to reach a camera.
Test Classify(const View& view, const Eigen::Vector3d& centre, double radius,
              double test_scale, double slack, const VisualHullOptions& options, bool region) {
  const Camera& camera = *view.camera;
  const Eigen::Vector3d in_camera = camera.PointInCamera(centre);
  Eigen::Vector2d pixel;
  if (region && in_camera.z() <= radius && in_camera.z() > -radius) return Test::kPartial;
  if (in_camera.z() <= radius || !camera.Project(centre, &pixel))
    return options.outside_image_carves ? Test::kOutside : Test::kAbstain;
  const double rho = camera.SphereImageRadius(in_camera, radius);
  const double test = (test_scale > 0 ? rho * test_scale : 0.0) + slack;  // rho may be infinite
  const Camera::ClampedPixel at = camera.ClampToImage(pixel);
  if (at.off_image > 0.5 + test) {
    return options.outside_image_carves ? Test::kOutside : Test::kAbstain;
  }
  // Lower bound of the distance from the projected sphere's centre to the subject.
  const double to_subject = view.dist_out.at<float>(at.y, at.x) - at.off_image;
  if (to_subject > test) return Test::kOutside;
  if (at.off_image == 0 && view.dist_in.at<float>(at.y, at.x) >= rho + 2.0)
    return Test::kInside;
  return Test::kPartial;
}

// The default search box: around the camera centres, grown by half its largest extent on every
// side (cameras surround the subject).
void SearchBox(const std::vector<Camera>& cameras, Eigen::Vector3d* lo, Eigen::Vector3d* hi) {
  *lo = *hi = cameras.front().Center();
  for (const Camera& camera : cameras) {
    *lo = lo->cwiseMin(camera.Center());
    *hi = hi->cwiseMax(camera.Center());
  }
  const double grow = 0.5 * std::max((*hi - *lo).maxCoeff(), 1.0);
  lo->array() -= grow;
  hi->array() += grow;
}

// Region tests (coarse voxels, blocks) must never carve a voxel the fine test would keep: their
// slack covers the voxel test's and the rounding of two projections to pixel centres (up to
// 0.71 px each).
double RegionSlack(const VisualHullOptions& options) { return options.pixel_slack + 1.5; }

// Decision for a sphere over all views: kOutside when any view carves it (or too few see it),
// kInside when every view has it fully inside, else kPartial.
Test ClassifyAll(const std::vector<View>& views, const Eigen::Vector3d& centre, double radius,
                 double test_scale, double slack, const VisualHullOptions& options,
                 bool region) {
  bool all_inside = true;
  int voting = 0, misses = 0;
  for (const View& view : views) {
    const Test t = Classify(view, centre, radius, test_scale, slack, options, region);
    if (t == Test::kOutside && ++misses > options.max_misses) return Test::kOutside;
    if (t == Test::kAbstain) continue;
    ++voting;
    all_inside &= t == Test::kInside;
  }
  const int needed = options.outside_image_carves ? static_cast<int>(views.size())
                                                  : std::min<int>(options.min_views, views.size());
  if (voting < needed) return Test::kOutside;
  return all_inside ? Test::kInside : Test::kPartial;
}

std::vector<View> MakeViews(const std::vector<Camera>& cameras,
                            const std::vector<cv::Mat>& silhouettes) {
  if (cameras.empty()) ThrowInvalid("visual hull: no cameras");
  CheckSilhouettes("visual hull", cameras, silhouettes, false);
  std::vector<View> views(cameras.size());
  cv::parallel_for_(cv::Range(0, static_cast<int>(cameras.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      View& view = views[i];
      view.camera = &cameras[i];
      const cv::Mat subject = silhouettes[i] != 0;
      cv::distanceTransform(~subject, view.dist_out, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
      // Outside the image counts as background for the inside test: pad with a zero border.
      cv::Mat padded;
      cv::copyMakeBorder(subject, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
      cv::Mat dist_in;
      cv::distanceTransform(padded, dist_in, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
      view.dist_in = dist_in(cv::Rect(1, 1, subject.cols, subject.rows)).clone();
    }
  });
  return views;
}

// ------------------------------------------------------------------------------------------------
// Marching cubes tables, generated from the cube's geometry (no hand-typed table): for each of
// the 256 corner configurations, the isosurface's polygons are the loops formed by the segments
// each face contributes; a face with two diagonal inside corners separates them.

struct CubeTables {
  std::array<std::array<int, 2>, 12> edge_corners;
  std::array<std::vector<std::array<int, 3>>, 256> triangles;  // cube edge ids
};

Eigen::Vector3d CornerOffset(int c) { return Eigen::Vector3d(c & 1, (c >> 1) & 1, (c >> 2) & 1); }

CubeTables BuildCubeTables() {
  CubeTables tables;
  std::map<std::pair<int, int>, int> edge_of;
  int e = 0;
  for (int axis = 0; axis < 3; ++axis)
    for (int c = 0; c < 8; ++c)
      if (!(c & (1 << axis))) {
        tables.edge_corners[e] = {c, c | (1 << axis)};
        edge_of[{c, c | (1 << axis)}] = e;
        ++e;
      }
  auto edge = [&](int a, int b) { return edge_of.at({std::min(a, b), std::max(a, b)}); };

  for (int config = 0; config < 256; ++config) {
    auto inside = [&](int c) { return (config >> c) & 1; };
    std::vector<std::vector<int>> neighbours(12);
    for (int axis = 0; axis < 3; ++axis) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      for (int side = 0; side < 2; ++side) {
        const int q[4] = {side << axis, (side << axis) | (1 << u),
                          (side << axis) | (1 << u) | (1 << v), (side << axis) | (1 << v)};
        int edges[4], crossing[4], n = 0;
        for (int i = 0; i < 4; ++i) {
          edges[i] = edge(q[i], q[(i + 1) % 4]);
          if (inside(q[i]) != inside(q[(i + 1) % 4])) crossing[n++] = i;
        }
        auto link = [&](int a, int b) {
          neighbours[a].push_back(b);
          neighbours[b].push_back(a);
        };
        if (n == 2) link(edges[crossing[0]], edges[crossing[1]]);
        if (n == 4)
          for (int i = 0; i < 4; ++i)
            if (inside(q[i])) link(edges[(i + 3) % 4], edges[i]);
      }
    }
    std::vector<bool> used(12, false);
    for (int start = 0; start < 12; ++start) {
      if (used[start] || neighbours[start].empty()) continue;
      std::vector<int> loop{start};
      used[start] = true;
      int previous = start, current = neighbours[start][0];
      while (current != start) {
        loop.push_back(current);
        used[current] = true;
        const int next = neighbours[current][0] == previous ? neighbours[current][1]
                                                             : neighbours[current][0];
        previous = current;
        current = next;
      }
      // Orient: the polygon's normal must point from the inside corners to the outside ones.
      Eigen::Vector3d normal = Eigen::Vector3d::Zero(), outward = Eigen::Vector3d::Zero();
      for (size_t i = 0; i < loop.size(); ++i) {
        const auto& a = tables.edge_corners[loop[i]];
        const auto& b = tables.edge_corners[loop[(i + 1) % loop.size()]];
        const Eigen::Vector3d pa = 0.5 * (CornerOffset(a[0]) + CornerOffset(a[1]));
        const Eigen::Vector3d pb = 0.5 * (CornerOffset(b[0]) + CornerOffset(b[1]));
        normal += pa.cross(pb);
        const int in = inside(a[0]) ? a[0] : a[1], out = inside(a[0]) ? a[1] : a[0];
        outward += CornerOffset(out) - CornerOffset(in);
      }
      if (normal.dot(outward) < 0) std::reverse(loop.begin(), loop.end());
      for (size_t i = 1; i + 1 < loop.size(); ++i)
        tables.triangles[config].push_back({loop[0], loop[i], loop[i + 1]});
    }
  }
  return tables;
}

const CubeTables& Tables() {
  static const CubeTables tables = BuildCubeTables();
  return tables;
}

void BoxSmooth(std::vector<float>* values, const Eigen::Vector3i& dims) {
  // Zero beyond the border: the grid is padded with empty voxels. Each pass adds whole rows
  // (x contiguous), so the loops vectorise.
  std::vector<float> tmp(values->size());
  const int64_t nx = dims.x(), ny = dims.y(), nz = dims.z();
  for (int64_t r = 0; r < ny * nz; ++r) {  // along x
    const float* in = values->data() + r * nx;
    float* out = tmp.data() + r * nx;
    for (int64_t i = 0; i < nx; ++i)
      out[i] = (in[i] + (i > 0 ? in[i - 1] : 0.0f) + (i + 1 < nx ? in[i + 1] : 0.0f)) / 3.0f;
  }
  // Along y (stride nx) and z (stride nx * ny): a row plus the rows before and after it.
  const auto along = [&](const std::vector<float>& in, std::vector<float>& out, int64_t count,
                         int64_t stride, auto row_of) {
    for (int64_t r = 0; r < ny * nz; ++r) {
      const int64_t c = row_of(r);
      const float* mid = in.data() + r * nx;
      const float* before = c > 0 ? mid - stride : nullptr;
      const float* after = c + 1 < count ? mid + stride : nullptr;
      float* o = out.data() + r * nx;
      for (int64_t i = 0; i < nx; ++i)
        o[i] = (mid[i] + (before ? before[i] : 0.0f) + (after ? after[i] : 0.0f)) / 3.0f;
    }
  };
  along(tmp, *values, ny, nx, [&](int64_t r) { return r % ny; });
  along(*values, tmp, nz, nx * ny, [&](int64_t r) { return r / ny; });
  values->swap(tmp);
}

}  // namespace

void MarchingCubes(const std::vector<float>& values, const Eigen::Vector3i& dims,
                   const Eigen::Vector3d& origin, double spacing, float iso, Eigen::MatrixXd* V,
                   Eigen::MatrixXi* F) {
  const int64_t nx = dims.x(), ny = dims.y(), nz = dims.z();
  if (nx < 2 || ny < 2 || nz < 2 || static_cast<int64_t>(values.size()) != nx * ny * nz)
    ThrowInvalid("MarchingCubes: values must hold dims.x * dims.y * dims.z >= 8 samples");
  const CubeTables& tables = Tables();
  auto at = [&](int64_t i, int64_t j, int64_t k) { return values[i + nx * (j + ny * k)]; };
  // A vertex per crossed grid edge, shared by the cubes around it. Edges are keyed by their
  // lower grid point and axis; only two planes of them are live at a time: the x and y edges
  // of planes k and k + 1 and the z edges between them.
  std::vector<int> planes[2] = {std::vector<int>(nx * ny * 2, -1),
                                std::vector<int>(nx * ny * 2, -1)};
  std::vector<int> z_edges(nx * ny);
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> faces;
  // Per row of samples (j, k): 0 all outside, 1 all inside, 2 mixed. A row of cubes whose four
  // sample rows are all outside or all inside holds no surface.
  std::vector<uint8_t> row_state(ny * nz);
  for (int64_t r = 0; r < ny * nz; ++r) {
    const float* row = values.data() + r * nx;
    const bool first = row[0] > iso;
    uint8_t state = first;
    for (int64_t i = 1; i < nx && state != 2; ++i)
      if ((row[i] > iso) != first) state = 2;
    row_state[r] = state;
  }
  for (int64_t k = 0; k + 1 < nz; ++k) {
    std::swap(planes[0], planes[1]);  // plane k + 1 of the last step is plane k now
    std::fill(planes[1].begin(), planes[1].end(), -1);
    std::fill(z_edges.begin(), z_edges.end(), -1);
    for (int64_t j = 0; j + 1 < ny; ++j) {
      const uint8_t s00 = row_state[j + ny * k], s10 = row_state[j + 1 + ny * k],
                    s01 = row_state[j + ny * (k + 1)], s11 = row_state[j + 1 + ny * (k + 1)];
      if (s00 != 2 && s00 == s10 && s00 == s01 && s00 == s11) continue;
      for (int64_t i = 0; i + 1 < nx; ++i) {
        int config = 0;
        float corner[8];
        for (int c = 0; c < 8; ++c) {
          corner[c] = at(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
          if (corner[c] > iso) config |= 1 << c;
        }
        if (config == 0 || config == 255) continue;
        int edge_vertex[12];
        for (int e = 0; e < 12; ++e) edge_vertex[e] = -1;
        for (const auto& triangle : tables.triangles[config]) {
          int ids[3];
          for (int t = 0; t < 3; ++t) {
            const int e = triangle[t];
            if (edge_vertex[e] < 0) {
              const int a = tables.edge_corners[e][0], b = tables.edge_corners[e][1];
              const int axis = (b ^ a) == 1 ? 0 : (b ^ a) == 2 ? 1 : 2;
              const int64_t pi = i + (a & 1), pj = j + ((a >> 1) & 1), pk = k + ((a >> 2) & 1);
              int& shared = axis == 2 ? z_edges[pi + nx * pj]
                                      : planes[pk - k][(pi + nx * pj) * 2 + axis];
              if (shared < 0) {
                const double fraction = (iso - corner[a]) / double(corner[b] - corner[a]);
                Eigen::Vector3d p{static_cast<double>(pi), static_cast<double>(pj),
                                  static_cast<double>(pk)};
                p[axis] += fraction;
                shared = static_cast<int>(vertices.size());
                vertices.push_back(origin + spacing * p);
              }
              edge_vertex[e] = shared;
            }
            ids[t] = edge_vertex[e];
          }
          faces.emplace_back(ids[0], ids[1], ids[2]);
        }
      }
    }
  }
  V->resize(static_cast<Eigen::Index>(vertices.size()), 3);
  for (size_t v = 0; v < vertices.size(); ++v) V->row(v) = vertices[v].transpose();
  F->resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) F->row(f) = faces[f].transpose();
}

double SurfaceVolume(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  double six_volume = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    six_volume += a.dot(b.cross(c));
  }
  return six_volume / 6.0;
}

VisualHull CarveVisualHull(const std::vector<Camera>& cameras,
                           const std::vector<cv::Mat>& silhouettes,
                           const VisualHullOptions& options, const ProgressCallback& progress) {
  std::string error;
  if (!options.Check(&error)) ThrowInvalid(error);
  if (options.skip_empty_silhouettes && cameras.size() == silhouettes.size()) {
    std::vector<Camera> seen_cameras;
    std::vector<cv::Mat> seen;
    std::string empty;
    for (size_t i = 0; i < cameras.size(); ++i) {
      if (!silhouettes[i].empty() && silhouettes[i].type() == CV_8U &&
          cv::countNonZero(silhouettes[i]) == 0) {
        empty += (empty.empty() ? "'" : ", '") + cameras[i].name + "'";
        continue;
      }
      seen_cameras.push_back(cameras[i]);
      seen.push_back(silhouettes[i]);
    }
    if (!empty.empty()) {
      if (seen.size() < 2)
        throw Error(Concat("visual hull: empty silhouettes in cameras ", empty, ": fewer than "
                           "two cameras see the subject"));
      VisualHullOptions rest = options;
      rest.skip_empty_silhouettes = false;
      if (!rest.has_bounds) {  // the box the whole rig surrounds, not the remaining cameras'
        rest.has_bounds = true;
        SearchBox(cameras, &rest.bounds_min, &rest.bounds_max);
      }
      return CarveVisualHull(seen_cameras, seen, rest, progress);
    }
  }
  const std::vector<View> views = MakeViews(cameras, silhouettes);
  ProgressReporter reporter(progress ? progress : [](const Progress&) { return true; });

  Eigen::Vector3d lo = options.bounds_min, hi = options.bounds_max;
  if (!options.has_bounds) SearchBox(cameras, &lo, &hi);

  // Coarse passes: conservative (bounding spheres), they find the subject's box. The first
  // covers the search box at a quarter of coarse_resolution, the second the box it found at the
  // full one (one pass over the whole search box took most of the carving's time).
  const auto find_box = [&](const Eigen::Vector3d lo, const Eigen::Vector3d hi, double cell,
                            Eigen::Vector3d* found_lo, Eigen::Vector3d* found_hi) {
    const Eigen::Vector3i dims = ((hi - lo) / cell).array().ceil().cast<int>().max(1);
    *found_lo = Eigen::Vector3d::Constant(1e300);
    *found_hi = -*found_lo;
    std::mutex found_mutex;
    cv::parallel_for_(cv::Range(0, dims.z()), [&](const cv::Range& range) {
      Eigen::Vector3d local_lo = Eigen::Vector3d::Constant(1e300), local_hi = -local_lo;
      for (int k = range.start; k < range.end; ++k)
        for (int j = 0; j < dims.y(); ++j)
          for (int i = 0; i < dims.x(); ++i) {
            const Eigen::Vector3d centre = lo + cell * (Eigen::Vector3d(i, j, k).array() + 0.5).matrix();
            if (ClassifyAll(views, centre, cell * std::sqrt(3.0) / 2, 1.0, RegionSlack(options),
                            options, /*region=*/true) == Test::kOutside)
              continue;
            local_lo = local_lo.cwiseMin(centre);
            local_hi = local_hi.cwiseMax(centre);
          }
      std::lock_guard<std::mutex> lock(found_mutex);
      *found_lo = found_lo->cwiseMin(local_lo);
      *found_hi = found_hi->cwiseMax(local_hi);
    });
    if (!(found_lo->array() <= found_hi->array()).all())
      throw Error("visual hull: the silhouettes do not intersect (every voxel carved)");
    // The kept cells' extent.
    found_lo->array() -= 0.5 * cell;
    found_hi->array() += 0.5 * cell;
  };
  const double coarse = (hi - lo).maxCoeff() / options.coarse_resolution;
  Eigen::Vector3d found_lo, found_hi;
  find_box(lo, hi, 4 * coarse, &found_lo, &found_hi);
  find_box(found_lo, found_hi, coarse, &found_lo, &found_hi);
  reporter.Report({"hull", "", -1, 0.1});

  // Fine grid over the found box (coarse voxels' extent), in blocks.
  const double voxel = options.voxel_size;
  found_lo.array() -= voxel;
  found_hi.array() += voxel;
  VisualHull hull;
  hull.voxel_size = voxel;
  hull.origin = found_lo;
  const Eigen::Vector3d extent = (found_hi - found_lo) / voxel;
  hull.dims = (extent.array().ceil() + 1).cast<int>();
  const int64_t total = static_cast<int64_t>(hull.dims.x()) * hull.dims.y() * hull.dims.z();
  if (total > options.max_voxels)
    ThrowInvalid("visual hull: the subject's box (", (found_hi - found_lo).transpose(),
                 " m) needs ", total, " voxels of ", voxel, " m, more than max_voxels = ",
                 options.max_voxels, "; use a larger voxel");
  hull.occupancy.assign(static_cast<size_t>(total), 0);
  const int block = options.block_size;
  const Eigen::Vector3i blocks = (hull.dims.array() + block - 1) / block;
  const double voxel_radius = voxel * std::sqrt(3.0) / 2;
  const int64_t nx = hull.dims.x(), nxy = nx * hull.dims.y();
  int slabs_done = 0;
  std::mutex count_mutex;  // counted and reported together, or the percent goes back
  // A region (voxels first..last) that is neither wholly carved nor wholly kept by its region
  // test is split in eight until its voxels are tested one by one: the region tests are
  // conservative, so the result is the voxel tests' at every level.
  const std::function<void(const Eigen::Vector3i&, const Eigen::Vector3i&)> carve_region =
      [&](const Eigen::Vector3i& first, const Eigen::Vector3i& last) {
        const Eigen::Vector3d c0 = hull.origin + voxel * first.cast<double>();
        const Eigen::Vector3d c1 = hull.origin + voxel * last.cast<double>();
        const Test test = ClassifyAll(views, 0.5 * (c0 + c1), 0.5 * (c1 - c0).norm() + voxel_radius,
                                      1.0, RegionSlack(options), options, /*region=*/true);
        if (test == Test::kOutside) return;
        const Eigen::Vector3i extent = last - first;
        if (test == Test::kPartial && extent.maxCoeff() >= 2) {
          const Eigen::Vector3i middle = first + extent / 2;
          for (int octant = 0; octant < 8; ++octant) {
            Eigen::Vector3i lo, hi;
            bool empty = false;
            for (int a = 0; a < 3; ++a) {
              const bool upper = (octant >> a) & 1;
              if (extent[a] == 0 && upper) empty = true;
              lo[a] = upper ? middle[a] + 1 : first[a];
              hi[a] = upper || extent[a] == 0 ? last[a] : middle[a];
            }
            if (!empty) carve_region(lo, hi);
          }
          return;
        }
        for (int k = first.z(); k <= last.z(); ++k)
          for (int j = first.y(); j <= last.y(); ++j)
            for (int i = first.x(); i <= last.x(); ++i) {
              bool keep = test == Test::kInside;
              if (!keep) {
                const Eigen::Vector3d centre = hull.origin + voxel * Eigen::Vector3d(i, j, k);
                keep = ClassifyAll(views, centre, voxel_radius, options.footprint,
                                   options.pixel_slack, options, /*region=*/false) !=
                       Test::kOutside;
              }
              if (keep) hull.occupancy[i + nx * j + nxy * k] = 1;
            }
      };
  cv::parallel_for_(cv::Range(0, blocks.z()), [&](const cv::Range& range) {
    for (int bk = range.start; bk < range.end; ++bk) {
      reporter.ThrowIfCancelled();
      for (int bj = 0; bj < blocks.y(); ++bj)
        for (int bi = 0; bi < blocks.x(); ++bi) {
          const Eigen::Vector3i first(bi * block, bj * block, bk * block);
          carve_region(first, (first.array() + block).min(hull.dims.array()) - 1);
        }
      if (progress) {
        const std::lock_guard<std::mutex> lock(count_mutex);
        reporter.Report({"hull", "", -1, 0.1 + 0.8 * ++slabs_done / double(blocks.z())});
      }
    }
  });

  // Statistics of the kept voxels.
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
  for (int k = 0; k < hull.dims.z(); ++k)
    for (int j = 0; j < hull.dims.y(); ++j)
      for (int i = 0; i < hull.dims.x(); ++i)
        if (hull.occupancy[i + nx * j + nxy * k]) {
          const Eigen::Vector3d p = Eigen::Vector3d(i, j, k) * voxel;
          ++hull.occupied;
          sum += p;
          outer += p * p.transpose();
        }
  if (hull.occupied == 0)
    throw Error("visual hull: the silhouettes do not intersect (every voxel carved)");
  const double n = static_cast<double>(hull.occupied);
  hull.volume = n * voxel * voxel * voxel;
  const Eigen::Vector3d mean = sum / n;
  hull.centroid = hull.origin + mean;
  const Eigen::Matrix3d covariance = outer / n - mean * mean.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);
  for (int a = 0; a < 3; ++a) {  // ascending -> descending
    hull.axes.col(a) = eigen.eigenvectors().col(2 - a);
    hull.axis_stddev[a] = std::sqrt(std::max(0.0, eigen.eigenvalues()[2 - a]));
  }
  if (hull.axes.determinant() < 0) hull.axes.col(2) *= -1;

  if (!options.surface) {
    reporter.Report({"hull", "", -1, 1.0});
    return hull;
  }
  // Surface: padded so that it closes.
  const Eigen::Vector3i padded = hull.dims.array() + 2;
  std::vector<float> field(static_cast<size_t>(padded.x()) * padded.y() * padded.z(), 0.0f);
  for (int k = 0; k < hull.dims.z(); ++k)
    for (int j = 0; j < hull.dims.y(); ++j)
      for (int i = 0; i < hull.dims.x(); ++i)
        if (hull.occupancy[i + nx * j + nxy * k])
          field[(i + 1) + int64_t(padded.x()) * ((j + 1) + int64_t(padded.y()) * (k + 1))] = 1;
  for (int pass = 0; pass < options.surface_smoothing; ++pass) BoxSmooth(&field, padded);
  MarchingCubes(field, padded, hull.origin - Eigen::Vector3d::Constant(voxel), voxel, 0.5f,
                &hull.V, &hull.F);
  reporter.Report({"hull", "", -1, 1.0});
  return hull;
}

VisualHull CarveVisualHull(SilhouetteExtractor& extractor, int frame,
                           const VisualHullOptions& options, const ProgressCallback& progress) {
  const Capture& capture = extractor.capture();
  std::vector<cv::Mat> silhouettes;
  for (int c = 0; c < static_cast<int>(capture.cameras.size()); ++c)
    silhouettes.push_back(extractor.Compute(c, frame));
  VisualHullOptions of_frame = options;
  of_frame.skip_empty_silhouettes = true;
  try {
    return CarveVisualHull(capture.calibration.cameras, silhouettes, of_frame, progress);
  } catch (const Cancelled&) {
    throw;
  } catch (const Error& e) {
    throw Error(Concat(capture.root.string(), ": frame ", frame, ": ", e.what()));
  }
}

void CheckSilhouettes(const std::string& what, const std::vector<Camera>& cameras,
                      const std::vector<cv::Mat>& silhouettes, bool allow_empty) {
  if (cameras.size() != silhouettes.size())
    ThrowInvalid(what, ": ", cameras.size(), " cameras but ", silhouettes.size(), " silhouettes");
  for (size_t i = 0; i < cameras.size(); ++i) {
    const Camera& camera = cameras[i];
    const cv::Mat& mask = silhouettes[i];
    if (mask.empty() && allow_empty) continue;
    if (mask.empty() || mask.type() != CV_8U)
      ThrowInvalid(what, ": camera '", camera.name, "': silhouette must be CV_8U");
    if (mask.cols != camera.width || mask.rows != camera.height)
      ThrowInvalid(what, ": camera '", camera.name, "': silhouette is ", mask.cols, "x",
                   mask.rows, " but the camera is ", camera.width, "x", camera.height);
  }
}

}  // namespace meshcap
