#include "advshield/spec/spec.h"

#include <cctype>
#include <cmath>
#include <functional>
#include <limits>

#include "advshield/core/error.h"
#include "advshield/core/parse.h"

namespace advshield {

namespace {

enum class Tok {
  kNum,
  kIdent,
  kLParen,
  kRParen,
  kComma,
  kPlus,
  kMinus,
  kStar,
  kSlash,
  kLt,
  kLe,
  kGt,
  kGe,
  kEq,
  kNe,
  kAnd,
  kOr,
  kEnd
};

struct Token {
  Tok kind;
  size_t pos;  // 0-based offset in the text
  std::string text;
  double number = 0.0;
};

// Thrown inside the parser; converted to InputError at the top level.
struct SyntaxError {
  size_t pos;
  std::string message;
};

std::vector<Token> Lex(std::string_view s) {
  std::vector<Token> out;
  size_t i = 0;
  while (i < s.size()) {
    const char c = s[i];
    if (std::isspace(static_cast<unsigned char>(c))) {
      ++i;
      continue;
    }
    const size_t start = i;
    if (std::isdigit(static_cast<unsigned char>(c)) ||
        (c == '.' && i + 1 < s.size() && std::isdigit(static_cast<unsigned char>(s[i + 1])))) {
      while (i < s.size() && (std::isdigit(static_cast<unsigned char>(s[i])) || s[i] == '.')) ++i;
      if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
        size_t j = i + 1;
        if (j < s.size() && (s[j] == '+' || s[j] == '-')) ++j;
        if (j < s.size() && std::isdigit(static_cast<unsigned char>(s[j]))) {
          i = j;
          while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) ++i;
        }
      }
      const std::string text(s.substr(start, i - start));
      char* end = nullptr;
      const double v = std::strtod(text.c_str(), &end);
      if (end != text.c_str() + text.size()) throw SyntaxError{start, "malformed number '" + text + "'"};
      out.push_back({Tok::kNum, start, text, v});
      continue;
    }
    if (std::isalpha(static_cast<unsigned char>(c)) || c == '_') {
      while (i < s.size() && (std::isalnum(static_cast<unsigned char>(s[i])) || s[i] == '_')) ++i;
      out.push_back({Tok::kIdent, start, std::string(s.substr(start, i - start))});
      continue;
    }
    auto two = [&](char a, char b) { return c == a && i + 1 < s.size() && s[i + 1] == b; };
    Tok kind;
    size_t len = 1;
    if (two('<', '=')) {
      kind = Tok::kLe;
      len = 2;
    } else if (two('>', '=')) {
      kind = Tok::kGe;
      len = 2;
    } else if (two('=', '=')) {
      kind = Tok::kEq;
      len = 2;
    } else if (two('!', '=')) {
      kind = Tok::kNe;
      len = 2;
    } else if (two('&', '&')) {
      kind = Tok::kAnd;
      len = 2;
    } else if (two('|', '|')) {
      kind = Tok::kOr;
      len = 2;
    } else if (c == '<')
      kind = Tok::kLt;
    else if (c == '>')
      kind = Tok::kGt;
    else if (c == '(')
      kind = Tok::kLParen;
    else if (c == ')')
      kind = Tok::kRParen;
    else if (c == ',')
      kind = Tok::kComma;
    else if (c == '+')
      kind = Tok::kPlus;
    else if (c == '-')
      kind = Tok::kMinus;
    else if (c == '*')
      kind = Tok::kStar;
    else if (c == '/')
      kind = Tok::kSlash;
    else if (c == '=')
      throw SyntaxError{start, "'=' is not an operator; use '==' for equality"};
    else if (c == '&' || c == '|')
      throw SyntaxError{start, std::string("'") + c + "' is not an operator; use '&&' or '||'"};
    else
      throw SyntaxError{start, std::string("unexpected character '") + c + "'"};
    out.push_back({kind, start, std::string(s.substr(i, len))});
    i += len;
  }
  out.push_back({Tok::kEnd, s.size(), "end of text"});
  return out;
}

bool IsComparison(Tok t) {
  return t == Tok::kLt || t == Tok::kLe || t == Tok::kGt || t == Tok::kGe || t == Tok::kEq || t == Tok::kNe;
}

}  // namespace

/// Recursive-descent parser producing the node array of a Spec.
class SpecParser {
 public:
  SpecParser(std::vector<Token> tokens, const Names& variables, Spec& spec)
      : toks_(std::move(tokens)), vars_(variables), spec_(spec) {}

  int ParseAll() {
    const int root = ParseOr();
    if (Peek().kind != Tok::kEnd) {
      throw SyntaxError{Peek().pos,
                        "unexpected '" + Peek().text + "' after a complete spec; join predicates with && or ||"};
    }
    return root;
  }

 private:
  const Token& Peek() const { return toks_[pos_]; }
  const Token& Take() { return toks_[pos_++]; }
  void Expect(Tok kind, const char* what) {
    if (Peek().kind != kind)
      throw SyntaxError{Peek().pos, std::string("expected ") + what + ", found '" + Peek().text + "'"};
    ++pos_;
  }
  int Add(Spec::Op op, int a = -1, int b = -1) {
    Spec::Node n{op, a, b};
    spec_.nodes_.push_back(n);
    return static_cast<int>(spec_.nodes_.size()) - 1;
  }

  int ParseOr() {
    int left = ParseAnd();
    while (Peek().kind == Tok::kOr) {
      Take();
      left = Add(Spec::Op::kOr, left, ParseAnd());
    }
    return left;
  }
  int ParseAnd() {
    int left = ParseUnary();
    while (Peek().kind == Tok::kAnd) {
      Take();
      left = Add(Spec::Op::kAnd, left, ParseUnary());
    }
    return left;
  }
  // '(' spec ')' or a predicate. A leading '(' may also open an arithmetic term, as in
  // "(x0 + x1) < 2": try the boolean reading first and fall back when it does not fit.
  int ParseUnary() {
    if (Peek().kind == Tok::kLParen) {
      const size_t saved_pos = pos_;
      const size_t saved_nodes = spec_.nodes_.size();
      try {
        Take();
        const int inner = ParseOr();
        Expect(Tok::kRParen, "')'");
        const Tok next = Peek().kind;
        if (!IsComparison(next) && next != Tok::kPlus && next != Tok::kMinus && next != Tok::kStar &&
            next != Tok::kSlash) {
          return inner;
        }
      } catch (const SyntaxError&) {
      }
      pos_ = saved_pos;
      spec_.nodes_.resize(saved_nodes);
    }
    return ParsePredicate();
  }
  int ParsePredicate() {
    const size_t start = Peek().pos;
    const int left = ParseTerm();
    const Token& cmp = Peek();
    Spec::Op op;
    switch (cmp.kind) {
      case Tok::kLt:
        op = Spec::Op::kLt;
        break;
      case Tok::kLe:
        op = Spec::Op::kLe;
        break;
      case Tok::kGt:
        op = Spec::Op::kGt;
        break;
      case Tok::kGe:
        op = Spec::Op::kGe;
        break;
      case Tok::kEq:
        op = Spec::Op::kEq;
        break;
      case Tok::kNe:
        op = Spec::Op::kNe;
        break;
      default:
        throw SyntaxError{cmp.pos, "expected a comparison (<, <=, >, >=, ==, !=) after the term starting at position " +
                                       std::to_string(start + 1) + ", found '" + cmp.text + "'"};
    }
    Take();
    const int right = ParseTerm();
    return Add(op, left, right);
  }
  int ParseTerm() {
    int left = ParseProduct();
    while (Peek().kind == Tok::kPlus || Peek().kind == Tok::kMinus) {
      const Spec::Op op = Take().kind == Tok::kPlus ? Spec::Op::kAdd : Spec::Op::kSub;
      left = Add(op, left, ParseProduct());
    }
    return left;
  }
  int ParseProduct() {
    int left = ParseFactor();
    while (Peek().kind == Tok::kStar || Peek().kind == Tok::kSlash) {
      const Spec::Op op = Take().kind == Tok::kStar ? Spec::Op::kMul : Spec::Op::kDiv;
      left = Add(op, left, ParseFactor());
    }
    return left;
  }
  int ParseFactor() {
    const Token& t = Peek();
    switch (t.kind) {
      case Tok::kMinus: {
        Take();
        return Add(Spec::Op::kNeg, ParseFactor());
      }
      case Tok::kPlus:
        Take();
        return ParseFactor();
      case Tok::kNum: {
        Take();
        const int n = Add(Spec::Op::kConst);
        spec_.nodes_[n].value = t.number;
        return n;
      }
      case Tok::kLParen: {
        Take();
        const int inner = ParseTerm();
        Expect(Tok::kRParen, "')'");
        return inner;
      }
      case Tok::kIdent: {
        Take();
        if (Peek().kind == Tok::kLParen) return ParseCall(t);
        const int index = IndexOf(vars_, t.text);
        if (index < 0) {
          std::string known;
          for (size_t i = 0; i < vars_.size(); ++i) known += (i ? ", " : "") + vars_[i];
          throw SyntaxError{t.pos, "unknown variable '" + t.text + "'; known variables: " + known};
        }
        if (IndexOf(spec_.used_, t.text) < 0) spec_.used_.push_back(t.text);
        const int n = Add(Spec::Op::kVar);
        spec_.nodes_[n].var = index;
        return n;
      }
      default:
        throw SyntaxError{t.pos, "expected a number, variable, function or '(', found '" + t.text + "'"};
    }
  }
  int ParseCall(const Token& name) {
    Expect(Tok::kLParen, "'('");
    std::vector<int> args{ParseTerm()};
    while (Peek().kind == Tok::kComma) {
      Take();
      args.push_back(ParseTerm());
    }
    Expect(Tok::kRParen, "')' closing the argument list");
    auto unary = [&](Spec::Op op) {
      if (args.size() != 1)
        throw SyntaxError{name.pos, name.text + "() takes exactly one argument, got " + std::to_string(args.size())};
      return Add(op, args[0]);
    };
    if (name.text == "abs") return unary(Spec::Op::kAbs);
    if (name.text == "sqrt") return unary(Spec::Op::kSqrt);
    if (name.text == "sin") return unary(Spec::Op::kSin);
    if (name.text == "cos") return unary(Spec::Op::kCos);
    if (name.text == "min" || name.text == "max") {
      if (args.size() < 2)
        throw SyntaxError{name.pos, name.text + "() takes two or more arguments, got " + std::to_string(args.size())};
      const Spec::Op op = name.text == "min" ? Spec::Op::kMin : Spec::Op::kMax;
      int acc = args[0];
      for (size_t i = 1; i < args.size(); ++i) acc = Add(op, acc, args[i]);
      return acc;
    }
    throw SyntaxError{name.pos, "unknown function '" + name.text + "'; available: abs, min, max, sqrt, sin, cos"};
  }

  std::vector<Token> toks_;
  size_t pos_ = 0;
  const Names& vars_;
  Spec& spec_;
};

Spec Spec::Parse(std::string_view text, const Names& variables, SpecOptions options) {
  if (!std::isfinite(options.delta) || options.delta <= 0.0) {
    ThrowInput("spec option delta = {} must be a positive finite number (default 1)", options.delta);
  }
  Spec spec;
  spec.text_ = std::string(text);
  spec.num_variables_ = static_cast<int>(variables.size());
  spec.options_ = options;
  try {
    if (Trim(text).empty()) throw SyntaxError{0, "the spec is empty; write predicates such as 'x0 < 0.5 && x0 > -0.5'"};
    SpecParser parser(Lex(text), variables, spec);
    const int tree_root = parser.ParseAll();
    const std::vector<Node> tree = std::move(spec.nodes_);
    spec.nodes_.clear();
    spec.root_ = spec.Compile(tree, tree_root);
  } catch (const SyntaxError& e) {
    ThrowInput("spec error at position {} of \"{}\": {}", e.pos + 1, text, e.message);
  }
  return spec;
}

void Spec::CollectChain(const std::vector<Node>& tree, int node, Op op, std::vector<int>& out) {
  if (tree[node].op == op) {
    CollectChain(tree, tree[node].a, op, out);
    CollectChain(tree, tree[node].b, op, out);
  } else {
    out.push_back(Compile(tree, node));
  }
}

int Spec::Compile(const std::vector<Node>& tree, int node) {
  const Node& n = tree[node];
  Node out = n;
  if (n.op == Op::kAnd || n.op == Op::kOr) {
    std::vector<int> kids;
    CollectChain(tree, node, n.op, kids);
    out.op = n.op == Op::kAnd ? Op::kAndN : Op::kOrN;
    out.a = static_cast<int>(children_.size());
    out.b = static_cast<int>(kids.size());
    children_.insert(children_.end(), kids.begin(), kids.end());
  } else if ((n.op == Op::kLt || n.op == Op::kGt) && tree[n.a].op == Op::kVar && tree[n.b].op == Op::kConst) {
    out = Node{n.op == Op::kLt ? Op::kVarLtConst : Op::kVarGtConst, -1, -1, tree[n.a].var, tree[n.b].value};
  } else if ((n.op == Op::kLt || n.op == Op::kGt) && tree[n.a].op == Op::kConst && tree[n.b].op == Op::kVar) {
    // c < x is x > c; c > x is x < c.
    out = Node{n.op == Op::kLt ? Op::kVarGtConst : Op::kVarLtConst, -1, -1, tree[n.b].var, tree[n.a].value};
  } else {
    if (n.a >= 0) out.a = Compile(tree, n.a);
    if (n.b >= 0) out.b = Compile(tree, n.b);
  }
  nodes_.push_back(out);
  return static_cast<int>(nodes_.size()) - 1;
}

double Spec::Eval(int index, const double* v) const {
  const Node& n = nodes_[index];
  switch (n.op) {
    case Op::kConst:
      return n.value;
    case Op::kVar:
      return v[n.var];
    case Op::kNeg:
      return -Eval(n.a, v);
    case Op::kAdd:
      return Eval(n.a, v) + Eval(n.b, v);
    case Op::kSub:
      return Eval(n.a, v) - Eval(n.b, v);
    case Op::kMul:
      return Eval(n.a, v) * Eval(n.b, v);
    case Op::kDiv:
      return Eval(n.a, v) / Eval(n.b, v);
    case Op::kAbs:
      return std::abs(Eval(n.a, v));
    case Op::kMin:
      return std::fmin(Eval(n.a, v), Eval(n.b, v));
    case Op::kMax:
      return std::fmax(Eval(n.a, v), Eval(n.b, v));
    case Op::kSqrt:
      return std::sqrt(Eval(n.a, v));
    case Op::kSin:
      return std::sin(Eval(n.a, v));
    case Op::kCos:
      return std::cos(Eval(n.a, v));
    case Op::kLt:
      return Eval(n.b, v) - Eval(n.a, v);
    case Op::kGt:
      return Eval(n.a, v) - Eval(n.b, v);
    case Op::kEq:
      return Eval(n.a, v) == Eval(n.b, v) ? options_.delta : 0.0;
    case Op::kNe:
      return std::abs(Eval(n.a, v) - Eval(n.b, v));
    case Op::kLe: {
      const double l = Eval(n.a, v), r = Eval(n.b, v);
      if (options_.semantics == SpecSemantics::kStl) return r - l;
      return std::max(r - l, l == r ? options_.delta : 0.0);
    }
    case Op::kGe: {
      const double l = Eval(n.a, v), r = Eval(n.b, v);
      if (options_.semantics == SpecSemantics::kStl) return l - r;
      return std::max(l - r, l == r ? options_.delta : 0.0);
    }
    // NaN-propagating min/max: a NaN anywhere makes the whole spec NaN -> -inf below.
    case Op::kAnd: {
      const double a = Eval(n.a, v), b = Eval(n.b, v);
      return (std::isnan(a) || std::isnan(b)) ? std::numeric_limits<double>::quiet_NaN() : std::min(a, b);
    }
    case Op::kOr: {
      const double a = Eval(n.a, v), b = Eval(n.b, v);
      return (std::isnan(a) || std::isnan(b)) ? std::numeric_limits<double>::quiet_NaN() : std::max(a, b);
    }
    case Op::kAndN: {
      double m = std::numeric_limits<double>::infinity();
      bool nan = false;
      for (int k = n.a; k < n.a + n.b; ++k) {
        const double c = Eval(children_[k], v);
        nan = nan || std::isnan(c);
        m = c < m ? c : m;
      }
      return nan ? std::numeric_limits<double>::quiet_NaN() : m;
    }
    case Op::kOrN: {
      double m = -std::numeric_limits<double>::infinity();
      bool nan = false;
      for (int k = n.a; k < n.a + n.b; ++k) {
        const double c = Eval(children_[k], v);
        nan = nan || std::isnan(c);
        m = c > m ? c : m;
      }
      return nan ? std::numeric_limits<double>::quiet_NaN() : m;
    }
    case Op::kVarLtConst:
      return n.value - v[n.var];
    case Op::kVarGtConst:
      return v[n.var] - n.value;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

namespace {

/// coeffs . vars + constant, or not affine.
struct AffineTerm {
  std::vector<double> coeffs;
  double constant = 0.0;
  bool IsConstant() const {
    for (double c : coeffs) {
      if (c != 0.0) return false;
    }
    return true;
  }
};

AffineTerm Combine(const AffineTerm& a, const AffineTerm& b, double sign_b) {
  AffineTerm r = a;
  for (size_t i = 0; i < r.coeffs.size(); ++i) r.coeffs[i] += sign_b * b.coeffs[i];
  r.constant += sign_b * b.constant;
  return r;
}

AffineTerm Scale(AffineTerm a, double factor) {
  for (double& c : a.coeffs) c *= factor;
  a.constant *= factor;
  return a;
}

}  // namespace

std::optional<std::vector<AffinePredicate>> Spec::AffineConjunction() const {
  const size_t nv = static_cast<size_t>(num_variables_);
  // Affine form of a term node, or nullopt.
  std::function<std::optional<AffineTerm>(int)> term = [&](int index) -> std::optional<AffineTerm> {
    const Node& n = nodes_[static_cast<size_t>(index)];
    switch (n.op) {
      case Op::kConst:
        return AffineTerm{std::vector<double>(nv, 0.0), n.value};
      case Op::kVar: {
        AffineTerm t{std::vector<double>(nv, 0.0), 0.0};
        t.coeffs[static_cast<size_t>(n.var)] = 1.0;
        return t;
      }
      case Op::kNeg: {
        auto a = term(n.a);
        if (!a) return std::nullopt;
        return Scale(*a, -1.0);
      }
      case Op::kAdd:
      case Op::kSub: {
        auto a = term(n.a), b = term(n.b);
        if (!a || !b) return std::nullopt;
        return Combine(*a, *b, n.op == Op::kAdd ? 1.0 : -1.0);
      }
      case Op::kMul: {
        auto a = term(n.a), b = term(n.b);
        if (!a || !b) return std::nullopt;
        if (a->IsConstant()) return Scale(*b, a->constant);
        if (b->IsConstant()) return Scale(*a, b->constant);
        return std::nullopt;
      }
      case Op::kDiv: {
        auto a = term(n.a), b = term(n.b);
        if (!a || !b || !b->IsConstant() || b->constant == 0.0) return std::nullopt;
        return Scale(*a, 1.0 / b->constant);
      }
      default:
        return std::nullopt;
    }
  };
  std::vector<AffinePredicate> out;
  const bool stl = options_.semantics == SpecSemantics::kStl;
  // Appends small < large (strict or not); `small` may be abs(affine).
  const auto add_less = [&](int small, int large, bool strict) -> bool {
    auto rhs = term(large);
    if (!rhs) return false;
    const Node& s = nodes_[static_cast<size_t>(small)];
    std::vector<AffineTerm> lhs;
    if (s.op == Op::kAbs) {
      auto inner = term(s.a);
      if (!inner) return false;
      lhs = {*inner, Scale(*inner, -1.0)};
    } else {
      auto t = term(small);
      if (!t) return false;
      lhs = {*t};
    }
    for (const AffineTerm& l : lhs) {
      const AffineTerm d = Combine(l, *rhs, -1.0);  // d . vars + d.constant < 0
      out.push_back({d.coeffs, -d.constant, strict});
    }
    return true;
  };
  std::function<bool(int)> conj = [&](int index) -> bool {
    const Node& n = nodes_[static_cast<size_t>(index)];
    switch (n.op) {
      case Op::kAndN:
        for (int k = n.a; k < n.a + n.b; ++k) {
          if (!conj(children_[static_cast<size_t>(k)])) return false;
        }
        return true;
      case Op::kAnd:
        return conj(n.a) && conj(n.b);
      case Op::kVarLtConst:
      case Op::kVarGtConst: {
        std::vector<double> c(nv, 0.0);
        const double sign = n.op == Op::kVarLtConst ? 1.0 : -1.0;
        c[static_cast<size_t>(n.var)] = sign;
        out.push_back({std::move(c), sign * n.value, true});
        return true;
      }
      case Op::kLt:
        return add_less(n.a, n.b, true);
      case Op::kGt:
        return add_less(n.b, n.a, true);
      // Under the paper's semantics t <= t' holds at equality; under STL's it scores t' - t.
      case Op::kLe:
        return add_less(n.a, n.b, stl);
      case Op::kGe:
        return add_less(n.b, n.a, stl);
      default:
        return false;
    }
  };
  if (!conj(root_)) return std::nullopt;
  return out;
}

double Spec::Robustness(std::span<const double> vars) const {
  ADVSHIELD_CHECK(static_cast<int>(vars.size()) == num_variables_, "variable vector size mismatch");
  const double r = Eval(root_, vars.data());
  return std::isnan(r) ? -std::numeric_limits<double>::infinity() : r;
}

}  // namespace advshield
