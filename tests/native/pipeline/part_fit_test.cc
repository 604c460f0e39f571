// The rigid fit of parts without constraints: a loose limb turned in the silhouettes is turned
// back into them, followed through a swing frame by frame; a scan in one piece is untouched.
#include "pipeline/part_fit.h"

#include <gtest/gtest.h>

#include <cmath>

#include <Eigen/Geometry>

#include "camera/rasterize.h"
#include "mesh/primitives.h"
#include "test_cameras.h"

namespace meshcap {
namespace {

using testing::Render;
using testing::RingOfNine;

// A body (cylinder, r 0.15 m, z 0..0.6) and, 3 cm below it and off its axis, a loose leg
// (cylinder, r 0.06 m, 0.5 m long) that no constraint holds.
struct TwoParts {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  int body_vertices = 0;
  Eigen::Vector3d hip{0.07, 0, -0.03};  // the top centre of the leg
  TwoParts() {
    const TriangleMesh body = MakeCylinder(0.15, 0.6, 24, 4);
    TriangleMesh leg = MakeCylinder(0.06, 0.5, 16, 5);
    leg.V.rowwise() += Eigen::RowVector3d(hip.x(), hip.y(), hip.z() - 0.5);
    body_vertices = static_cast<int>(body.V.rows());
    V.resize(body.V.rows() + leg.V.rows(), 3);
    V << body.V, leg.V;
    F.resize(body.F.rows() + leg.F.rows(), 3);
    F << body.F, leg.F.array() + body_vertices;
  }
  // The leg turned by `angle` about the x axis through the hip.
  Eigen::MatrixXd Swung(double angle) const {
    const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitX()).toRotationMatrix();
    Eigen::MatrixXd out = V;
    for (Eigen::Index i = body_vertices; i < V.rows(); ++i)
      out.row(i) = (R * (V.row(i).transpose() - hip) + hip).transpose();
    return out;
  }
  // The leg's axis direction in V_t (from its top centre to its bottom centre).
  double LegAngle(const Eigen::MatrixXd& V_t) const {
    const Eigen::Vector3d down(0, 0, -1);
    Eigen::Vector3d top = Eigen::Vector3d::Zero(), bottom = Eigen::Vector3d::Zero();
    int tops = 0, bottoms = 0;
    for (Eigen::Index i = body_vertices; i < V.rows(); ++i) {
      if (V(i, 2) > hip.z() - 1e-9) top += V_t.row(i).transpose(), ++tops;
      if (V(i, 2) < hip.z() - 0.5 + 1e-9) bottom += V_t.row(i).transpose(), ++bottoms;
    }
    const Eigen::Vector3d axis = (bottom / bottoms - top / tops).normalized();
    return std::atan2(axis.cross(down).dot(Eigen::Vector3d::UnitX()), axis.dot(down)) * -1;
  }
  double LegError(const Eigen::MatrixXd& V_t, const Eigen::MatrixXd& truth) const {
    const Eigen::Index n = V.rows() - body_vertices;
    return (V_t.bottomRows(n) - truth.bottomRows(n)).rowwise().norm().mean();
  }
};

double Degrees(double radians) { return radians * 180 / M_PI; }

// The solve left the leg hanging straight while the silhouettes show it turned by 20 degrees
// (its foot 17 cm forward): the fit turns it to within 3 degrees (the pull towards the start
// pose keeps it about 2 short), its vertices within 1 cm (a pixel is 6 mm here), and the
// constrained body is not touched.
TEST(PartFit, TurnsALooseLegIntoItsSilhouettes) {
  const TwoParts mesh;
  const std::vector<Camera> cameras = RingOfNine();
  const double truth = 20 * M_PI / 180;
  const Eigen::MatrixXd seen = mesh.Swung(truth);
  PartFitter fitter(mesh.V, mesh.F, {0}, PartFitOptions{});
  ASSERT_EQ(fitter.loose_parts(), 1);
  const Eigen::MatrixXd fitted = fitter.Fit(mesh.V, cameras, Render(cameras, seen, mesh.F));
  EXPECT_NEAR(Degrees(mesh.LegAngle(mesh.V)), 0, 1e-9);
  EXPECT_NEAR(Degrees(mesh.LegAngle(fitted)), 20, 3);
  EXPECT_GT(mesh.LegError(mesh.V, seen), 0.08);
  EXPECT_LT(mesh.LegError(fitted, seen), 0.01);
  EXPECT_TRUE(fitted.topRows(mesh.body_vertices) == mesh.V.topRows(mesh.body_vertices));
  EXPECT_LT(fitter.last_evaluations(), PartFitOptions{}.max_evaluations + 10);
}

// A swing to 50 degrees in five frames, each solve still leaving the leg straight down: every
// frame starts from the last one's fit (a single fit from straight would not reach 50), and
// each ends within 3 degrees of the truth.
TEST(PartFit, FollowsASwingFrameByFrame) {
  const TwoParts mesh;
  const std::vector<Camera> cameras = RingOfNine();
  PartFitter fitter(mesh.V, mesh.F, {0}, PartFitOptions{});
  for (int degrees : {10, 20, 30, 40, 50}) {
    const Eigen::MatrixXd seen = mesh.Swung(degrees * M_PI / 180);
    const Eigen::MatrixXd fitted = fitter.Fit(mesh.V, cameras, Render(cameras, seen, mesh.F));
    EXPECT_NEAR(Degrees(mesh.LegAngle(fitted)), degrees, 3) << "frame at " << degrees;
    EXPECT_LT(mesh.LegError(fitted, seen), 0.015) << "frame at " << degrees;
  }
}

// Blender's Re-solve fits one frame alone: Continue(the previous frame's output, as the bake
// stored it in float32) puts the fitter where the sequence had it, so the frame at 50 degrees is
// fitted as in the sequence (to 0.1 mm), where a fresh fitter, starting from the solve's straight
// leg, stops 7 degrees short.
TEST(PartFit, ContinuedFromAStoredFrameFitsAsTheSequenceDid) {
  const TwoParts mesh;
  const std::vector<Camera> cameras = RingOfNine();
  PartFitter sequence(mesh.V, mesh.F, {0}, PartFitOptions{});
  Eigen::MatrixXd stored, in_sequence;
  for (int degrees : {10, 20, 30, 40, 50}) {
    if (degrees == 50) stored = in_sequence.cast<float>().cast<double>();
    in_sequence = sequence.Fit(mesh.V, cameras,
                               Render(cameras, mesh.Swung(degrees * M_PI / 180), mesh.F));
  }
  const std::vector<cv::Mat> seen = Render(cameras, mesh.Swung(50 * M_PI / 180), mesh.F);
  PartFitter alone(mesh.V, mesh.F, {0}, PartFitOptions{});
  alone.Continue(stored);
  const Eigen::MatrixXd continued = alone.Fit(mesh.V, cameras, seen);
  EXPECT_LT((continued - in_sequence).rowwise().norm().maxCoeff(), 1e-4);
  EXPECT_NEAR(Degrees(mesh.LegAngle(continued)), 50, 3);

  PartFitter fresh(mesh.V, mesh.F, {0}, PartFitOptions{});
  EXPECT_LT(Degrees(mesh.LegAngle(fresh.Fit(mesh.V, cameras, seen))), 46);
  // Forgotten: a first frame again.
  alone.Continue(Eigen::MatrixXd());
  EXPECT_LT(Degrees(mesh.LegAngle(alone.Fit(mesh.V, cameras, seen))), 46);
  EXPECT_THROW(alone.Continue(mesh.V.topRows(10)), std::invalid_argument);
}

// Cameras that saw nothing (an all-zero mask, or none at all) abstain, as they do in the hull
// and the contour fit: the turn is found by the others as well as by all nine (the review saw
// the leg 4-6 mm off with an empty camera repelling it everywhere).
TEST(PartFit, ACameraWithoutASilhouetteAbstains) {
  const TwoParts mesh;
  const std::vector<Camera> cameras = RingOfNine();
  const Eigen::MatrixXd seen = mesh.Swung(20 * M_PI / 180);
  std::vector<cv::Mat> masks = Render(cameras, seen, mesh.F);
  masks[2].setTo(0);
  masks[5] = cv::Mat();
  PartFitter fitter(mesh.V, mesh.F, {0}, PartFitOptions{});
  const Eigen::MatrixXd fitted = fitter.Fit(mesh.V, cameras, masks);
  EXPECT_NEAR(Degrees(mesh.LegAngle(fitted)), 20, 3);
  EXPECT_LT(mesh.LegError(fitted, seen), 0.01);
}

// A raw scan's debris: beyond max_parts, the largest parts are the ones fitted (the leg, not a
// 4-face speck beside it), and the speck stays where the solve put it.
TEST(PartFit, BeyondMaxPartsTheLargestAreFitted) {
  const TwoParts two;
  Eigen::MatrixXd V(two.V.rows() + 4, 3);
  V << two.V, Eigen::MatrixXd(Eigen::Matrix<double, 4, 3>{
                  {0.4, 0, 0.3}, {0.41, 0, 0.3}, {0.4, 0.01, 0.3}, {0.4, 0, 0.31}});
  const int n = static_cast<int>(two.V.rows());
  Eigen::MatrixXi F(two.F.rows() + 4, 3);
  F << two.F, Eigen::MatrixXi(Eigen::Matrix<int, 4, 3>{
                  {n, n + 2, n + 1}, {n, n + 1, n + 3}, {n, n + 3, n + 2}, {n + 1, n + 2, n + 3}});
  EXPECT_EQ(PartFitter(V, F, {0}, PartFitOptions{}).loose_parts(), 2);
  PartFitOptions one;
  one.max_parts = 1;
  PartFitter fitter(V, F, {0}, one);
  ASSERT_EQ(fitter.loose_parts(), 1);
  const std::vector<Camera> cameras = RingOfNine();
  Eigen::MatrixXd seen = V;
  seen.topRows(n) = two.Swung(20 * M_PI / 180);
  const Eigen::MatrixXd fitted = fitter.Fit(V, cameras, Render(cameras, seen, F));
  EXPECT_NEAR(Degrees(two.LegAngle(fitted.topRows(n))), 20, 3);
  EXPECT_TRUE(fitted.bottomRows(4) == V.bottomRows(4));
}

// A chain: a foot (a small cylinder 2 cm below the leg, holding no constraint either) hangs
// from the leg, not from the body, so the leg's swing carries it and it lands in its own
// silhouette too.
TEST(PartFit, AFootHangsFromItsLegAndFollowsItsSwing) {
  const TwoParts two;
  TriangleMesh foot = MakeCylinder(0.05, 0.1, 12, 2);
  const Eigen::RowVector3d foot_top(two.hip.x(), two.hip.y(), two.hip.z() - 0.52);
  foot.V.rowwise() += foot_top - Eigen::RowVector3d(0, 0, 0.1);
  const int n = static_cast<int>(two.V.rows());
  Eigen::MatrixXd V(n + foot.V.rows(), 3);
  V << two.V, foot.V;
  Eigen::MatrixXi F(two.F.rows() + foot.F.rows(), 3);
  F << two.F, foot.F.array() + n;
  PartFitter fitter(V, F, {0}, PartFitOptions{});
  ASSERT_EQ(fitter.loose_parts(), 2);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(20 * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix();
  Eigen::MatrixXd seen = V;
  for (Eigen::Index i = two.body_vertices; i < V.rows(); ++i)
    seen.row(i) = (R * (V.row(i).transpose() - two.hip) + two.hip).transpose();
  const std::vector<Camera> cameras = RingOfNine();
  const Eigen::MatrixXd fitted = fitter.Fit(V, cameras, Render(cameras, seen, F));
  const auto foot_error = [&](const Eigen::MatrixXd& X) {
    return (X.bottomRows(foot.V.rows()) - seen.bottomRows(foot.V.rows())).rowwise().norm().mean();
  };
  EXPECT_GT(foot_error(V), 0.15);  // the swing moves it 19 cm
  EXPECT_LT(foot_error(fitted), 0.01);  // 2.1 mm here
  EXPECT_NEAR(Degrees(two.LegAngle(fitted.topRows(n))), 20, 3);
}

// A leg loose from a body in one piece that bends: the body's lower half (the thigh) swings
// forward 20 degrees a frame about a point 0.3 m up, and the leg with it, while the solve leaves
// the leg hanging straight. The last frame's pose is carried by the motion of the body where the
// leg hangs (the thigh), not by the body's mean motion, which is about half of it: with the
// search off, the carried pose alone puts the leg within 2.5 cm of the silhouettes' (of the
// body vertices near the joint a few are above the bend; carried by the mean motion 7.4-8.1 cm
// off), and with the search each frame is within 1.5 cm.
TEST(PartFit, ALegIsCarriedByTheBendOfTheBodyWhereItHangs) {
  const TwoParts mesh;
  const std::vector<Camera> cameras = RingOfNine();
  const Eigen::Vector3d pivot(0, 0, 0.3);
  auto bent = [&](int degrees) {
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(degrees * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix();
    Eigen::MatrixXd out = mesh.V;
    for (Eigen::Index i = 0; i < mesh.V.rows(); ++i)
      if (i >= mesh.body_vertices || mesh.V(i, 2) < pivot.z() - 1e-9)
        out.row(i) = (R * (mesh.V.row(i).transpose() - pivot) + pivot).transpose();
    return out;
  };
  PartFitOptions carry_only;
  carry_only.max_evaluations = 1;
  PartFitter carried(mesh.V, mesh.F, {0}, carry_only), searched(mesh.V, mesh.F, {0}, {});
  for (int degrees : {20, 40, 60}) {
    const Eigen::MatrixXd seen = bent(degrees);
    Eigen::MatrixXd solve = mesh.V;
    solve.topRows(mesh.body_vertices) = seen.topRows(mesh.body_vertices);
    const std::vector<cv::Mat> masks = Render(cameras, seen, mesh.F);
    carried.Continue(bent(degrees - 20));
    EXPECT_GT(mesh.LegError(solve, seen), 0.07) << "frame at " << degrees;
    EXPECT_LT(mesh.LegError(carried.Fit(solve, cameras, masks), seen), 0.025)
        << "frame at " << degrees;
    EXPECT_LT(mesh.LegError(searched.Fit(solve, cameras, masks), seen), 0.015)
        << "frame at " << degrees;
  }
}

// The leg already where the silhouettes have it stays there (within a pixel's worth).
TEST(PartFit, ALegInPlaceStays) {
  const TwoParts mesh;
  const std::vector<Camera> cameras = RingOfNine();
  PartFitter fitter(mesh.V, mesh.F, {0}, PartFitOptions{});
  const Eigen::MatrixXd fitted = fitter.Fit(mesh.V, cameras, Render(cameras, mesh.V, mesh.F));
  EXPECT_LT(mesh.LegError(fitted, mesh.V), 0.004);
}

// A scan in one piece (every part holds a constraint), or no constraint at all: nothing to fit,
// and Fit returns its input exactly, whatever the silhouettes say.
TEST(PartFit, AScanInOnePieceIsUnchanged) {
  const TriangleMesh sphere = MakeIcosphere(0.3, 3);
  const std::vector<Camera> cameras = RingOfNine();
  Eigen::MatrixXd V_t = sphere.V;
  V_t.col(0).array() += 0.05;
  const std::vector<cv::Mat> masks = Render(cameras, sphere.V, sphere.F);
  PartFitter fitter(sphere.V, sphere.F, {3, 100}, PartFitOptions{});
  EXPECT_TRUE(fitter.empty());
  EXPECT_TRUE(fitter.Fit(V_t, cameras, masks) == V_t);
  EXPECT_EQ(fitter.last_evaluations(), 0);
  const TwoParts two;
  EXPECT_TRUE(PartFitter(two.V, two.F, {}, PartFitOptions{}).empty());
  // The leg holding a constraint too: both parts are the solve's.
  EXPECT_TRUE(PartFitter(two.V, two.F, {0, two.body_vertices + 3}, PartFitOptions{}).empty());
}

// Coincident vertices (a UV seam) are one: a part split at a seam is still one part, and
// constrained through either copy.
TEST(PartFit, APartSplitAtASeamIsOnePart) {
  const TwoParts mesh;
  Eigen::MatrixXd V(mesh.V.rows() + 1, 3);
  V << mesh.V, mesh.V.row(mesh.body_vertices);  // a copy of a leg vertex
  Eigen::MatrixXi F = mesh.F;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (F(f, k) == mesh.body_vertices && f % 2 == 0) F(f, k) = static_cast<int>(mesh.V.rows());
  EXPECT_EQ(PartFitter(V, F, {0}, PartFitOptions{}).loose_parts(), 1);
  EXPECT_TRUE(PartFitter(V, F, {0, static_cast<int>(mesh.V.rows())}, PartFitOptions{}).empty());
}

TEST(PartFit, ChecksItsOptions) {
  std::string why;
  EXPECT_TRUE(PartFitOptions{}.Check(&why)) << why;
  EXPECT_FALSE(PartFitOptions{.rotation_step = 0}.Check(&why));
  EXPECT_FALSE(PartFitOptions{.min_translation_step = 1}.Check(&why));
  EXPECT_FALSE(PartFitOptions{.max_evaluations = 0}.Check(&why));
  EXPECT_FALSE(PartFitOptions{.bridge_tolerance = 0}.Check(&why));
  EXPECT_THROW(PartFitter(TwoParts().V, TwoParts().F, {-1}, PartFitOptions{}),
               std::invalid_argument);
}

}  // namespace
}  // namespace meshcap
