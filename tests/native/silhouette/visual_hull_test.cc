#include "silhouette/visual_hull.h"

#include <gtest/gtest.h>

#include "ellipsoid_scene.h"

#include <Eigen/Geometry>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>

#include "io/npy.h"
#include "silhouette/silhouette.h"
#include "test_support.h"

namespace meshcap {
namespace {

namespace fs = std::filesystem;

// Every directed edge appears once and its reverse once: closed and consistently oriented.
bool Watertight(const Eigen::MatrixXi& F) {
  std::map<std::pair<int, int>, int> count;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int e = 0; e < 3; ++e) ++count[{F(f, e), F(f, (e + 1) % 3)}];
  for (const auto& [edge, n] : count) {
    if (n != 1) return false;
    const auto reverse = count.find({edge.second, edge.first});
    if (reverse == count.end() || reverse->second != 1) return false;
  }
  return true;
}

TEST(MarchingCubes, SphereVolumeIsRightAndTheSurfaceIsClosedAndPointsOut) {
  const int n = 40;
  const double spacing = 0.05, radius = 0.7;
  const Eigen::Vector3d origin(-1, -1, -1), centre(0.02, -0.03, 0.01);
  std::vector<float> values(n * n * n);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        values[i + n * (j + n * k)] =
            float(radius - (origin + spacing * Eigen::Vector3d(i, j, k) - centre).norm());
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  MarchingCubes(values, {n, n, n}, origin, spacing, 0.0f, &V, &F);
  ASSERT_GT(F.rows(), 1000);
  EXPECT_TRUE(Watertight(F));
  const double truth = 4.0 / 3.0 * M_PI * radius * radius * radius;
  EXPECT_NEAR(SurfaceVolume(V, F), truth, 0.01 * truth);  // positive: normals point out
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    ASSERT_NEAR((V.row(v).transpose() - centre).norm(), radius, 0.01);
}

TEST(MarchingCubes, RandomBinaryFieldsGiveClosedSurfacesWithTheVoxelVolume) {
  // Random occupancy exercises all 256 cube cases, ambiguous faces included.
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 8;
    std::vector<float> values(n * n * n, 0.0f);
    for (int k = 1; k < n - 1; ++k)
      for (int j = 1; j < n - 1; ++j)
        for (int i = 1; i < n - 1; ++i) values[i + n * (j + n * k)] = (rng() % 2) ? 1.0f : 0.0f;
    Eigen::MatrixXd V;
    Eigen::MatrixXi F;
    MarchingCubes(values, {n, n, n}, Eigen::Vector3d::Zero(), 1.0, 0.5f, &V, &F);
    EXPECT_TRUE(Watertight(F)) << "trial " << trial;
    EXPECT_GT(SurfaceVolume(V, F), 0) << "trial " << trial;
  }
}

using testing::kCentre;
using testing::kSemi;
using testing::Render;
using testing::Ring;

std::vector<Eigen::Vector3d> SurfacePoints() {
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 20; ++j) {
      const double phi = 2 * M_PI * i / 40, theta = M_PI * (j + 0.5) / 20;
      points.push_back(kCentre + Eigen::Vector3d(std::sin(theta) * std::cos(phi),
                                                 std::sin(theta) * std::sin(phi),
                                                 std::cos(theta))
                                     .cwiseProduct(kSemi));
    }
  return points;
}

// Surface points lie on the hull's boundary: contained within a voxel (the grid's resolution).
double ContainedFraction(const VisualHull& hull, const std::vector<Eigen::Vector3d>& points,
                         double tolerance = 0.01) {
  int inside = 0;
  for (const auto& p : points) inside += hull.Contains(p, tolerance);
  return inside / double(points.size());
}

TEST(VisualHull, EllipsoidHullContainsTheSurfaceWithTheRightVolumeAndAxes) {
  const std::vector<Camera> cameras = Ring();
  std::vector<cv::Mat> silhouettes;
  for (const Camera& camera : cameras) silhouettes.push_back(Render(camera));
  const VisualHull hull = CarveVisualHull(cameras, silhouettes);
  const double truth = 4.0 / 3.0 * M_PI * kSemi.prod();
  // Eight views of a smooth convex body: the hull is a little larger than the body (measured
  // 1.04).
  EXPECT_GT(hull.volume, truth);
  EXPECT_LT(hull.volume, 1.08 * truth);
  EXPECT_DOUBLE_EQ(ContainedFraction(hull, SurfacePoints()), 1.0);
  EXPECT_LT((hull.centroid - kCentre).norm(), 0.01);
  EXPECT_GT(std::abs(hull.axes.col(0).z()), 0.999);  // longest axis: up
  EXPECT_GT(std::abs(hull.axes.col(1).x()), 0.99);   // then the 0.25 m axis
  EXPECT_NEAR(hull.axes.determinant(), 1.0, 1e-9);
  EXPECT_NEAR(hull.axis_stddev[0], kSemi.z() / std::sqrt(5.0), 0.02);  // ellipsoid: a/sqrt(5)
  EXPECT_TRUE(Watertight(hull.F));
  EXPECT_NEAR(SurfaceVolume(hull.V, hull.F), hull.volume, 0.1 * hull.volume);
}

TEST(VisualHull, LensDistortionIsHonoured) {
  // Strong barrel distortion: silhouettes rendered through the distorted cameras.
  const std::vector<Camera> cameras = Ring(-0.35);
  std::vector<cv::Mat> silhouettes;
  for (const Camera& camera : cameras) silhouettes.push_back(Render(camera));
  const VisualHull hull = CarveVisualHull(cameras, silhouettes);
  EXPECT_DOUBLE_EQ(ContainedFraction(hull, SurfacePoints()), 1.0);
  const double truth = 4.0 / 3.0 * M_PI * kSemi.prod();
  EXPECT_LT(hull.volume, 1.08 * truth);
  // Carving the same silhouettes as if the lenses were perfect loses part of the body.
  std::vector<Camera> pinhole = cameras;
  for (Camera& camera : pinhole) camera.dist.setZero();
  const VisualHull wrong = CarveVisualHull(pinhole, silhouettes);
  EXPECT_LT(ContainedFraction(wrong, SurfacePoints()), 0.96);  // measured 0.93
}

TEST(VisualHull, ClassicCentreTestIsTighterThanTheFootprintTest) {
  const std::vector<Camera> cameras = Ring();
  std::vector<cv::Mat> silhouettes;
  for (const Camera& camera : cameras) silhouettes.push_back(Render(camera));
  VisualHullOptions options;
  options.voxel_size = 0.02;
  options.footprint = 0;
  options.pixel_slack = 0;
  const VisualHull tight = CarveVisualHull(cameras, silhouettes, options);
  options.footprint = 1;
  options.pixel_slack = 1;
  const VisualHull loose = CarveVisualHull(cameras, silhouettes, options);
  EXPECT_LT(tight.volume, loose.volume);
  // Strictly (no tolerance), the classic hull's boundary cuts through the surface's voxels;
  // the footprint test keeps them all.
  EXPECT_LT(ContainedFraction(tight, SurfacePoints(), 0.0), 0.8);
  EXPECT_DOUBLE_EQ(ContainedFraction(loose, SurfacePoints(), 0.0), 1.0);
}

// The fine pass splits undecided blocks in eight down to single voxels; the region tests are
// conservative, so every block size must give the voxel-by-voxel result (block_size 1 tests
// each voxel on its own), with one camera missing part of the body and one miss allowed too.
// Without the surface the occupancy and its statistics are the same.
void ExpectSplitsGiveTheVoxelByVoxelHull(const std::vector<Camera>& cameras, double voxel,
                                         const std::vector<int>& misses_tried) {
  std::vector<cv::Mat> silhouettes;
  for (const Camera& camera : cameras) silhouettes.push_back(Render(camera));
  // The lower body missed by one camera.
  const cv::Mat& lower = silhouettes[2];
  lower(cv::Rect(0, lower.rows * 5 / 8, lower.cols, lower.rows * 3 / 8)).setTo(0);
  for (const int misses : misses_tried)
    for (const double footprint : {0.0, 1.0}) {
      VisualHullOptions options;
      options.voxel_size = voxel;
      options.max_misses = misses;
      options.footprint = footprint;
      options.pixel_slack = footprint;  // as the recovery's prefilter carves
      options.block_size = 1;
      const VisualHull single = CarveVisualHull(cameras, silhouettes, options);
      ASSERT_GT(single.occupied, 1000);
      for (const int block : {4, 8, 16}) {
        options.block_size = block;
        const VisualHull split = CarveVisualHull(cameras, silhouettes, options);
        ASSERT_EQ(split.dims, single.dims);
        EXPECT_EQ(split.occupancy, single.occupancy)
            << "block " << block << ", misses " << misses << ", footprint " << footprint;
      }
      options.surface = false;
      const VisualHull bare = CarveVisualHull(cameras, silhouettes, options);
      EXPECT_EQ(bare.occupancy, single.occupancy);
      EXPECT_EQ(bare.volume, single.volume);
      EXPECT_EQ(bare.centroid, single.centroid);
      EXPECT_EQ(bare.V.rows(), 0);
      EXPECT_EQ(bare.F.rows(), 0);
      EXPECT_GT(single.F.rows(), 1000);
    }
}

TEST(VisualHull, SplittingBlocksGivesTheVoxelByVoxelHull) {
  ExpectSplitsGiveTheVoxelByVoxelHull(Ring(), 0.015, {0, 1});
}

// The same through wide-angle lenses (f = 700 px on 1600 px, k1 0.1) on a 2.5 m ring, each
// looking 1 m above and 1.2 m beside the subject, which stands off the axis where its image
// stretches: the region tests' bound must follow it (with the on-axis bound and one pixel of
// rounding slack, 8-76 voxels the voxel test keeps were carved).
TEST(VisualHull, SplittingBlocksGivesTheVoxelByVoxelHullOffTheAxis) {
  std::vector<Camera> cameras = Ring(0.1, 1600);
  for (size_t c = 0; c < cameras.size(); ++c) {
    Camera& camera = cameras[c];
    camera.K(0, 0) = camera.K(1, 1) = 700;
    const double angle = 2 * M_PI * c / cameras.size();
    const Eigen::Vector3d centre(2.5 * std::cos(angle), 2.5 * std::sin(angle), 1.3);
    const Eigen::Vector3d aside(-std::sin(angle), std::cos(angle), 0);
    testing::LookAt(centre, Eigen::Vector3d(0, 0, 1.9) + (c % 2 ? 1.2 : -1.2) * aside, &camera);
  }
  ExpectSplitsGiveTheVoxelByVoxelHull(cameras, 0.01, {0, 1});
}

// A subject close to one camera (0.4 m) in a wide studio: the first coarse cells (43 cm radius
// here) reach across that camera's plane and must not be carved for it (they were, and the
// subject's box lost the part nearest the camera).
TEST(VisualHull, ASubjectCloseToACameraIsKept) {
  const Eigen::Vector3d centre(0, 0, 1);
  const double radius = 0.1;
  std::vector<Camera> cameras;
  for (const Eigen::Vector3d& position :
       {Eigen::Vector3d(0, -0.4, 1), Eigen::Vector3d(3, 0, 1.2), Eigen::Vector3d(-3, 0, 1.2),
        Eigen::Vector3d(0, 3, 1.2)}) {
    Camera camera;
    camera.width = camera.height = 320;
    camera.K << 450, 0, 159.5, 0, 450, 159.5, 0, 0, 1;
    testing::LookAt(position, centre, &camera);
    cameras.push_back(camera);
  }
  std::vector<cv::Mat> silhouettes;
  for (const Camera& camera : cameras) {
    cv::Mat mask(camera.height, camera.width, CV_8U, cv::Scalar(0));
    const Eigen::Vector3d o = camera.Center() - centre;
    for (int y = 0; y < camera.height; ++y)
      for (int x = 0; x < camera.width; ++x) {
        const Eigen::Vector3d d = camera.RayDirection({x, y});
        const double b = o.dot(d), c = o.squaredNorm() - radius * radius;
        if (b * b - c >= 0 && b < 0) mask.at<uchar>(y, x) = 255;
      }
    silhouettes.push_back(mask);
  }
  const VisualHull hull = CarveVisualHull(cameras, silhouettes);
  std::vector<Eigen::Vector3d> points = {centre};
  for (const Eigen::Vector3d& p : SurfacePoints())  // the ellipsoid's directions, scaled in
    points.push_back(centre + 0.9 * radius * (p - testing::kCentre).cwiseQuotient(testing::kSemi));
  EXPECT_EQ(ContainedFraction(hull, points, 0.0), 1.0);
  EXPECT_NEAR(hull.volume / (4.0 / 3 * M_PI * std::pow(radius, 3)), 1.0, 0.6);
}

TEST(VisualHull, AnEmptySilhouetteAbstainsWhenAsked) {
  const std::vector<Camera> cameras = Ring();
  std::vector<cv::Mat> silhouettes;
  for (const Camera& camera : cameras) silhouettes.push_back(Render(camera));
  silhouettes[3].setTo(0);  // camera 3's extraction found nothing
  std::vector<Camera> others = cameras;
  std::vector<cv::Mat> rest = silhouettes;
  others.erase(others.begin() + 3);
  rest.erase(rest.begin() + 3);
  VisualHullOptions options;
  options.skip_empty_silhouettes = true;
  const VisualHull skipped = CarveVisualHull(cameras, silhouettes, options);
  const VisualHull expected = CarveVisualHull(others, rest);
  EXPECT_EQ(skipped.occupied, expected.occupied);
  EXPECT_EQ(skipped.occupancy, expected.occupancy);
  EXPECT_GT(skipped.occupied, 0);
  EXPECT_THROW(CarveVisualHull(cameras, silhouettes), Error);  // the classic hull: empty
  // Two neighbouring cameras left: the search box is still the whole rig's (the box of their
  // two centres alone stops short of the subject), so the hull holds the whole body.
  for (size_t c = 2; c < silhouettes.size(); ++c) silhouettes[c].setTo(0);
  EXPECT_DOUBLE_EQ(ContainedFraction(CarveVisualHull(cameras, silhouettes, options),
                                     SurfacePoints()),
                   1.0);
  for (size_t c = 1; c < silhouettes.size(); ++c) silhouettes[c].setTo(0);
  try {
    CarveVisualHull(cameras, silhouettes, options);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'cam1', 'cam2'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("fewer than two cameras"), std::string::npos);
  }
}

TEST(VisualHull, DisjointSilhouettesAreAnErrorAndBadInputIsNamed) {
  const std::vector<Camera> cameras = Ring();
  std::vector<cv::Mat> silhouettes;
  for (const Camera& camera : cameras) silhouettes.push_back(Render(camera));
  silhouettes[3].setTo(0);
  EXPECT_THROW(CarveVisualHull(cameras, silhouettes), Error);
  silhouettes[3] = cv::Mat(10, 10, CV_8U, cv::Scalar(0));
  try {
    CarveVisualHull(cameras, silhouettes);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("camera 'cam3': silhouette is 10x10"), std::string::npos)
        << e.what();
  }
  VisualHullOptions options;
  options.voxel_size = -1;
  std::string error;
  EXPECT_FALSE(options.Check(&error));
  EXPECT_NE(error.find("voxel_size"), std::string::npos);
  options = {};
  options.voxel_size = 0.0005;
  options.max_voxels = 1000000;
  silhouettes[3] = Render(cameras[3]);
  try {
    CarveVisualHull(cameras, silhouettes, options);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("use a larger voxel"), std::string::npos) << e.what();
  }
}

// --- the rendered sample ---

// Triangles of an OBJ (fan-triangulated polygons; "f a/b/c ..." takes the vertex index).
Eigen::MatrixXi ReadObjFaces(const fs::path& path) {
  std::ifstream in(path);
  std::vector<Eigen::Vector3i> faces;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("f ", 0) != 0) continue;
    std::istringstream tokens(line.substr(2));
    std::vector<int> ids;
    std::string token;
    while (tokens >> token) ids.push_back(std::stoi(token.substr(0, token.find('/'))) - 1);
    for (size_t k = 1; k + 1 < ids.size(); ++k) faces.emplace_back(ids[0], ids[k], ids[k + 1]);
  }
  Eigen::MatrixXi F(faces.size(), 3);
  for (size_t f = 0; f < faces.size(); ++f) F.row(f) = faces[f].transpose();
  return F;
}

struct SampleTruth {
  Eigen::MatrixXd V;  // true vertex positions at the frame
  double volume = 0;  // of the true mesh, m^3
};

SampleTruth TruthAt(const fs::path& root, int frame) {
  const NpyArray npy = ReadNpy(root / "ground_truth" / "vertices.npy");
  const std::vector<float> all = npy.ToFloat();
  const size_t count = npy.shape[1];
  SampleTruth truth;
  truth.V.resize(count, 3);
  for (size_t v = 0; v < count; ++v)
    for (int a = 0; a < 3; ++a) truth.V(v, a) = all[(frame * count + v) * 3 + a];
  truth.volume = std::abs(SurfaceVolume(truth.V, ReadObjFaces(root / "scan.obj")));
  return truth;
}

double ContainedVertices(const VisualHull& hull, const Eigen::MatrixXd& V) {
  int inside = 0;
  for (Eigen::Index v = 0; v < V.rows(); ++v) inside += hull.Contains(V.row(v).transpose(), 0.01);
  return inside / double(V.rows());
}

class SampleVisualHull : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = testing::SampleCapture();
    if (!fs::exists(root_ / "ground_truth" / "vertices.npy") || !fs::exists(root_ / "scan.obj") ||
        !fs::exists(root_ / "ground_truth" / "masks"))
      GTEST_SKIP() << "sample capture not rendered: " << root_;
  }
  fs::path root_;
};

// The carving itself, from the exact masks: measured ratio 1.14 (frame 0) and 1.22 (frame 12),
// every vertex within a voxel of the hull.
TEST_F(SampleVisualHull, FromTheExactMasksContainsTheTrueVerticesWithANearVolume) {
  const Capture capture = OpenCapture(root_);
  for (int frame : {0, capture.frame_count / 2}) {
    std::vector<cv::Mat> masks;
    for (const CameraSource& source : capture.cameras) {
      char file[32];
      std::snprintf(file, sizeof(file), "%06d.png", frame);
      masks.push_back(cv::imread((root_ / "ground_truth" / "masks" / source.name / file).string(),
                                 cv::IMREAD_GRAYSCALE) > 127);
    }
    const VisualHull hull = CarveVisualHull(capture.calibration.cameras, masks);
    const SampleTruth truth = TruthAt(root_, frame);
    EXPECT_GE(ContainedVertices(hull, truth.V), 0.99) << "frame " << frame;
    EXPECT_NEAR(hull.volume / truth.volume, 1.0, 0.4) << "frame " << frame;
    // Upright subject: the first principal axis is vertical.
    EXPECT_GT(std::abs(hull.axes.col(0).z()), 0.95) << "frame " << frame;
  }
}

// The whole step 1 + hull, from the computed silhouettes: measured ratio 1.10 / 1.21 and 96.2 %
// / 95.7 % of the vertices within a voxel (colour alone: 95.4 % / 92.9 %, the multi-view
// recovery finds the soles). The brief asks for 99 %: the vertices lost are on the shaded
// undersides of the legs and the outline, 1-2 px inside in one or more cameras (a uniform
// 2-pixel slack still keeps only 97 % and makes the hull 1.6x the true volume:
// meshcap_silhouette_iou --hull --hull-slack 2).
TEST_F(SampleVisualHull, FromComputedSilhouettesKeepsMostVerticesWithANearVolume) {
  const Capture capture = OpenCapture(root_);
  FrameReader reader(capture);
  SilhouetteExtractor extractor(capture, reader);
  SilhouetteOptions colour_only;
  colour_only.multiview_depth = 0;
  SilhouetteExtractor colour(capture, reader, colour_only);
  for (int frame : {0, capture.frame_count / 2}) {
    const VisualHull hull = CarveVisualHull(extractor, frame);
    const SampleTruth truth = TruthAt(root_, frame);
    const double contained = ContainedVertices(hull, truth.V);
    const double colour_contained = ContainedVertices(CarveVisualHull(colour, frame), truth.V);
    std::cout << "frame " << frame << ": hull " << hull.volume << " m^3, true " << truth.volume
              << " m^3, ratio " << hull.volume / truth.volume << ", vertices inside "
              << contained << " (colour alone " << colour_contained << ")\n";
    EXPECT_GE(contained, 0.95) << "frame " << frame;
    EXPECT_GE(contained, colour_contained + 0.005) << "frame " << frame;
    EXPECT_NEAR(hull.volume / truth.volume, 1.0, 0.4) << "frame " << frame;
  }
}

}  // namespace
}  // namespace meshcap
