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

// Whether a subject pixel's centre lies within `reach` pixels of pixel (x, y): the distance
// map's test for a few thousand queries, where scanning the disc (nearest rows first) is
// cheaper than computing the map.
bool SubjectWithin(const cv::Mat& mask, int x, int y, double reach) {
  reach = std::min(reach, double(mask.rows + mask.cols));  // the bound may be infinite
  const int r = static_cast<int>(std::floor(reach));
  for (int step = 0; step <= 2 * r; ++step) {
    const int dy = step % 2 ? (step + 1) / 2 : -(step / 2);  // 0, 1, -1, 2, -2, ...
    const int row_y = y + dy;
    if (row_y < 0 || row_y >= mask.rows) continue;
    const int half = static_cast<int>(std::floor(std::sqrt(reach * reach - double(dy) * dy)));
    const int x0 = std::max(0, x - half), x1 = std::min(mask.cols - 1, x + half);
    const uchar* row = mask.ptr<uchar>(row_y);
    for (int px = x0; px <= x1; ++px)
      if (row[px]) return true;
  }
  return false;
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
    masks.push_back(mask);  // read only: the additions are applied after every test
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
  hull_options.surface = false;
  // Carved from silhouettes reduced to at most about 400 pixels by max pooling (a reduced
  // pixel is subject when any of its pixels is), with a pixel of slack: still a superset.
  hull_options.pixel_slack = 1;
  std::vector<Camera> reduced_cameras(seen.size());
  std::vector<cv::Mat> reduced_masks(seen.size());
  cv::parallel_for_(cv::Range(0, static_cast<int>(seen.size())), [&](const cv::Range& range) {
    for (int s = range.start; s < range.end; ++s) {
      const Camera& camera = *seen[s];
      const int factor = std::max(1, (std::max(camera.width, camera.height) + 399) / 400);
      if (factor == 1) {
        reduced_cameras[s] = camera;
        reduced_masks[s] = masks[s];
        continue;
      }
      const cv::Size size((camera.width + factor - 1) / factor,
                          (camera.height + factor - 1) / factor);
      std::vector<int> column(camera.width);
      for (int x = 0; x < camera.width; ++x) column[x] = x / factor;
      std::vector<uchar> rows(camera.width);
      cv::Mat mask(size, CV_8U);
      for (int y0 = 0; y0 < size.height; ++y0) {
        std::fill(rows.begin(), rows.end(), 0);
        for (int y = y0 * factor; y < std::min(camera.height, (y0 + 1) * factor); ++y) {
          const uchar* in = masks[s].ptr<uchar>(y);
          for (int x = 0; x < camera.width; ++x) rows[x] |= in[x];
        }
        uchar* out = mask.ptr<uchar>(y0);
        std::fill(out, out + size.width, 0);
        for (int x = 0; x < camera.width; ++x) out[column[x]] |= rows[x];
      }
      reduced_cameras[s] = camera.Scaled(1.0 / factor, size.width, size.height);
      reduced_masks[s] = mask;
    }
  });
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
  // silhouette, with slack): a voxel may hold a point of camera i's "others" hull only when
  // every other camera touches it.
  const double radius = voxel * std::sqrt(3.0) / 2;
  std::vector<std::vector<uint8_t>> touches(seen.size());
  cv::parallel_for_(cv::Range(0, static_cast<int>(seen.size())), [&](const cv::Range& range) {
    for (int s = range.start; s < range.end; ++s) {
      const Camera& camera = reduced_cameras[s];
      touches[s].assign(band_voxels.size(), 0);
      for (size_t v = 0; v < band_voxels.size(); ++v) {
        Eigen::Vector2d pixel;
        const Eigen::Vector3d in_camera = camera.PointInCamera(band_voxels[v]);
        const double z = in_camera.z();
        if (z <= radius) {  // reaches the camera's plane: undecided unless wholly behind
          touches[s][v] = z > -radius;
          continue;
        }
        if (!camera.Project(band_voxels[v], &pixel)) continue;
        // As the hull's test: a centre off the image is clamped onto it, and the search
        // reaches the clamp's length further.
        const Camera::ClampedPixel at = camera.ClampToImage(pixel);
        touches[s][v] = SubjectWithin(reduced_masks[s], at.x, at.y,
                                      camera.SphereImageRadius(in_camera, radius) + 1.5 +
                                          at.off_image);
      }
    }
  });

  const double step = 0.4 * voxel;
  const int needed = static_cast<int>(std::ceil(options.multiview_depth / step - 1e-9));
  std::vector<std::vector<cv::Point>> recovered(seen.size());
  cv::parallel_for_(cv::Range(0, static_cast<int>(seen.size())), [&](const cv::Range& range) {
    for (int s = range.start; s < range.end; ++s) {
      const size_t c = index[s];
      if (!editable[c]) continue;
      const Camera& camera = *seen[s];
      // This camera's prefilter: the band voxels every other camera touches. Candidate pixels
      // are those they project to (bounding discs): no other ray meets one. Each candidate
      // keeps the depth range of the voxels over it, so its ray is stepped only there (all of
      // it when a voxel reaches this camera's plane and has no disc).
      struct Disc {
        int x, y, r;
        float z0, z1;
      };
      std::vector<uint8_t> occupied(hull.occupancy.size(), 0);
      std::vector<Disc> discs;
      cv::Rect roi;
      bool whole_rays = false;
      const int diagonal = camera.width + camera.height;
      for (size_t v = 0; v < band_voxels.size(); ++v) {
        bool all = true;
        for (size_t j = 0; j < seen.size() && all; ++j)
          all = j == static_cast<size_t>(s) || touches[j][v];
        if (!all) continue;
        occupied[band_index[v]] = 1;
        Eigen::Vector2d pixel;
        const Eigen::Vector3d in_camera = camera.PointInCamera(band_voxels[v]);
        if (in_camera.z() <= radius || !camera.Project(band_voxels[v], &pixel)) {
          whole_rays |= in_camera.z() > -radius;  // not wholly behind the camera
          continue;
        }
        const double reach = std::min<double>(
            diagonal, std::ceil(camera.SphereImageRadius(in_camera, radius)) + 1);
        const Disc disc{static_cast<int>(std::lround(pixel.x())),
                        static_cast<int>(std::lround(pixel.y())), static_cast<int>(reach),
                        std::nextafter(static_cast<float>(in_camera.z() - radius), -1e30f),
                        std::nextafter(static_cast<float>(in_camera.z() + radius), 1e30f)};
        roi |= cv::Rect(disc.x - disc.r, disc.y - disc.r, 2 * disc.r + 1, 2 * disc.r + 1);
        discs.push_back(disc);
      }
      roi &= cv::Rect(0, 0, camera.width, camera.height);
      if (roi.empty()) continue;
      cv::Mat near(roi.size(), CV_32F, cv::Scalar(1e30f));
      cv::Mat far(roi.size(), CV_32F, cv::Scalar(-1e30f));
      for (const Disc& d : discs) {
        const int y0 = std::max(roi.y, d.y - d.r), y1 = std::min(roi.br().y - 1, d.y + d.r);
        for (int y = y0; y <= y1; ++y) {
          const double dy = y - d.y;
          const int half = static_cast<int>(std::sqrt(double(d.r) * d.r + d.r - dy * dy));
          const int x0 = std::max(roi.x, d.x - half), x1 = std::min(roi.br().x - 1, d.x + half);
          float* near_row = near.ptr<float>(y - roi.y) - roi.x;
          float* far_row = far.ptr<float>(y - roi.y) - roi.x;
          for (int x = x0; x <= x1; ++x) {
            near_row[x] = std::min(near_row[x], d.z0);
            far_row[x] = std::max(far_row[x], d.z1);
          }
        }
      }
      const cv::Mat candidates = (near < far) & ~masks[s](roi);
      std::vector<cv::Point> pixels;
      cv::findNonZero(candidates, pixels);
      const Eigen::Vector3d centre = camera.Center();
      std::vector<cv::Point>& out = recovered[s];
      std::vector<double> along;
      for (const cv::Point& p : pixels) {
        const cv::Point q = p + roi.tl();
        const Eigen::Vector3d direction = camera.RayDirection({q.x, q.y});
        double s0, s1;
        if (!RayBox(centre, direction, box_lo, box_hi, &s0, &s1)) continue;
        // Steps at s0 + (n + 1/2) step, those within the voxels' depth range and one more each
        // side (camera depth is distance times the ray's z).
        const double ray_z = camera.R.row(2).dot(direction);
        if (ray_z <= 0) continue;
        const double d_near = whole_rays ? s0 : near.at<float>(p.y, p.x) / ray_z - step;
        const double d_far = whole_rays ? s1 : far.at<float>(p.y, p.x) / ray_z + step;
        // The steps in prefiltered voxels first (a lookup each): a ray with too few of them,
        // or whose untested ones can no longer make up the depth, is decided without
        // projecting the rest.
        along.clear();
        for (int64_t n = std::max<int64_t>(0, std::ceil((d_near - s0) / step - 0.5));; ++n) {
          const double d = s0 + (n + 0.5) * step;
          if (d >= s1 || d > d_far) break;
          const Eigen::Vector3d g = (centre + d * direction - hull.origin) / voxel;
          // Inside the band's box, so g >= -0.5 on every axis: truncation rounds.
          const int i = static_cast<int>(g.x() + 0.5), j = static_cast<int>(g.y() + 0.5),
                    k = static_cast<int>(g.z() + 0.5);
          if (i < hull.dims.x() && j < hull.dims.y() && k < hull.dims.z() &&
              occupied[i + int64_t{hull.dims.x()} * (j + int64_t{hull.dims.y()} * k)])
            along.push_back(d);
        }
        int inside = 0;
        size_t first = 0;
        for (size_t t = 0; t < along.size() && inside < needed; ++t) {
          if (inside + static_cast<int>(along.size() - t) < needed) break;
          if (InsideOthers(seen, masks, s, centre + along[t] * direction, &first)) ++inside;
        }
        if (inside >= needed) out.push_back(q);
      }
    }
  });
  for (size_t s = 0; s < seen.size(); ++s) {
    cv::Mat& out = (*silhouettes)[index[s]];
    for (const cv::Point& q : recovered[s]) out.at<uchar>(q) = 255;
    added[index[s]] = static_cast<int>(recovered[s].size());
  }
  return added;
}

}  // namespace meshcap
