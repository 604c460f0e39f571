// The per-frame dense products of the deformer, #V x H (float) times H x 4: they stream the
// whole matrix once per frame, so it is stored in panels of 16 rows (within a panel column after
// column: one sequential stream, 16 rows x 4 outputs held in registers), and the product uses
// AVX2/FMA when the CPU has it (runtime check; the build targets plain x86-64).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace meshcap {

constexpr int kPanelRows = 16;

// Rows padded to whole panels.
inline int64_t PanelRows(int64_t n) { return (n + kPanelRows - 1) / kPanelRows * kPanelRows; }

// M (n x h) in panels: element (i, j) at (i / 16) * 16 h + 16 j + i % 16; padding rows are 0.
std::vector<float> PackPanels(const Eigen::MatrixXd& M);

// For rows [begin, end) (multiples of 16, end <= PanelRows(n)) of the packed n x h matrix:
//   out[c * ld + i] = sum_j M(i, j) * Q[j * 4 + c],  c = 0..3  (4 planes of ld floats).
void Product4(const float* panels, int h, const float* Q, int64_t begin, int64_t end, float* out,
              int64_t ld);

// Whether Product4 uses the AVX2/FMA path on this CPU (for benchmarks).
bool Product4UsesAvx2();

}  // namespace meshcap
