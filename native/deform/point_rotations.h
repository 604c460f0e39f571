// Local rotations of the constraint points (paper section 5): a minimum spanning tree over the
// H points with approximate geodesic edge weights, and per point the rotation that best maps its
// tree edges at the reference frame onto the same edges at frame t.
#pragma once

#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace meshcap {

// Prim's algorithm on the complete graph with symmetric `weights` (H x H, +infinity = no edge).
// Returns H - (number of trees) edges (a, b); a forest when the graph is disconnected.
std::vector<std::pair<int, int>> MinimumSpanningTree(const Eigen::MatrixXd& weights);

// The rotation minimising sum_k |R from_k - to_k|^2 (Kabsch, via SVD; from, to  3 x K). When the
// `from` vectors do not span a plane (one vector, or all parallel) it is the minimal rotation
// taking the longest `from` vector onto its `to`. Identity for K = 0.
Eigen::Quaterniond BestRotation(const Eigen::Matrix3Xd& from, const Eigen::Matrix3Xd& to);

// BestRotation with its twist damped where the `from` edges hardly span a plane. With p the
// ratio of the second to the first singular value of `from`, the result is the swing (the
// minimal rotation of the edges' principal direction onto where those edges went) followed by
// the fraction clamp((p - planarity_floor) / (1 - planarity_floor), 0, 1) of the remaining
// twist. Edges along a limb are nearly collinear: their twist about the limb is set by the
// edges' small perpendicular parts, so a few cm of track noise can turn it by up to 180
// degrees. planarity_floor <= 0 is BestRotation itself.
Eigen::Quaterniond DampedTwistRotation(const Eigen::Matrix3Xd& from, const Eigen::Matrix3Xd& to,
                                       double planarity_floor);

// True when the vectors (3 x K) span at least a plane: second singular value > ratio * first.
bool SpansPlane(const Eigen::Matrix3Xd& vectors, double ratio = 1e-2);

// The points whose edges define each point's rotation: its tree neighbours, widened hop by hop
// (up to max_hops) until the edge vectors at the reference (H x 3) span a plane. Leaves of the
// tree thus get their neighbour's neighbours, so that rotation about a single edge is seen.
std::vector<std::vector<int>> RotationNeighbourhoods(const std::vector<std::pair<int, int>>& tree,
                                                     const Eigen::MatrixXd& reference,
                                                     int max_hops);

// A breadth-first order over the forest and each node's parent (-1 for roots), used to make
// neighbouring quaternions hemisphere-consistent.
void TreeOrder(int count, const std::vector<std::pair<int, int>>& tree, std::vector<int>* order,
               std::vector<int>* parent);

}  // namespace meshcap
