// Safety specifications: a small language of predicates over named variables and the
// paper's quantitative robustness L(phi) (docs/pipeline.md):
//   t < t'  -> t' - t            t > t'  -> t - t'
//   t == t' -> delta * [t == t'] t != t' -> |t - t'|
//   t <= t' -> max(t' - t, delta * [t == t'])   (kPaper; kStl gives t' - t)
//   t >= t' -> max(t - t', delta * [t == t'])   (kPaper; kStl gives t - t')
//   a && b  -> min,  a || b -> max.
// phi holds on a state iff L > 0. Grammar (docs/architecture.md):
//   spec := or ; or := and ('||' and)* ; and := unary ('&&' unary)* ;
//   unary := '(' spec ')' | pred ; pred := term CMP term ;
//   term := numbers, variables, + - * / unary -, abs() min() max() sqrt() sin() cos().
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "advshield/core/types.h"

namespace advshield {

/// How non-strict comparisons are scored (see the header comment).
enum class SpecSemantics { kPaper, kStl };

/// Options fixed at parse time.
struct SpecOptions {
  double delta = 1.0;  ///< Robustness of a satisfied equality (the paper's delta).
  SpecSemantics semantics = SpecSemantics::kPaper;
};

/// One affine predicate over the spec variables: coeffs . vars < bound (strict) or <= bound.
/// Its robustness is bound - coeffs . vars (for a strict predicate).
struct AffinePredicate {
  std::vector<double> coeffs;  ///< One per spec variable.
  double bound = 0.0;
  bool strict = true;
};

/// A parsed, immutable safety spec. Robustness() allocates nothing and is thread-safe.
class Spec {
 public:
  /// Parses `text` against the env's variable names. Throws InputError naming the position
  /// and the problem (syntax error, unknown variable with the known ones listed).
  static Spec Parse(std::string_view text, const Names& variables, SpecOptions options = {});

  /// L(phi)(s) for the variable values `vars` (same order as the names given to Parse).
  /// Returns -inf when the value is not a number (e.g. a diverged state).
  double Robustness(std::span<const double> vars) const;
  /// True iff phi holds, i.e. Robustness(vars) > 0.
  bool Holds(std::span<const double> vars) const { return Robustness(vars) > 0.0; }

  /// The source text.
  const std::string& Text() const { return text_; }
  /// Number of variables the spec was compiled against.
  int NumVariables() const { return num_variables_; }
  /// Names of the variables the spec actually refers to (deduplicated, in first-use order).
  const Names& UsedVariables() const { return used_; }
  const SpecOptions& Options() const { return options_; }

  /// The spec as a conjunction of affine predicates, when it is one: `&&` of `<`, `>`, `<=`,
  /// `>=` between affine terms (constants, variables, +, -, products and quotients by
  /// constants), where `abs(a) < b` counts as `a < b && -a < b`. Over such a conjunction of
  /// strict predicates L(phi) = min over predicates of (bound - coeffs . vars). Returns nullopt
  /// for anything else (`||`, `==`, `!=`, nonlinear terms).
  std::optional<std::vector<AffinePredicate>> AffineConjunction() const;

  enum class Op : unsigned char {
    kConst,
    kVar,
    kNeg,
    kAdd,
    kSub,
    kMul,
    kDiv,
    kAbs,
    kMin,
    kMax,
    kSqrt,
    kSin,
    kCos,
    kLt,
    kLe,
    kGt,
    kGe,
    kEq,
    kNe,
    kAnd,
    kOr,
    // Compiled forms (produced after parsing): n-ary and/or over children_[a, a + b), and
    // fused "variable < constant" / "variable > constant" predicates.
    kAndN,
    kOrN,
    kVarLtConst,
    kVarGtConst
  };
  struct Node {
    Op op;
    int a = -1;          ///< First child (node index).
    int b = -1;          ///< Second child (node index).
    int var = -1;        ///< Variable index for kVar.
    double value = 0.0;  ///< Constant for kConst.
  };

 private:
  double Eval(int node, const double* vars) const;
  // Rewrites the parse tree into the compiled forms (flattened and/or, fused predicates).
  int Compile(const std::vector<Node>& tree, int node);
  void CollectChain(const std::vector<Node>& tree, int node, Op op, std::vector<int>& out);
  std::string text_;
  std::vector<Node> nodes_;
  std::vector<int> children_;
  int root_ = -1;
  int num_variables_ = 0;
  Names used_;
  SpecOptions options_;
  friend class SpecParser;
};

}  // namespace advshield
