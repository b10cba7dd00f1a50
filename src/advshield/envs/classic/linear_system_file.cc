#include "advshield/envs/classic/linear_system_file.h"

#include <fmt/format.h>

#include <cmath>
#include <set>

#include "advshield/core/error.h"
#include "advshield/envs/classic/linear_env.h"
#include "advshield/io/files.h"
#include "advshield/io/yaml_map.h"

namespace advshield {

namespace {

/// Reads the file's keys with the names of the file and the key in every error.
class SystemReader {
 public:
  SystemReader(const YAML::Node& root, std::string where) : map_(root, where), where_(std::move(where)) {}

  StrictMap& map() { return map_; }

  /// A matrix written as a list of `rows` rows of `cols` numbers (cols < 0: any, but equal).
  Mat Matrix(const std::string& key, Eigen::Index rows, Eigen::Index cols) {
    const YAML::Node n = map_.Raw(key);
    if (!n) Fail(key, "is required: a list of rows, e.g. [[1, 0.1], [0, 1]]");
    if (!n.IsSequence() || n.size() == 0) Fail(key, "must be a non-empty list of rows, e.g. [[1, 0.1], [0, 1]]");
    if (rows >= 0 && static_cast<Eigen::Index>(n.size()) != rows) {
      Fail(key, fmt::format("has {} rows; it needs {} (one per state)", n.size(), rows));
    }
    Mat out;
    for (size_t r = 0; r < n.size(); ++r) {
      const std::vector<double> row = Numbers(n[r], fmt::format("{} row {}", key, r + 1));
      if (r == 0) {
        if (cols >= 0 && static_cast<Eigen::Index>(row.size()) != cols) {
          Fail(key, fmt::format("rows have {} entries; they need {}", row.size(), cols));
        }
        out.resize(static_cast<Eigen::Index>(n.size()), static_cast<Eigen::Index>(row.size()));
      } else if (static_cast<Eigen::Index>(row.size()) != out.cols()) {
        Fail(key, fmt::format("row {} has {} entries, row 1 has {}; every row needs the same length", r + 1, row.size(),
                              out.cols()));
      }
      for (size_t c = 0; c < row.size(); ++c) out(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = row[c];
    }
    return out;
  }

  /// A vector of `size` numbers; a single number stands for `size` copies of it. Absent:
  /// `fallback` if it is given (non-empty), otherwise an error.
  Vec Vector(StrictMap& m, const std::string& key, Eigen::Index size, const Vec& fallback = {}) {
    const YAML::Node n = m.Raw(key);
    const std::string name = m.Where() == where_ ? key : m.Where().substr(where_.size() + 2) + "." + key;
    if (!n || n.IsNull()) {
      if (fallback.size() != 0) return fallback;
      Fail(name, fmt::format("is required: {} numbers (or one number for all)", size));
    }
    Vec out(size);
    if (n.IsScalar()) {
      out.setConstant(Number(n, name));
      return out;
    }
    const std::vector<double> v = Numbers(n, name);
    if (static_cast<Eigen::Index>(v.size()) != size) {
      Fail(name, fmt::format("has {} numbers; it needs {} (or one number for all)", v.size(), size));
    }
    for (Eigen::Index i = 0; i < size; ++i) out[i] = v[static_cast<size_t>(i)];
    return out;
  }

  /// A box {low, high} of dimension `size` with low < high (or <= when `closed`).
  Box ReadBox(const std::string& key, Eigen::Index size, bool closed) {
    if (!map_.Has(key)) Fail(key, "is required: {low: [...], high: [...]} (or one number each)");
    StrictMap b = map_.Map(key);
    Box box{Vector(b, "low", size), Vector(b, "high", size)};
    b.Finish();
    for (Eigen::Index i = 0; i < size; ++i) {
      if (closed ? !(box.low[i] <= box.high[i]) : !(box.low[i] < box.high[i])) {
        Fail(key, fmt::format("entry {} has low {} and high {}; low must be {} high", i + 1, box.low[i], box.high[i],
                              closed ? "<=" : "<"));
      }
    }
    return box;
  }

  /// A list of `size` identifiers (names the spec can use), or `fallback` when absent.
  Names NameList(const std::string& key, size_t size, const Names& fallback) {
    Names names = map_.Strings(key, fallback);
    if (names.size() != size) Fail(key, fmt::format("has {} names; it needs {}", names.size(), size));
    std::set<std::string> seen;
    for (const auto& s : names) {
      const bool ident = !s.empty() && (std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_') &&
                         std::all_of(s.begin(), s.end(),
                                     [](char ch) { return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_'; });
      if (!ident) Fail(key, fmt::format("name '{}' is not an identifier (letters, digits, _; not first a digit)", s));
      if (!seen.insert(s).second) Fail(key, fmt::format("name '{}' appears twice", s));
    }
    return names;
  }

  [[noreturn]] void Fail(const std::string& key, const std::string& what) const {
    ThrowInput("{}: '{}' {}", where_, key, what);
  }

 private:
  double Number(const YAML::Node& n, const std::string& name) const {
    double v = 0.0;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      Fail(name, fmt::format("must hold numbers; got '{}'", n.IsScalar() ? n.as<std::string>() : "a list/map"));
    }
    if (!std::isfinite(v)) Fail(name, "must hold finite numbers");
    return v;
  }
  std::vector<double> Numbers(const YAML::Node& n, const std::string& name) const {
    if (!n.IsSequence()) Fail(name, "must be a list of numbers, e.g. [0.1, 0.2]");
    std::vector<double> out;
    for (const auto& item : n) out.push_back(Number(item, name));
    return out;
  }

  StrictMap map_;
  std::string where_;
};

Names DefaultNames(const char* prefix, size_t size) {
  Names out;
  for (size_t i = 0; i < size; ++i) out.push_back(fmt::format("{}{}", prefix, i));
  return out;
}

}  // namespace

std::unique_ptr<Env> ParseLinearSystem(const std::string& text, const std::string& where) {
  SystemReader r(ParseYaml(text, where), where);
  StrictMap& m = r.map();
  const std::string kind = m.String("kind", "");
  if (kind != "linear") r.Fail("kind", fmt::format("is '{}'; a system file starts with 'kind: linear'", kind));
  EnvSpec spec;
  spec.name = m.String("name", "");
  if (spec.name.empty()) r.Fail("name", "is required: the system's name (used in file attributes and reports)");
  spec.description = m.String("description", "user-defined linear system from " + where);
  spec.notes = "defined by " + where;

  LinearSystem s;
  const std::string time = m.String("time", "");
  if (time != "discrete" && time != "continuous") {
    r.Fail("time", fmt::format("is '{}'; use discrete (x+ = A x + B u + c) or continuous (x+ = x + dt (A x + B u + "
                               "c), Euler)",
                               time));
  }
  s.continuous = time == "continuous";
  s.dt = m.Double("dt", 0.0);
  if (!(s.dt > 0.0)) r.Fail("dt", "is required and must be > 0 (seconds per step)");
  s.A = r.Matrix("A", -1, -1);
  const Eigen::Index n = s.A.rows();
  if (s.A.cols() != n) r.Fail("A", fmt::format("is {} x {}; it must be square (n x n)", n, s.A.cols()));
  s.B = r.Matrix("B", n, -1);
  const Eigen::Index nu = s.B.cols();
  if (m.Has("c")) s.offset = r.Vector(m, "c", n);
  spec.state_names = r.NameList("state_names", static_cast<size_t>(n), DefaultNames("x", static_cast<size_t>(n)));
  spec.action_names = r.NameList("action_names", static_cast<size_t>(nu), DefaultNames("u", static_cast<size_t>(nu)));

  spec.action_bounds = r.ReadBox("action_bounds", nu, true);
  const std::string clip = m.String("action_clip", "each");
  if (clip != "each" && clip != "all") {
    r.Fail("action_clip", fmt::format("is '{}'; use each (component-wise) or all (VRL's rule: clip only when every "
                                      "component is beyond the same bound)",
                                      clip));
  }
  s.clip = clip == "each" ? ActionClip::kEachComponent : ActionClip::kAllComponents;
  spec.initial_set = r.ReadBox("initial_set", n, true);
  s.safe_set = r.ReadBox("safe_set", n, false);
  const int64_t horizon = m.Int("horizon", 0);
  if (horizon < 1) r.Fail("horizon", "is required and must be >= 1 (steps per trajectory)");
  spec.horizon = static_cast<int>(horizon);

  {
    StrictMap cost = m.Map("cost");
    s.q_diag = r.Vector(cost, "q", n, Vec::Ones(n));
    s.r_diag = r.Vector(cost, "r", nu, Vec::Zero(nu));
    s.bad_reward = cost.Double("unsafe_reward", -900.0);
    cost.Finish();
    for (Eigen::Index i = 0; i < n; ++i) {
      if (s.q_diag[i] < 0.0) r.Fail("cost.q", "must be >= 0");
    }
    for (Eigen::Index j = 0; j < nu; ++j) {
      if (s.r_diag[j] < 0.0) r.Fail("cost.r", "must be >= 0");
    }
  }
  if (m.Has("equilibrium")) {
    StrictMap eq = m.Map("equilibrium");
    s.equilibrium_x = r.Vector(eq, "state", n);
    s.equilibrium_u = r.Vector(eq, "action", nu, Vec::Zero(nu));
    eq.Finish();
    // A x* + B u* + c = 0 (continuous) or = x* (discrete).
    Vec residual = s.A * s.equilibrium_x + s.B * s.equilibrium_u;
    if (s.offset.size() != 0) residual += s.offset;
    if (!s.continuous) residual -= s.equilibrium_x;
    const double scale = 1.0 + s.A.cwiseAbs().maxCoeff() * s.equilibrium_x.cwiseAbs().maxCoeff() +
                         s.B.cwiseAbs().maxCoeff() * s.equilibrium_u.cwiseAbs().maxCoeff();
    if (residual.cwiseAbs().maxCoeff() > 1e-9 * scale) {
      r.Fail("equilibrium",
             fmt::format("is not an equilibrium: the {} residual is {:.3g} (it must be 0); fix the "
                         "state or action",
                         s.continuous ? "A x + B u + c" : "A x + B u + c - x", residual.cwiseAbs().maxCoeff()));
    }
  }
  const std::string spec_text = m.String("spec", "");
  m.Finish();

  spec.definition_hash = HexDigest(HashBytes(text));
  FillLinearSpec(spec, s);
  if (!spec_text.empty()) spec.default_spec = spec_text;
  return std::make_unique<LinearEnv>(std::make_shared<const EnvSpec>(std::move(spec)),
                                     std::make_shared<const LinearSystem>(std::move(s)));
}

}  // namespace advshield
