// Shape from silhouette: voxel carving of one frame's silhouettes into an occupancy grid, its
// surface (marching cubes), volume, centroid and principal axes (paper section 5: the scan is
// aligned to this volume at the first frame).
//
// A voxel is kept when it projects into the silhouette of every camera. Lens distortion is
// honoured (Camera::Project). Carving is coarse-to-fine: a coarse pass over a search box (the
// cameras' surroundings, or the given bounds) finds the subject's box, which is then carved at
// the requested voxel size in blocks; a block that is entirely outside (or inside) a silhouette
// by the blocks' projected radius is decided without visiting its voxels. Memory is one byte
// per fine voxel of the subject's box, bounded by max_voxels.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "camera/camera.h"
#include "util/progress.h"

namespace meshcap {

class SilhouetteExtractor;

struct VisualHullOptions {
  // Edge of a voxel, metres. Default 0.01 (1 cm).
  double voxel_size = 0.01;
  // Search box, world metres. When has_bounds is false it is the box around the camera centres,
  // grown by half its largest extent on every side (cameras surround the subject).
  bool has_bounds = false;
  Eigen::Vector3d bounds_min = Eigen::Vector3d::Zero();
  Eigen::Vector3d bounds_max = Eigen::Vector3d::Zero();
  // Voxels along the longest side of the search box in the coarse pass. Default 96.
  int coarse_resolution = 96;
  // Side of the blocks of the fine pass, voxels. Default 8.
  int block_size = 8;
  // Footprint of a fine voxel in the silhouette test, as a fraction of the voxel's half
  // diagonal: 0 tests the voxel centre's pixel (the classic carving: the hull's boundary lies
  // within a voxel of the true one); 1 keeps every voxel whose bounding sphere touches the
  // silhouettes (strictly conservative, but about a voxel fatter all round). Default 0.
  double footprint = 0.0;
  // Slack added to every fine silhouette test, pixels (the region tests add 1.5 more to stay
  // conservative). Default 0.
  double pixel_slack = 0.0;
  // A voxel projecting outside a camera's image: true carves it (the subject is seen by every
  // camera); false lets that camera abstain. Default true.
  bool outside_image_carves = true;
  // Cameras that may see a voxel outside their silhouette before it is carved. 0 is the
  // classic visual hull; 1 survives a silhouette that misses part of the body in one view
  // (e.g. a shaded limb taken for the floor) at the cost of a larger hull. Default 0.
  int max_misses = 0;
  // With outside_image_carves false: voxels seen by fewer cameras are carved. Default 2.
  int min_views = 2;
  // Upper bound on the fine grid (bytes = voxels); a larger subject box throws
  // std::invalid_argument suggesting a larger voxel. Default 256 M.
  int64_t max_voxels = int64_t{256} << 20;
  // Box-filter passes (3x3x3) over the occupancy before marching cubes: 0 gives the blocky
  // voxel surface; 1 rounds it. Volume, centroid and axes always come from the voxels.
  // Default 1.
  int surface_smoothing = 1;
  // Whether to extract the surface (V, F) at all; the occupancy and its statistics are always
  // there. Default true.
  bool surface = true;
  // Cameras whose silhouette is empty are left out (an extraction that found nothing, which
  // the extractor reports per camera and frame, says nothing of the subject) instead of
  // carving everything; two must remain. Off for the classic hull; on for a capture's frames
  // (the extractor's overload, PipelineOptions::hull). Default false.
  bool skip_empty_silhouettes = false;

  bool Check(std::string* error) const;
};

struct VisualHull {
  // Grid: voxel (i, j, k) has its centre at origin + voxel_size * (i, j, k); index
  // i + dims.x() * (j + dims.y() * k). occupancy is 1 for kept voxels, 0 otherwise.
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double voxel_size = 0;
  Eigen::Vector3i dims = Eigen::Vector3i::Zero();
  std::vector<uint8_t> occupancy;

  // Surface: V #V by 3 world positions (metres), F #F by 3 vertex indices, counter-clockwise
  // seen from outside (normals point out). Closed (watertight) unless the subject touches the
  // grid's edge. Empty when options.surface is false.
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;

  int64_t occupied = 0;        // kept voxels
  double volume = 0;           // occupied * voxel_size^3, cubic metres
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  // mean of the kept voxels' centres
  // Principal axes: columns, unit, by decreasing variance, right-handed (det = +1).
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
  Eigen::Vector3d axis_stddev = Eigen::Vector3d::Zero();  // metres, along each axis

  bool Occupied(int i, int j, int k) const {
    return i >= 0 && j >= 0 && k >= 0 && i < dims.x() && j < dims.y() && k < dims.z() &&
           occupancy[i + static_cast<int64_t>(dims.x()) * (j + static_cast<int64_t>(dims.y()) * k)];
  }
  // Whether a kept voxel's cube (centre +- voxel_size / 2) is within `tolerance` metres of a
  // world point (per axis). tolerance 0: the point lies in a kept voxel. Surface points of the
  // true body sit on the hull's boundary, so testing them needs a tolerance of about a voxel
  // (the grid's resolution) or the silhouettes' pixel size, whichever is larger.
  bool Contains(const Eigen::Vector3d& point_in_world, double tolerance = 0) const;
};

// One silhouette per camera, each a CV_8U mask of its camera's size, else std::invalid_argument
// naming `what` and the camera. With allow_empty an empty Mat passes: that camera abstains (the
// contour and part fits); the hull needs every view.
void CheckSilhouettes(const std::string& what, const std::vector<Camera>& cameras,
                      const std::vector<cv::Mat>& silhouettes, bool allow_empty);

// Carves the silhouettes (CV_8U, non-zero = subject, one per camera, each of its camera's size).
// Throws std::invalid_argument for mismatched inputs or bad options, meshcap::Error when every
// voxel is carved (the silhouettes do not intersect). `progress` (optional) gets stage "hull".
VisualHull CarveVisualHull(const std::vector<Camera>& cameras,
                           const std::vector<cv::Mat>& silhouettes,
                           const VisualHullOptions& options = {},
                           const ProgressCallback& progress = nullptr);

// The same for one frame of a capture, silhouettes from the extractor.
VisualHull CarveVisualHull(SilhouetteExtractor& extractor, int frame,
                           const VisualHullOptions& options = {},
                           const ProgressCallback& progress = nullptr);

// Marching cubes of a scalar field at `iso`: values (dims.x * dims.y * dims.z, x fastest),
// sample (i, j, k) at origin + spacing * (i, j, k). Inside is value > iso. Output V/F as in
// VisualHull (outward normals). Ambiguous faces separate the inside corners, consistently
// between neighbouring cubes, so the surface is watertight.
void MarchingCubes(const std::vector<float>& values, const Eigen::Vector3i& dims,
                   const Eigen::Vector3d& origin, double spacing, float iso, Eigen::MatrixXd* V,
                   Eigen::MatrixXi* F);

// Volume enclosed by a closed, outward-oriented triangle mesh (divergence theorem), m^3.
double SurfaceVolume(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);

}  // namespace meshcap
