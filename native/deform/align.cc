#include "deform/align.h"

#include <Eigen/Dense>
#include <Eigen/SVD>
#include <unordered_map>

#include "camera/rasterize.h"
#include "mesh/geometry.h"
#include "mesh/radius_grid.h"
#include "util/error.h"

namespace meshcap {

AlignMode ParseAlignMode(const std::string& name) {
  if (name == "auto") return AlignMode::kAuto;
  if (name == "pca") return AlignMode::kPca;
  if (name == "none") return AlignMode::kNone;
  ThrowInvalid("align '", name, "': expected auto, pca or none");
}

const char* AlignModeName(AlignMode mode) {
  return mode == AlignMode::kAuto ? "auto" : mode == AlignMode::kPca ? "pca" : "none";
}

bool AlignOptions::Check(std::string* error) const {
  if (icp_iterations < 0) return *error = "icp_iterations must be >= 0", false;
  if (!(icp_max_distance > 0)) return *error = "icp_max_distance must be positive (metres)", false;
  if (max_points < 10) return *error = "max_points must be at least 10", false;
  return true;
}

Eigen::MatrixXd Alignment::Apply(const Eigen::MatrixXd& V) const {
  return (V * R.transpose()).rowwise() + t.transpose();
}

void PrincipalAxes(const Eigen::MatrixXd& points, const Eigen::VectorXd& weights,
                   Eigen::Vector3d* centroid, Eigen::Matrix3d* axes) {
  if (points.rows() < 3) ThrowInvalid("PrincipalAxes: need at least 3 points");
  const Eigen::VectorXd w =
      weights.size() ? weights : Eigen::VectorXd::Ones(points.rows()).eval();
  const double total = w.sum();
  if (!(total > 0)) ThrowInvalid("PrincipalAxes: weights must sum to a positive number");
  *centroid = (points.transpose() * w) / total;
  const Eigen::MatrixXd centred = points.rowwise() - centroid->transpose();
  const Eigen::Matrix3d covariance = centred.transpose() * w.asDiagonal() * centred / total;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
  // Eigen sorts eigenvalues ascending; we want the largest first.
  *axes = solver.eigenvectors().rowwise().reverse();
  if (axes->determinant() < 0) axes->col(2) *= -1;
}

namespace {

// Area-weighted triangle centroids: a scan's PCA should not depend on where it is densely meshed.
void SurfaceSamples(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, Eigen::MatrixXd* points,
                    Eigen::VectorXd* weights) {
  points->resize(F.rows(), 3);
  weights->resize(F.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    points->row(f) = (a + b + c) / 3.0;
    (*weights)[f] = 0.5 * (b - a).cross(c - a).norm();
  }
}

double MeanOverlap(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                   const std::vector<Camera>& cameras, const std::vector<cv::Mat>& silhouettes) {
  double sum = 0;
  for (size_t c = 0; c < cameras.size(); ++c)
    sum += SilhouetteOverlap(RasterizeSilhouette(cameras[c], V, F), silhouettes[c]);
  return cameras.empty() ? 0 : sum / cameras.size();
}

// Point-to-point ICP of (a subsample of) the scan to the hull points.
void RefineByIcp(const Eigen::MatrixXd& scan_V, const Eigen::MatrixXd& hull_points,
                 const AlignOptions& options, Alignment* alignment) {
  // Most scan points are within a few cm of the hull: cells of a third of the reach, searched
  // outwards, visit far fewer hull points per query (sample: ICP 2.7 -> 1.5 s).
  const RadiusGrid grid(hull_points, options.icp_max_distance, options.icp_max_distance / 3);
  const Eigen::Index step = std::max<Eigen::Index>(1, scan_V.rows() / options.max_points);
  std::vector<Eigen::Index> used;
  for (Eigen::Index i = 0; i < scan_V.rows(); i += step) used.push_back(i);

  for (int iteration = 0; iteration < options.icp_iterations; ++iteration) {
    std::vector<Eigen::Vector3d> from, to;
    double sum2 = 0;
    for (Eigen::Index i : used) {
      const Eigen::Vector3d p = alignment->R * scan_V.row(i).transpose() + alignment->t;
      double d2 = 0;
      const int nearest = grid.Nearest(p, &d2);
      if (nearest < 0) continue;
      from.push_back(p);
      to.push_back(hull_points.row(nearest).transpose());
      sum2 += d2;
    }
    if (from.size() < 10) break;
    alignment->icp_rms = std::sqrt(sum2 / from.size());
    Eigen::MatrixXd A(from.size(), 3), B(to.size(), 3);
    for (size_t j = 0; j < from.size(); ++j) A.row(j) = from[j], B.row(j) = to[j];
    Eigen::Matrix3d dR;
    Eigen::Vector3d dt;
    RigidMotion(A, B, &dR, &dt);
    alignment->R = dR * alignment->R;
    alignment->t = dR * alignment->t + dt;
    if ((dR - Eigen::Matrix3d::Identity()).norm() < 1e-7 && dt.norm() < 1e-7) break;
  }
}

}  // namespace

Alignment AlignScanToHull(const Eigen::MatrixXd& scan_V, const Eigen::MatrixXi& scan_F,
                          const Eigen::MatrixXd& hull_points, const std::vector<Camera>& cameras,
                          const std::vector<cv::Mat>& silhouettes, const AlignOptions& options) {
  std::string error;
  if (!options.Check(&error)) ThrowInvalid("align options: ", error);
  if (cameras.size() != silhouettes.size())
    ThrowInvalid("AlignScanToHull: ", cameras.size(), " cameras but ", silhouettes.size(),
                 " silhouettes");
  Alignment best;
  if (options.mode == AlignMode::kNone) {
    best.overlap = MeanOverlap(scan_V, scan_F, cameras, silhouettes);
    return best;
  }
  if (hull_points.rows() < 10) throw Error("alignment: the visual hull is empty");

  Eigen::MatrixXd samples;
  Eigen::VectorXd weights;
  SurfaceSamples(scan_V, scan_F, &samples, &weights);
  Eigen::Vector3d scan_centroid, hull_centroid;
  Eigen::Matrix3d scan_axes, hull_axes;
  PrincipalAxes(samples, weights, &scan_centroid, &scan_axes);
  PrincipalAxes(hull_points, Eigen::VectorXd(), &hull_centroid, &hull_axes);

  // Eigenvectors have no sign: four proper rotations map the scan's axes onto the hull's.
  best.overlap = -1;
  for (const Eigen::Vector3d& signs : {Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(-1, -1, 1),
                                      Eigen::Vector3d(-1, 1, -1), Eigen::Vector3d(1, -1, -1)}) {
    Alignment candidate;
    candidate.R = hull_axes * signs.asDiagonal() * scan_axes.transpose();
    candidate.t = hull_centroid - candidate.R * scan_centroid;
    if (options.mode == AlignMode::kAuto) RefineByIcp(scan_V, hull_points, options, &candidate);
    candidate.overlap = MeanOverlap(candidate.Apply(scan_V), scan_F, cameras, silhouettes);
    ++best.candidates;
    if (candidate.overlap > best.overlap) {
      const int tried = best.candidates;
      best = candidate;
      best.candidates = tried;
    }
  }
  return best;
}

}  // namespace meshcap
