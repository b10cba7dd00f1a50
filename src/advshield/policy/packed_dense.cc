#include "advshield/policy/packed_dense.h"

#include <algorithm>

#include "advshield/core/error.h"

namespace advshield {
namespace {

// Eigen's SIMD packet for float on the build's target (__m512 with AVX-512, __m256 with
// AVX, a plain float without vectorisation) and its portable load/fma/store primitives.
namespace simd = Eigen::internal;
using Packet = simd::packet_traits<float>::type;
constexpr int kLanes = simd::packet_traits<float>::size;
// Accumulators per panel: half the vector registers, leaving the rest for the broadcast
// input and the weight loads.
constexpr int kMaxPackets = EIGEN_ARCH_DEFAULT_NUMBER_OF_REGISTERS / 2;
constexpr int kPanelRows = kMaxPackets * kLanes;

/// y[0, N*kLanes) = b + sum_j w[:, j] x[j] for one panel whose column j starts at w + j*N*kLanes.
template <int N>
void ApplyPanel(const float* w, int cols, const float* b, const float* x, float* y) {
  Packet acc[N];
  for (int k = 0; k < N; ++k) acc[k] = simd::ploadu<Packet>(b + k * kLanes);
  for (int j = 0; j < cols; ++j) {
    const Packet xj = simd::pset1<Packet>(x[j]);
    const float* col = w + static_cast<size_t>(j) * N * kLanes;
    for (int k = 0; k < N; ++k) acc[k] = simd::pmadd(simd::ploadu<Packet>(col + k * kLanes), xj, acc[k]);
  }
  for (int k = 0; k < N; ++k) simd::pstoreu(y + k * kLanes, acc[k]);
}

/// ApplyPanel<n> for a run-time n in [1, N] (the register count must be a constant).
template <int N>
void ApplyShortPanel(int n, const float* w, int cols, const float* b, const float* x, float* y) {
  if constexpr (N > 0) {
    if (n == N) return ApplyPanel<N>(w, cols, b, x, y);
    ApplyShortPanel<N - 1>(n, w, cols, b, x, y);
  }
}

}  // namespace

PackedDense::PackedDense(const MatF& W, const VecF& b)
    : rows_(static_cast<int>(W.rows())), cols_(static_cast<int>(W.cols())), bias_(b) {
  ADVSHIELD_CHECK(b.size() == W.rows());
  panel_rows_ = rows_ / kPanelRows * kPanelRows;
  packet_rows_ = (rows_ - panel_rows_) / kLanes * kLanes;
  const int packed = panel_rows_ + packet_rows_;
  panels_.resize(static_cast<Eigen::Index>(packed) * cols_);
  float* out = panels_.data();
  for (int r0 = 0; r0 < packed; r0 += kPanelRows) {
    const int height = std::min(kPanelRows, packed - r0);
    for (int j = 0; j < cols_; ++j) {
      for (int i = 0; i < height; ++i) *out++ = W(r0 + i, j);
    }
  }
  tail_ = W.bottomRows(rows_ - packed);
}

void PackedDense::Apply(const float* x, float* y) const {
  const float* w = panels_.data();
  const float* b = bias_.data();
  for (int r = 0; r < panel_rows_; r += kPanelRows) {
    ApplyPanel<kMaxPackets>(w + static_cast<size_t>(r) * cols_, cols_, b + r, x, y + r);
  }
  if (packet_rows_ > 0) {
    ApplyShortPanel<kMaxPackets - 1>(packet_rows_ / kLanes, w + static_cast<size_t>(panel_rows_) * cols_, cols_,
                                     b + panel_rows_, x, y + panel_rows_);
  }
  const int start = panel_rows_ + packet_rows_;
  if (start < rows_) {
    Eigen::Map<VecF> rest(y + start, rows_ - start);
    rest.noalias() = tail_ * Eigen::Map<const VecF>(x, cols_);
    rest += bias_.tail(rows_ - start);
  }
}

}  // namespace advshield
