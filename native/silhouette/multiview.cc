#include "silhouette/multiview.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "silhouette/visual_hull.h"
#include "util/error.h"

namespace meshcap {

namespace {

// Whether every camera but `skip` sees the point inside its silhouette. *first is the camera
// to test first, updated to the one that said no: along a ray the same camera tends to (most
// tests fail), which makes a test about one projection.
bool InsideOthers(const std::vector<const Camera*>& cameras, const std::vector<cv::Mat>& masks,
                  size_t skip, const Eigen::Vector3d& point, size_t* first) {
  const size_t n = cameras.size();
  for (size_t t = 0; t < n; ++t) {
    const size_t j = (*first + t) % n;
    if (j == skip) continue;
    Eigen::Vector2d pixel;
    if (!cameras[j]->Project(point, &pixel) || !cameras[j]->InImage(pixel) ||
        !masks[j].at<uchar>(static_cast<int>(std::lround(pixel.y())),
                            static_cast<int>(std::lround(pixel.x())))) {
      *first = j;
      return false;
    }
  }
  return true;
}

// Entry and exit distances of the ray origin + s * direction through an axis-aligned box;
// false when it misses.
bool RayBox(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
            const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double* s0, double* s1) {
  double enter = 0, leave = 1e300;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(direction[a]) < 1e-12) {
      if (origin[a] < lo[a] || origin[a] > hi[a]) return false;
      continue;
    }
    double t0 = (lo[a] - origin[a]) / direction[a], t1 = (hi[a] - origin[a]) / direction[a];
    if (t0 > t1) std::swap(t0, t1);
    enter = std::max(enter, t0);
    leave = std::min(leave, t1);
  }
  *s0 = enter;
  *s1 = leave;
  return enter < leave;
}

}  // namespace

std::vector<int> RecoverFromOtherViews(const std::vector<Camera>& cameras,
                                       const std::vector<bool>& editable,
                                       const SilhouetteOptions& options,
                                       std::vector<cv::Mat>* silhouettes) {
  const size_t n = cameras.size();
  if (silhouettes->size() != n || editable.size() != n)
    ThrowInvalid("multi-view recovery: ", n, " cameras, ", silhouettes->size(), " silhouettes, ",
                 editable.size(), " editable flags");
  for (size_t c = 0; c < n; ++c) {
    const cv::Mat& mask = (*silhouettes)[c];
    if (!mask.empty() && (mask.type() != CV_8U || mask.cols != cameras[c].width ||
                          mask.rows != cameras[c].height))
      ThrowInvalid("multi-view recovery: camera '", cameras[c].name, "': the silhouette is ",
                   mask.cols, "x", mask.rows, " of type ", mask.type(), ", expected ",
                   cameras[c].width, "x", cameras[c].height, " CV_8U");
  }
  std::vector<int> added(n, 0);
  if (options.multiview_depth <= 0) return added;

  // The cameras that see the subject, with their silhouettes as they came from colour.
  std::vector<const Camera*> seen;
  std::vector<cv::Mat> masks;
  std::vector<size_t> index;
  for (size_t c = 0; c < n; ++c) {
    const cv::Mat& mask = (*silhouettes)[c];
    if (mask.empty() || cv::countNonZero(mask) == 0) continue;
    seen.push_back(&cameras[c]);
    masks.push_back(mask.clone());
    index.push_back(c);
  }
  if (seen.size() < 3) return added;

  // Every hull "of the others" lies in the hull that tolerates one miss: its voxels tell where
  // a ray needs the exact test, and its height where the floor is. The voxels keep whatever
  // their bounding sphere touches, so the exact tests alone decide and 2 cm voxels do.
  VisualHullOptions hull_options;
  hull_options.voxel_size = 0.02;
  hull_options.footprint = 1;
  hull_options.max_misses = 1;
  hull_options.surface_smoothing = 0;
  // Carved from silhouettes reduced to at most about 400 pixels by max pooling (a reduced
  // pixel is subject when any of its pixels is), with a pixel of slack: still a superset.
  hull_options.pixel_slack = 1;
  std::vector<Camera> reduced_cameras;
  std::vector<cv::Mat> reduced_masks;
  for (size_t s = 0; s < seen.size(); ++s) {
    Camera camera = *seen[s];
    const int factor = std::max(1, (std::max(camera.width, camera.height) + 399) / 400);
    cv::Mat mask = masks[s];
    if (factor > 1) {
      const cv::Size size((camera.width + factor - 1) / factor,
                          (camera.height + factor - 1) / factor);
      mask = cv::Mat::zeros(size, CV_8U);
      for (int y = 0; y < camera.height; ++y) {
        const uchar* row = masks[s].ptr<uchar>(y);
        uchar* out = mask.ptr<uchar>(y / factor);
        for (int x = 0; x < camera.width; ++x)
          if (row[x]) out[x / factor] = 255;
      }
      camera = camera.Scaled(1.0 / factor, size.width, size.height);
    }
    reduced_cameras.push_back(camera);
    reduced_masks.push_back(mask);
  }
  VisualHull hull;
  try {
    hull = CarveVisualHull(reduced_cameras, reduced_masks, hull_options);
  } catch (const Error&) {
    return added;  // the silhouettes do not intersect: nothing to recover from
  }
  const double voxel = hull.voxel_size;
  Eigen::Vector3i lo_index = hull.dims, hi_index = Eigen::Vector3i::Constant(-1);
  for (int k = 0; k < hull.dims.z(); ++k)
    for (int j = 0; j < hull.dims.y(); ++j)
      for (int i = 0; i < hull.dims.x(); ++i)
        if (hull.Occupied(i, j, k)) {
          lo_index = lo_index.cwiseMin(Eigen::Vector3i(i, j, k));
          hi_index = hi_index.cwiseMax(Eigen::Vector3i(i, j, k));
        }
  const double floor_z = hull.origin.z() + voxel * (lo_index.z() - 0.5);
  const double top_z = hull.origin.z() + voxel * (hi_index.z() + 0.5);
  const double band_top = floor_z + options.multiview_band * (top_z - floor_z);
  // The kept voxels below band_top, and their box.
  std::vector<Eigen::Vector3d> band_voxels;
  std::vector<int64_t> band_index;
  Eigen::Vector3d box_lo = Eigen::Vector3d::Constant(1e300), box_hi = -box_lo;
  const int band_k = static_cast<int>(std::floor((band_top - hull.origin.z()) / voxel + 0.5));
  for (int k = lo_index.z(); k <= std::min(band_k, hi_index.z()); ++k)
    for (int j = lo_index.y(); j <= hi_index.y(); ++j)
      for (int i = lo_index.x(); i <= hi_index.x(); ++i)
        if (hull.Occupied(i, j, k)) {
          band_voxels.push_back(hull.origin + voxel * Eigen::Vector3d(i, j, k));
          band_index.push_back(i + int64_t{hull.dims.x()} * (j + int64_t{hull.dims.y()} * k));
          box_lo = box_lo.cwiseMin(band_voxels.back());
          box_hi = box_hi.cwiseMax(band_voxels.back());
        }
  if (band_voxels.empty()) return added;
  box_lo.array() -= 0.5 * voxel;
  box_hi.array() += 0.5 * voxel;
  box_hi.z() = std::min(box_hi.z(), band_top);

  // Which band voxels each camera's silhouette touches (bounding sphere against the reduced
  // silhouette's distance map, with slack): a voxel may hold a point of camera i's "others"
  // hull only when every other camera touches it.
  const double radius = voxel * std::sqrt(3.0) / 2;
  std::vector<std::vector<uint8_t>> touches(seen.size());
  cv::parallel_for_(cv::Range(0, static_cast<int>(seen.size())), [&](const cv::Range& range) {
    for (int s = range.start; s < range.end; ++s) {
      const Camera& camera = reduced_cameras[s];
      cv::Mat to_subject;
      cv::distanceTransform(~reduced_masks[s], to_subject, cv::DIST_L2, cv::DIST_MASK_PRECISE);
      touches[s].assign(band_voxels.size(), 0);
      for (size_t v = 0; v < band_voxels.size(); ++v) {
        Eigen::Vector2d pixel;
        const double z = camera.PointInCamera(band_voxels[v]).z();
        if (z <= radius) {  // reaches the camera's plane: undecided unless wholly behind
          touches[s][v] = z > -radius;
          continue;
        }
        if (!camera.Project(band_voxels[v], &pixel)) continue;
        // As the hull's test: a centre off the image is clamped onto it, and the distance to
        // the subject from there is a lower bound once the clamp's length is taken off.
        const double cx = std::clamp(pixel.x(), 0.0, camera.width - 1.0);
        const double cy = std::clamp(pixel.y(), 0.0, camera.height - 1.0);
        const double off_image = std::hypot(pixel.x() - cx, pixel.y() - cy);
        touches[s][v] = to_subject.at<float>(static_cast<int>(std::lround(cy)),
                                             static_cast<int>(std::lround(cx))) -
                            off_image <=
                        camera.SphereImageRadius(z, radius) + 1.5;
      }
    }
  });

  const double step = 0.4 * voxel;
  cv::parallel_for_(cv::Range(0, static_cast<int>(seen.size())), [&](const cv::Range& range) {
    for (int s = range.start; s < range.end; ++s) {
      const size_t c = index[s];
      if (!editable[c]) continue;
      const Camera& camera = *seen[s];
      // This camera's prefilter: the band voxels every other camera touches. Candidate pixels
      // are those they project to (bounding circles): no other ray meets one.
      std::vector<uint8_t> occupied(hull.occupancy.size(), 0);
      cv::Mat candidates(camera.height, camera.width, CV_8U, cv::Scalar(0));
      for (size_t v = 0; v < band_voxels.size(); ++v) {
        bool all = true;
        for (size_t j = 0; j < seen.size() && all; ++j)
          all = j == static_cast<size_t>(s) || touches[j][v];
        if (!all) continue;
        occupied[band_index[v]] = 1;
        Eigen::Vector2d pixel;
        const double z = camera.PointInCamera(band_voxels[v]).z();
        if (z <= radius || !camera.Project(band_voxels[v], &pixel)) continue;
        const int r = static_cast<int>(std::ceil(camera.SphereImageRadius(z, radius))) + 1;
        cv::circle(candidates, cv::Point(static_cast<int>(std::lround(pixel.x())),
                                         static_cast<int>(std::lround(pixel.y()))),
                   r, cv::Scalar(255), cv::FILLED);
      }
      candidates &= ~masks[s];
      std::vector<cv::Point> pixels;
      cv::findNonZero(candidates, pixels);
      const Eigen::Vector3d centre = camera.Center();
      cv::Mat& out = (*silhouettes)[c];
      for (const cv::Point& q : pixels) {
        const Eigen::Vector3d direction = camera.RayDirection({q.x, q.y});
        double s0, s1;
        if (!RayBox(centre, direction, box_lo, box_hi, &s0, &s1)) continue;
        double inside = 0;
        size_t first = 0;
        for (double d = s0 + 0.5 * step; d < s1 && inside < options.multiview_depth; d += step) {
          const Eigen::Vector3d p = centre + d * direction;
          // Inside the band's box, so g >= -0.5 on every axis: truncation rounds.
          const Eigen::Vector3d g = (p - hull.origin) / voxel;
          const int i = static_cast<int>(g.x() + 0.5), j = static_cast<int>(g.y() + 0.5),
                    k = static_cast<int>(g.z() + 0.5);
          if (i < hull.dims.x() && j < hull.dims.y() && k < hull.dims.z() &&
              occupied[i + int64_t{hull.dims.x()} * (j + int64_t{hull.dims.y()} * k)] &&
              InsideOthers(seen, masks, s, p, &first))
            inside += step;
        }
        if (inside >= options.multiview_depth) {
          out.at<uchar>(q.y, q.x) = 255;
          ++added[c];
        }
      }
    }
  });
  return added;
}

}  // namespace meshcap
