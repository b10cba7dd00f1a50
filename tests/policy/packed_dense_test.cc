#include "advshield/policy/packed_dense.h"

#include <gtest/gtest.h>

#include <vector>

#include "advshield/core/rng.h"

namespace advshield {
namespace {

// Shapes around every boundary of the layout on any SIMD width up to 16 lanes x 16
// registers: fewer rows than one packet, whole packets, full panels, panels plus a partial
// panel plus a row-major tail, one column.
TEST(PackedDense, MatchesADoublePrecisionProductOnEveryShape) {
  Rng rng(7);
  const int row_counts[] = {1, 3, 4, 5, 8, 15, 16, 17, 31, 33, 64, 65, 100, 255, 256, 257, 300, 513};
  const int col_counts[] = {1, 2, 11, 64, 256};
  for (int rows : row_counts) {
    for (int cols : col_counts) {
      MatF W(rows, cols);
      VecF b(rows);
      for (int i = 0; i < W.size(); ++i) W.data()[i] = static_cast<float>(rng.Normal());
      for (int i = 0; i < rows; ++i) b[i] = static_cast<float>(rng.Normal());
      std::vector<float> x(static_cast<size_t>(cols)), y(static_cast<size_t>(rows), -1e30f);
      for (auto& v : x) v = static_cast<float>(rng.Normal());
      const PackedDense layer(W, b);
      ASSERT_EQ(layer.Rows(), rows);
      ASSERT_EQ(layer.Cols(), cols);
      layer.Apply(x.data(), y.data());
      for (int i = 0; i < rows; ++i) {
        double want = b[i], scale = std::abs(b[i]);
        for (int j = 0; j < cols; ++j) {
          want += static_cast<double>(W(i, j)) * x[static_cast<size_t>(j)];
          scale += std::abs(static_cast<double>(W(i, j)) * x[static_cast<size_t>(j)]);
        }
        // Float summation error bound: a few ulps of the sum of magnitudes.
        ASSERT_NEAR(y[static_cast<size_t>(i)], want, 1e-6 * scale * std::max(1.0, std::sqrt(cols)))
            << rows << "x" << cols << " row " << i;
      }
    }
  }
}

TEST(PackedDense, KnownSmallProduct) {
  const MatF W{{1.0f, 2.0f}, {-3.0f, 0.5f}, {0.0f, 4.0f}};
  const VecF b{{0.5f, 1.0f, -2.0f}};
  const float x[2] = {2.0f, -1.0f};
  float y[3];
  PackedDense(W, b).Apply(x, y);
  EXPECT_FLOAT_EQ(y[0], 0.5f);   // 2 - 2 + 0.5
  EXPECT_FLOAT_EQ(y[1], -5.5f);  // -6 - 0.5 + 1
  EXPECT_FLOAT_EQ(y[2], -6.0f);  // -4 - 2
}

}  // namespace
}  // namespace advshield
