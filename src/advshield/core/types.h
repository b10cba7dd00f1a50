// Basic numeric types shared by every module.
#pragma once

#include <Eigen/Core>

#include <span>
#include <string>
#include <vector>

namespace advshield {

using Vec = Eigen::VectorXd;   ///< Column vector of doubles.
using Mat = Eigen::MatrixXd;   ///< Column-major matrix of doubles.
using VecF = Eigen::VectorXf;  ///< Column vector of floats (policy inference).
using MatF = Eigen::MatrixXf;  ///< Column-major matrix of floats.
/// Row-major matrix of doubles: one row per sample or time step.
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// Axis-aligned box [low, high] in R^n (inclusive bounds; +-inf allowed).
struct Box {
  Vec low;
  Vec high;

  /// Dimension n.
  int Dim() const { return static_cast<int>(low.size()); }
  /// True iff every component of x lies in [low, high].
  bool Contains(std::span<const double> x) const;
  /// A box of dimension n with every component in [lo, hi].
  static Box Uniform(int n, double lo, double hi);
};

/// Named, ordered list of scalar quantities (state, observation or spec variables).
using Names = std::vector<std::string>;

/// Index of `name` in `names`, or -1.
int IndexOf(const Names& names, std::string_view name);

}  // namespace advshield
