// DeformToTracks with late tracks on two separate spheres: sphere A is tracked from the first
// frame, sphere B only by a trajectory that starts at frame 2. Everything moves up 0.1 m per
// frame, so the exact answer is the scan translated by (0, 0, 0.1 t). Also the choice of
// constraints over time (a hand-over between two trajectories) and preselected points.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "mesh/primitives.h"
#include "pipeline/pipeline.h"
#include "util/error.h"

namespace meshcap {
namespace {

struct TwoSpheres {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  int a_size = 0;
};

// Sphere B's centre `offset` m along x from A's.
TwoSpheres MakeTwoSpheres(double offset = 2) {
  const TriangleMesh sphere = MakeIcosphere(0.3, 2);
  const int n = static_cast<int>(sphere.V.rows()), f = static_cast<int>(sphere.F.rows());
  TwoSpheres s;
  s.a_size = n;
  s.V.resize(2 * n, 3);
  s.F.resize(2 * f, 3);
  s.V.topRows(n) = sphere.V;
  s.V.bottomRows(n) = sphere.V.rowwise() + Eigen::RowVector3d(offset, 0, 0);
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

// Tracks on the spheres, but the scan in millimetres or moved away: refused, naming how far
// and (for a scale) the likely unit, instead of a deformation bent towards unreachable points.
TEST(DeformToTracks, AScanThatIsNotOnTheSubjectIsRefused) {
  const TwoSpheres s = MakeTwoSpheres();
  const TrackResult tracks = Tracks(s, s.a_size + 7);
  auto refusal = [&](const Eigen::MatrixXd& V, const TrackResult& on = {}) {
    try {
      DeformToTracks(V, s.F, on.frames.empty() ? tracks : on, PipelineOptions{},
                     [](int, const Eigen::MatrixXd&) {});
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  // In millimetres, against a track on every vertex (their spread is the scan's size).
  TrackResult everywhere;
  everywhere.frames = {0};
  everywhere.trajectory_count = static_cast<int>(s.V.rows());
  for (Eigen::Index v = 0; v < s.V.rows(); ++v) {
    for (int k = 0; k < 3; ++k) everywhere.positions.push_back(float(s.V(v, k)));
    everywhere.confidence.push_back(500.0f);
  }
  const std::string mm = refusal(s.V * 1000, everywhere);
  EXPECT_NE(mm.find("deformation: the scan is not on the subject: the trajectories at frame 0 "
                    "lie a median "),
            std::string::npos)
      << mm;
  EXPECT_NE(mm.find("it is probably in millimetres: scale it by 0.001"), std::string::npos) << mm;
  // Moved 0.6 m: the size is right (the spheres' radius is 3.5 times the two points' spread,
  // within the factor 10 that blames a unit), the place is not.
  const std::string moved = refusal(s.V.rowwise() + Eigen::RowVector3d(0, 0.6, 0));
  EXPECT_NE(moved.find("lie a median 0.5"), std::string::npos) << moved;
  EXPECT_NE(moved.find(" m from its surface (an aligned scan: a few centimetres); align it (Align "
                       "Scan in Blender, --align auto with meshcap run), or start the frame range "
                       "where the subject stands as in the scan"),
            std::string::npos)
      << moved;
  // Within kMaxTrackToScan it deforms.
  EXPECT_EQ(refusal(s.V.rowwise() + Eigen::RowVector3d(0, 0.2, 0)), "(no error)");
  // A coarse mesh: tracks at the centres of a 0.8 m cube's faces lie 0.4 m from every vertex
  // but on its surface.
  const TriangleMesh cube = MakeCube(0.8);
  TrackResult faces;
  faces.frames = {0, 1};
  faces.trajectory_count = 6;
  for (int t = 0; t < 2; ++t)
    for (int axis = 0; axis < 3; ++axis)
      for (double side : {0.0, 0.8}) {  // the cube is [0, 0.8]^3
        Eigen::Vector3f p = Eigen::Vector3f::Constant(0.4f);
        p[axis] = static_cast<float>(side);
        for (int k = 0; k < 3; ++k) faces.positions.push_back(p[k]);
        faces.confidence.push_back(500.0f);
      }
  try {
    DeformToTracks(cube.V, cube.F, faces, PipelineOptions{}, [](int, const Eigen::MatrixXd&) {});
  } catch (const std::invalid_argument& e) {
    ADD_FAILURE() << e.what();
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

// The vertex of sphere A nearest to vertex 0.
int NeighbourOfVertex0(const TwoSpheres& s) {
  Eigen::Index nearest = 0;
  Eigen::VectorXd d2 = (s.V.topRows(s.a_size).rowwise() - s.V.row(0)).rowwise().squaredNorm();
  d2[0] = INFINITY;
  d2.minCoeff(&nearest);
  return static_cast<int>(nearest);
}

// A hand-over on sphere A: track 0 is known at frames 0-2 only, track 1 (at the next vertex,
// within T_DIST of it) from frame 1 on; track 2 drives sphere B throughout.
// Trajectories on vertices of s, each known over frames first..last, all moving up 0.1 m per
// frame.
struct Spec {
  int vertex, first, last;
  float confidence = 500.0f;
};
TrackResult SpecTracks(const TwoSpheres& s, const std::vector<Spec>& specs) {
  TrackResult tracks;
  tracks.trajectory_count = static_cast<int>(specs.size());
  for (int t = 0; t < kFrames; ++t) {
    tracks.frames.push_back(t);
    for (const Spec& spec : specs) {
      const bool known = t >= spec.first && t <= spec.last;
      const Eigen::RowVector3d p = s.V.row(spec.vertex) + Eigen::RowVector3d(0, 0, 0.1 * t);
      for (int k = 0; k < 3; ++k) tracks.positions.push_back(known ? float(p[k]) : NAN);
      tracks.confidence.push_back(known ? spec.confidence : 0.0f);
    }
  }
  return tracks;
}

TrackResult HandOverTracks(const TwoSpheres& s) {
  return SpecTracks(s, {{0, 0, 2, 600.0f},
                        {NeighbourOfVertex0(s), 1, kFrames - 1},
                        {s.a_size + 7, 0, kFrames - 1}});
}

TEST(DeformToTracks, OverTimeAnEndedTrackIsTakenOverByTheNextOneThere) {
  const TwoSpheres s = MakeTwoSpheres();
  ASSERT_LT((s.V.row(0) - s.V.row(NeighbourOfVertex0(s))).norm(),
            PipelineOptions().selection.t_dist);
  const TrackResult tracks = HandOverTracks(s);
  auto a_shift_at_last_frame = [&](bool over_time, DeformResult* result) {
    PipelineOptions options;
    options.select_over_time = over_time;
    Eigen::MatrixXd last;
    *result = DeformToTracks(s.V, s.F, tracks, options,
                             [&](int row, const Eigen::MatrixXd& V_t) {
                               if (row == kFrames - 1) last = V_t;
                             });
    return Eigen::RowVector3d(last.topRows(s.a_size).colwise().mean() -
                              s.V.topRows(s.a_size).colwise().mean());
  };
  DeformResult once, over_time;
  const Eigen::RowVector3d shift_once = a_shift_at_last_frame(false, &once);
  const Eigen::RowVector3d shift_over_time = a_shift_at_last_frame(true, &over_time);
  const Eigen::RowVector3d truth(0, 0, 0.1 * (kFrames - 1));
  // Chosen once, the more confident track 0 wins sphere A and track 1 is never used: after
  // frame 2, A only holds track 0's last position and lags.
  EXPECT_TRUE(once.selected[0]);
  EXPECT_FALSE(once.selected[1]);
  EXPECT_GT((shift_once - truth).norm(), 0.1);
  // Chosen over time, track 1 takes over where track 0 ended, and track 0 lets go.
  EXPECT_TRUE(over_time.selected[0] && over_time.selected[1] && over_time.selected[2]);
  EXPECT_EQ(over_time.late_constraints, 1);
  EXPECT_LT((shift_over_time - truth).norm(), 5e-3);
}

// Sphere B (5 cm from A) is driven by one track that ends at frame 2, where a late track on A
// within T_DIST takes over and it lets go: B is left with no weighted point (a scan of loose
// parts, like a robot's, did this at every other frame) and used to stop the run with "no valid
// constraint point on the mesh component". It holds its last position now.
TEST(DeformToTracks, APartWhosePointsAllLetGoHoldsItsLastPosition) {
  const TwoSpheres s = MakeTwoSpheres(0.65);
  const int n = s.a_size;
  Eigen::Index b_near = 0, a_near = 0, a_far = 0;
  s.V.bottomRows(n).col(0).minCoeff(&b_near);
  s.V.topRows(n).col(0).maxCoeff(&a_near);
  s.V.topRows(n).col(0).minCoeff(&a_far);
  b_near += n;
  PipelineOptions options;
  ASSERT_LT((s.V.row(b_near) - s.V.row(a_near)).norm(), options.selection.t_dist);
  const TrackResult tracks = SpecTracks(
      s, {{int(a_far), 0, kFrames - 1}, {int(b_near), 0, 2}, {int(a_near), 1, kFrames - 1}});
  const double carry = options.carry_radius;
  // Missing weight 0 (ended points keep no weight) used to leave B with no solution at frame 3.
  for (const auto& [carry_radius, missing_weight] :
       {std::pair{0.0, 0.05}, std::pair{carry, 0.05}, std::pair{0.0, 0.0}, std::pair{carry, 0.0}}) {
    options.carry_radius = carry_radius;
    options.missing_weight = missing_weight;
    std::vector<Eigen::MatrixXd> frames(kFrames);
    const DeformResult result = DeformToTracks(
        s.V, s.F, tracks, options, [&](int row, const Eigen::MatrixXd& V_t) { frames[row] = V_t; });
    ASSERT_TRUE(result.selected[1] && result.selected[2]);
    for (int t = 0; t < kFrames; ++t) {
      // Held at frame 2's position after it ends (B may turn about it, as a late part does), or
      // carried on by A's motion, up 0.1 m a frame: the exact answer.
      const int moved = carry_radius > 0 ? t : std::min(t, 2);
      const Eigen::RowVector3d expected = s.V.row(b_near) + Eigen::RowVector3d(0, 0, 0.1 * moved);
      EXPECT_LT((frames[t].row(b_near) - expected).norm(), 1e-3)
          << "frame " << t << ", carry radius " << carry_radius << ", missing weight "
          << missing_weight;
      ASSERT_TRUE(frames[t].allFinite());
    }
  }
}

// Tracks of `positions` (frames x N x 3; NaN = unknown), confidence 100 where known.
TrackResult TracksOf(const std::vector<Eigen::MatrixXd>& positions) {
  TrackResult tracks;
  tracks.trajectory_count = static_cast<int>(positions[0].rows());
  for (size_t f = 0; f < positions.size(); ++f) {
    tracks.frames.push_back(static_cast<int>(f));
    for (Eigen::Index n = 0; n < positions[f].rows(); ++n) {
      for (int k = 0; k < 3; ++k) tracks.positions.push_back(static_cast<float>(positions[f](n, k)));
      tracks.confidence.push_back(positions[f].row(n).allFinite() ? 100.f : 0.f);
    }
  }
  return tracks;
}

// A constraint whose track ends is carried on by the rigid motion of the 3 nearest constraints
// known then and now (a forearm turning about the elbow), by the nearest one's translation when
// only one is near, and stays where it was last seen with none within the radius.
TEST(HoldTracks, AnEndedConstraintMovesWithItsNeighbours) {
  const Eigen::RowVector3d t(0.05, -0.1, 0.2);
  Eigen::MatrixXd start(6, 3);
  start << 0, 0, 0,  0.05, 0, 0,  0, 0.06, 0,  0, 0, 0.07,  // 0 ends; 1-3 near it
      1, 0, 0,  3, 0, 0;  // 4: the only one near 5
  std::vector<Eigen::MatrixXd> positions(4, start);
  for (int f = 1; f < 4; ++f) {
    const Eigen::Matrix3d R_f = Eigen::AngleAxisd(0.4 * f / 3, Eigen::Vector3d(0.2, 1, 0.3)
                                                                     .normalized())
                                    .toRotationMatrix();
    for (int n = 0; n < 4; ++n)
      positions[f].row(n) = (R_f * start.row(n).transpose()).transpose() + t * f / 3.0;
    positions[f].row(4) = start.row(4) + t * f / 3.0;
    positions[f].row(5) = start.row(5) + t * f / 3.0;
  }
  for (const int ended : {0, 5}) positions[2].row(ended).setConstant(NAN);
  for (const int ended : {0, 5}) positions[3].row(ended).setConstant(NAN);
  const TrackResult tracks = TracksOf(positions);
  const std::vector<int> chosen = {0, 1, 2, 3, 4, 5};
  const HeldTracks carried = HoldTracks(tracks, chosen, 0.05, {}, 0, 0.15);
  const HeldTracks still = HoldTracks(tracks, chosen, 0.05, {}, 0, 0);
  // Rotated about the origin as its neighbours are.
  EXPECT_LT((carried.positions[3].row(0) - t).norm(), 1e-6) << carried.positions[3].row(0);
  EXPECT_LT((carried.positions[2].row(0) - t * 2 / 3.0).norm(), 1e-6);
  // 5 has no neighbour within 0.15 m (4 is 2 m away): where it was last seen, as without.
  EXPECT_LT((carried.positions[3].row(5) - positions[1].row(5)).norm(), 1e-6);
  EXPECT_LT((still.positions[3].row(0) - positions[1].row(0)).norm(), 1e-6);
  // The weight is the held one either way.
  EXPECT_DOUBLE_EQ(carried.confidence[3][0], 0.05 * 100);
  // One neighbour near: its translation.
  const HeldTracks wide = HoldTracks(tracks, chosen, 0.05, {}, 0, 2.5);
  EXPECT_LT((wide.positions[3].row(5) - (positions[1].row(5) + t * 2 / 3.0)).norm(), 1e-6)
      << wide.positions[3].row(5);
}

TEST(HoldTracks, NeighboursOnALineCarryByTheirTranslation) {
  // Three constraints along a limb leave the spin about it free: the SVD's pick turned a still
  // limb's ended constraint 180 degrees, 16 cm to the other side of the limb.
  const Eigen::RowVector3d d = Eigen::RowVector3d(0.3, -0.5, 0.8).normalized();
  const Eigen::RowVector3d c(0.2, -0.1, 1.0), side = d.cross(Eigen::RowVector3d(0, 0, 1))
                                                         .normalized();
  Eigen::MatrixXd start(4, 3);
  start << c + 0.08 * side, c - 0.05 * d, c, c + 0.05 * d;  // 0 ends; 1-3 on a line
  const Eigen::RowVector3d t(0.02, 0.03, -0.01);
  std::vector<Eigen::MatrixXd> positions(3, start);
  for (int f = 1; f < 3; ++f) positions[f].rowwise() += t * (f - 1);  // still, then moved
  for (int f = 1; f < 3; ++f) positions[f].row(0).setConstant(NAN);
  const HeldTracks held = HoldTracks(TracksOf(positions), {0, 1, 2, 3}, 0.05, {}, 0, 0.15);
  EXPECT_LT((held.positions[1].row(0) - start.row(0)).norm(), 1e-6) << held.positions[1].row(0);
  EXPECT_LT((held.positions[2].row(0) - (start.row(0) + t)).norm(), 1e-6)
      << held.positions[2].row(0);
}

TEST(HoldTracks, ATightClusterFarAwayCarriesByItsTranslation) {
  // Three neighbours within 1 cm, 14 cm from the ended constraint: 1 mm of tracking noise in
  // them turns their best rotation by about 0.1 rad, which 14 cm of lever arm makes 1.4 cm.
  Eigen::MatrixXd start(4, 3);
  start << 0.14, 0, 0,  0, 0, 0,  0.01, 0, 0,  0, 0.01, 0;
  std::vector<Eigen::MatrixXd> positions(2, start);
  const Eigen::RowVector3d t(0.03, 0.01, 0.02);
  positions[1].rowwise() += t;
  positions[1](1, 2) += 0.001;  // noise
  positions[1].row(0).setConstant(NAN);
  const HeldTracks held = HoldTracks(TracksOf(positions), {0, 1, 2, 3}, 0.05, {}, 0, 0.15);
  // The nearest one's translation (its noise included), not the rotation.
  EXPECT_LT((held.positions[1].row(0) - (start.row(0) + positions[1].row(2) - start.row(2)))
                .norm(),
            1e-6)
      << held.positions[1].row(0);
}

TEST(SelectConstraints, PreselectedPointsAreTakenFirstAndRetireTheirNeighbours) {
  // Points 0.05 m apart on a line; point 3 is preselected although point 2 is more confident.
  Eigen::MatrixXd P(8, 3);
  for (int i = 0; i < 8; ++i) P.row(i) << 0.05 * i, 0, 0;
  Eigen::VectorXd confidence = Eigen::VectorXd::Ones(8);
  confidence[2] = 10;
  const ConstraintSelection plain = SelectConstraints(P, confidence, P, {.t_dist = 0.12});
  EXPECT_NE(std::find(plain.tracks.begin(), plain.tracks.end(), 2), plain.tracks.end());
  const ConstraintSelection forced = SelectConstraints(P, confidence, P, {.t_dist = 0.12}, {}, {3});
  ASSERT_FALSE(forced.tracks.empty());
  EXPECT_EQ(forced.tracks[0], 3);
  for (int i : forced.tracks) EXPECT_TRUE(i == 3 || std::abs(i - 3) > 2) << i;
  EXPECT_THROW(SelectConstraints(P, confidence, P, {.t_dist = 0.12}, {}, {9}),
               std::invalid_argument);
}

}  // namespace
}  // namespace meshcap
