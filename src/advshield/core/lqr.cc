#include "advshield/core/lqr.h"

#include <Eigen/Dense>
#include <cmath>

#include "advshield/core/error.h"

namespace advshield {

LqrSolution SolveDiscreteLqr(const Mat& A, const Mat& B, const Mat& Q, const Mat& R) {
  const Eigen::Index n = A.rows();
  ADVSHIELD_CHECK(A.cols() == n && B.rows() == n && Q.rows() == n && Q.cols() == n && R.rows() == B.cols() &&
                  R.cols() == B.cols());
  // SDA (Chu, Fan, Lin 2005): A_0 = A, G_0 = B R^-1 B', H_0 = Q;
  //   W = I + G H;  A+ = A W^-1 A;  G+ = G + A W^-1 G A';  H+ = H + A' H W^-1 A;  H -> P.
  const Mat I = Mat::Identity(n, n);
  Mat Ak = A;
  Mat G = B * R.llt().solve(B.transpose());
  Mat H = Q;
  int it = 0;
  for (; it < 100; ++it) {
    const Eigen::PartialPivLU<Mat> W(I + G * H);
    const Mat WinvA = W.solve(Ak);
    const Mat WinvG = W.solve(G);
    const Mat Hn = H + Ak.transpose() * H * WinvA;
    const Mat Gn = G + Ak * WinvG * Ak.transpose();
    const Mat An = Ak * WinvA;
    const double change = (Hn - H).cwiseAbs().maxCoeff() / std::max(1.0, Hn.cwiseAbs().maxCoeff());
    H = 0.5 * (Hn + Hn.transpose());
    G = 0.5 * (Gn + Gn.transpose());
    Ak = An;
    if (!H.allFinite()) break;
    if (change < 1e-14) {
      ++it;
      break;
    }
  }
  LqrSolution s;
  s.P = H;
  s.iterations = it;
  const Mat BtP = B.transpose() * s.P;
  s.K = (R + BtP * B).ldlt().solve(BtP * A);
  const Mat res = Q + A.transpose() * s.P * A - A.transpose() * s.P * B * s.K - s.P;
  s.residual = res.allFinite() ? res.cwiseAbs().maxCoeff() : INFINITY;
  if (!s.P.allFinite() || !(s.residual <= 1e-8 * std::max(1.0, s.P.cwiseAbs().maxCoeff()))) {
    ThrowInput("the discrete Riccati equation did not converge (residual {}); is (A, B) stabilisable?", s.residual);
  }
  return s;
}

}  // namespace advshield
