// Infinite-horizon discrete-time LQR.
#pragma once

#include "advshield/core/types.h"

namespace advshield {

/// Solution of the discrete algebraic Riccati equation
///   P = Q + A' P A - A' P B (R + B' P B)^{-1} B' P A
/// and the optimal gain K = (R + B' P B)^{-1} B' P A, so that u = -K x.
struct LqrSolution {
  Mat P;            ///< n x n, symmetric positive semi-definite.
  Mat K;            ///< m x n.
  int iterations;   ///< Doubling iterations used.
  double residual;  ///< Max-abs residual of the Riccati equation at P.
};

/// Solves the DARE by the structure-preserving doubling algorithm (quadratic convergence).
/// A: n x n, B: n x m, Q: n x n (PSD), R: m x m (PD). Throws InputError if it does not
/// converge (e.g. (A, B) not stabilisable).
LqrSolution SolveDiscreteLqr(const Mat& A, const Mat& B, const Mat& Q, const Mat& R);

}  // namespace advshield
