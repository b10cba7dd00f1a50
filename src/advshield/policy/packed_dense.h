// A dense layer y = W x + b laid out for the batch-1 forward pass of rollouts.
//
// Eigen's general matrix-vector product re-reads the output vector for every few columns;
// at batch 1 that, not the arithmetic, is most of its cost. PackedDense splits the rows into
// panels small enough that the panel's outputs stay in vector registers for the whole pass
// over the columns (16 registers of 16 floats = 256 rows with AVX-512, 8 x 8 = 64 rows with
// AVX2), stores each panel's columns contiguously so the weights stream from memory in
// order, and computes the few rows left over (fewer than one SIMD packet) as row-major dot
// products. The sum over columns runs in index order with one fused multiply-add per term.
// Measured in docs/benchmarks.md ("Policy inference").
#pragma once

#include "advshield/core/types.h"

namespace advshield {

class PackedDense {
 public:
  /// Packs W (rows x cols) and b (rows).
  PackedDense(const MatF& W, const VecF& b);

  int Rows() const { return rows_; }
  int Cols() const { return cols_; }
  /// y[0, Rows) = W x + b for x of Cols floats. `x` and `y` must not overlap. No allocation.
  void Apply(const float* x, float* y) const;

 private:
  int rows_ = 0, cols_ = 0;
  int panel_rows_ = 0;   // rows covered by full panels (a multiple of the full panel height)
  int packet_rows_ = 0;  // rows of the last, shorter panel (a multiple of the SIMD width)
  VecF panels_;          // panel after panel; within one, column after column
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> tail_;  // the rest
  VecF bias_;
};

}  // namespace advshield
