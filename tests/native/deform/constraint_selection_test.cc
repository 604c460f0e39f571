#include "deform/constraint_selection.h"

#include <gtest/gtest.h>

#include <cmath>

#include "mesh/primitives.h"

namespace meshcap {
namespace {

// Points on a 1 m x 1 m x 1.8 m box surface-ish cloud: a regular 5 cm grid on a cylinder.
Eigen::MatrixXd Cloud() {
  const TriangleMesh body = MakeCylinder(0.15, 1.7, 20, 34);
  return body.V;
}

TEST(SelectConstraints, SpacesThePointsByTDistAndCoversAllOfThem) {
  const Eigen::MatrixXd P = Cloud();
  const Eigen::VectorXd confidence = Eigen::VectorXd::LinSpaced(P.rows(), 1.0, 2.0);
  const ConstraintSelection selection = SelectConstraints(P, confidence, P, {.t_dist = 0.15});
  const int h = static_cast<int>(selection.tracks.size());
  EXPECT_GE(h, 20);
  EXPECT_LE(h, 80);
  for (int a = 0; a < h; ++a)
    for (int b = 0; b < a; ++b)
      EXPECT_GT((P.row(selection.tracks[a]) - P.row(selection.tracks[b])).norm(), 0.15);
  // Every point is within T_DIST of a selected one.
  for (int i = 0; i < P.rows(); ++i) {
    double nearest = 1e9;
    for (int s : selection.tracks) nearest = std::min(nearest, (P.row(i) - P.row(s)).norm());
    EXPECT_LE(nearest, 0.15 + 1e-12) << i;
  }
  // The points are the scan's vertices, so each targets itself.
  for (int k = 0; k < h; ++k) {
    EXPECT_EQ(selection.target_vertices[k], selection.tracks[k]);
    EXPECT_EQ(selection.vertex_distances[k], 0.0);
  }
}

TEST(SelectConstraints, IsDeterministicForASeed) {
  const Eigen::MatrixXd P = Cloud();
  const Eigen::VectorXd confidence = Eigen::VectorXd::Ones(P.rows());
  const auto a = SelectConstraints(P, confidence, P, {.t_dist = 0.2, .seed = 3});
  const auto b = SelectConstraints(P, confidence, P, {.t_dist = 0.2, .seed = 3});
  const auto c = SelectConstraints(P, confidence, P, {.t_dist = 0.2, .seed = 4});
  EXPECT_EQ(a.tracks, b.tracks);
  EXPECT_NE(a.tracks, c.tracks);
}

TEST(SelectConstraints, PrefersTheMostConfidentPointOfANeighbourhood) {
  // Three clusters of 4 points 1 m apart; in each, one point is much more confident.
  Eigen::MatrixXd P(12, 3);
  Eigen::VectorXd confidence(12);
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < 4; ++k) {
      P.row(4 * c + k) << c * 1.0 + 0.01 * k, 0.02 * k, 0;
      confidence[4 * c + k] = k == (c + 1) % 4 ? 50.0 : 1.0;
    }
  const Eigen::MatrixXd V = (Eigen::MatrixXd(3, 3) << 0, 0, 0, 1, 0, 0, 2, 0, 0).finished();
  const auto selection = SelectConstraints(P, confidence, V, {.t_dist = 0.15, .seed = 11});
  ASSERT_EQ(selection.tracks.size(), 3u);
  std::vector<int> sorted = selection.tracks;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(sorted, (std::vector<int>{1, 6, 11}));
  for (size_t k = 0; k < 3; ++k) EXPECT_EQ(selection.target_vertices[k], selection.tracks[k] / 4);
}

TEST(SelectConstraints, SkipsUnknownAndFarPoints) {
  Eigen::MatrixXd P(4, 3);
  P << 0, 0, 0, 1, 0, 0, std::nan(""), 0, 0, 5, 5, 5;
  const Eigen::VectorXd confidence = (Eigen::VectorXd(4) << 1, 0, 1, 1).finished();
  const Eigen::MatrixXd V = (Eigen::MatrixXd(2, 3) << 0, 0, 0, 1, 0, 0).finished();
  const auto selection =
      SelectConstraints(P, confidence, V, {.t_dist = 0.1, .max_vertex_distance = 0.5});
  EXPECT_EQ(selection.tracks, (std::vector<int>{0}));
  EXPECT_EQ(selection.dropped_far, 1);
  EXPECT_THROW(SelectConstraints(P, confidence, V, {.t_dist = 0}), std::invalid_argument);
}

TEST(SelectConstraints, KnownVerticesOverrideTheClosest) {
  // Point 1 lies beside vertex 1 but is known to belong to vertex 2 (e.g. attached from a pose
  // at a later frame); point 0 takes its closest vertex.
  Eigen::MatrixXd P(2, 3);
  P << 0, 0, 0, 1.01, 0, 0;
  const Eigen::VectorXd confidence = Eigen::VectorXd::Ones(2);
  const Eigen::MatrixXd V = (Eigen::MatrixXd(3, 3) << 0, 0, 0, 1, 0, 0, 1.5, 0, 0).finished();
  const auto selection = SelectConstraints(P, confidence, V, {.t_dist = 0.1}, {-1, 2});
  ASSERT_EQ(selection.tracks.size(), 2u);
  for (size_t k = 0; k < 2; ++k) {
    const int point = selection.tracks[k];
    EXPECT_EQ(selection.target_vertices[k], point == 0 ? 0 : 2);
    EXPECT_NEAR(selection.vertex_distances[k], point == 0 ? 0.0 : 0.49, 1e-12);
  }
  EXPECT_THROW(SelectConstraints(P, confidence, V, {.t_dist = 0.1}, {0}), std::invalid_argument);
  EXPECT_THROW(SelectConstraints(P, confidence, V, {.t_dist = 0.1}, {0, 3}), std::invalid_argument);
}

}  // namespace
}  // namespace meshcap
