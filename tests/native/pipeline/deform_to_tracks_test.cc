// DeformToTracks with late tracks on two separate spheres: sphere A is tracked from the first
// frame, sphere B only by a trajectory that starts at frame 2. Everything moves up 0.1 m per
// frame, so the exact answer is the scan translated by (0, 0, 0.1 t).
#include <gtest/gtest.h>

#include <cmath>

#include "mesh/primitives.h"
#include "pipeline/pipeline.h"

namespace meshcap {
namespace {

struct TwoSpheres {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  int a_size = 0;
};

TwoSpheres MakeTwoSpheres() {
  const TriangleMesh sphere = MakeIcosphere(0.3, 2);
  const int n = static_cast<int>(sphere.V.rows()), f = static_cast<int>(sphere.F.rows());
  TwoSpheres s;
  s.a_size = n;
  s.V.resize(2 * n, 3);
  s.F.resize(2 * f, 3);
  s.V.topRows(n) = sphere.V;
  s.V.bottomRows(n) = sphere.V.rowwise() + Eigen::RowVector3d(2, 0, 0);
  s.F.topRows(f) = sphere.F;
  s.F.bottomRows(f) = sphere.F.array() + n;
  return s;
}

constexpr int kFrames = 5;

// Tracks 0 and 1 on sphere A (known at every frame), track 2 on sphere B from frame 2 on.
TrackResult Tracks(const TwoSpheres& s, int b_vertex) {
  TrackResult tracks;
  tracks.trajectory_count = 3;
  const int vertices[3] = {0, 3, b_vertex};
  for (int t = 0; t < kFrames; ++t) {
    tracks.frames.push_back(t);
    for (int n = 0; n < 3; ++n) {
      const bool known = n < 2 || t >= 2;
      const Eigen::RowVector3d p = s.V.row(vertices[n]) + Eigen::RowVector3d(0, 0, 0.1 * t);
      for (int k = 0; k < 3; ++k) tracks.positions.push_back(known ? float(p[k]) : NAN);
      tracks.confidence.push_back(known ? 500.0f : 0.0f);
    }
  }
  return tracks;
}

TEST(DeformToTracks, LateTrackDrivesAPartTrackedOnlyLaterAndHoldsItBefore) {
  const TwoSpheres s = MakeTwoSpheres();
  const int b_vertex = s.a_size + 7;
  const TrackResult tracks = Tracks(s, b_vertex);
  PipelineOptions options;
  std::vector<Eigen::MatrixXd> frames(kFrames);
  const DeformResult result = DeformToTracks(
      s.V, s.F, tracks, options, [&](int row, const Eigen::MatrixXd& V_t) { frames[row] = V_t; });
  ASSERT_EQ(result.selection.tracks.size(), 3u);
  EXPECT_EQ(result.late_constraints, 1);
  // The first pass moves sphere B with A (a bridge), so the late track finds its own vertex.
  for (size_t h = 0; h < 3; ++h)
    if (result.selection.tracks[h] == 2) {
      EXPECT_EQ(result.selection.target_vertices[h], b_vertex);
      EXPECT_LT((result.reference_positions.row(h) - s.V.row(b_vertex)).norm(), 1e-6);
    }
  for (int t = 0; t < kFrames; ++t) {
    if (t < 2) {
      // Before the late track starts, sphere B (no other point) holds it at its first known
      // position (B may turn about it: its rotation comes from A's points).
      const Eigen::RowVector3d held = s.V.row(b_vertex) + Eigen::RowVector3d(0, 0, 0.2);
      EXPECT_LT((frames[t].row(b_vertex) - held).norm(), 1e-3) << "frame " << t;
    } else {
      const Eigen::RowVector3d b_shift = frames[t].bottomRows(s.a_size).colwise().mean() -
                                         s.V.bottomRows(s.a_size).colwise().mean();
      EXPECT_LT((b_shift - Eigen::RowVector3d(0, 0, 0.1 * t)).norm(), 1e-3) << "frame " << t;
    }
    const Eigen::RowVector3d a_shift =
        frames[t].topRows(s.a_size).colwise().mean() - s.V.topRows(s.a_size).colwise().mean();
    EXPECT_LT((a_shift - Eigen::RowVector3d(0, 0, 0.1 * t)).norm(), 1e-3) << "frame " << t;
  }
}

TEST(DeformToTracks, WithoutLateTracksOnlyTheFirstFramesTracksAreConstraints) {
  const TwoSpheres s = MakeTwoSpheres();
  const TrackResult tracks = Tracks(s, s.a_size + 7);
  PipelineOptions options;
  options.late_tracks = false;
  std::vector<Eigen::MatrixXd> frames(kFrames);
  const DeformResult result = DeformToTracks(
      s.V, s.F, tracks, options, [&](int row, const Eigen::MatrixXd& V_t) { frames[row] = V_t; });
  EXPECT_EQ(result.selection.tracks.size(), 2u);
  EXPECT_EQ(result.late_constraints, 0);
  EXPECT_FALSE(result.selected[2]);
  // Sphere B is bridged to A and follows it.
  const Eigen::RowVector3d b_shift =
      frames[4].bottomRows(s.a_size).colwise().mean() - s.V.bottomRows(s.a_size).colwise().mean();
  EXPECT_LT((b_shift - Eigen::RowVector3d(0, 0, 0.4)).norm(), 1e-3);
}

}  // namespace
}  // namespace meshcap
