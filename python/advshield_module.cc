// The Python module `advshield` (docs/python.md): the library's envs, specs, policies,
// rollouts, attacks and pipeline with numpy arrays in and out. Long calls release the GIL;
// results equal the command line's for the same seed (tests/python/test_module.py).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "advshield/attack/attack.h"
#include "advshield/attack/attack_runner.h"
#include "advshield/ceiling/ceiling.h"
#include "advshield/core/error.h"
#include "advshield/envs/classic/linear_env.h"
#include "advshield/envs/registry.h"
#include "advshield/eval/eval_json.h"
#include "advshield/eval/evaluate.h"
#include "advshield/fallback/mpc_policy.h"
#include "advshield/io/files.h"
#include "advshield/io/yaml_map.h"
#include "advshield/io/yaml_schema.h"
#include "advshield/pipeline/config.h"
#include "advshield/pipeline/pipeline.h"
#include "advshield/policy/policy.h"
#include "advshield/rollout/rollout.h"
#include "advshield/shield/detector.h"
#include "advshield/shield/shield_policy.h"
#include "advshield/spec/spec.h"
#ifdef ADVSHIELD_HAVE_TORCH
#include "advshield/pipeline/torch_learners.h"
#endif

namespace py = pybind11;

namespace advshield {
namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

Array ToArray(std::span<const double> v) {
  Array a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}
Array ToArray(const Vec& v) { return ToArray(std::span<const double>(v.data(), static_cast<size_t>(v.size()))); }

std::span<const double> AsSpan(const Array& a, py::ssize_t expected, const char* what) {
  if (a.ndim() != 1 || a.shape(0) != expected) {
    ThrowInput("{} must be a 1-D array of {} values, got shape ({})", what, expected,
               a.ndim() == 1 ? std::to_string(a.shape(0)) : fmt::format("{}-D", a.ndim()));
  }
  return {a.data(), static_cast<size_t>(expected)};
}

/// An env with its scratch buffers (Python owns one per object; not shared between threads).
struct PyEnv {
  std::unique_ptr<Env> env;
  std::vector<double> obs, state, vars;
  explicit PyEnv(std::unique_ptr<Env> e)
      : env(std::move(e)),
        obs(static_cast<size_t>(env->Spec().ObsDim())),
        state(static_cast<size_t>(env->Spec().StateDim())),
        vars(env->Spec().variables.size()) {}
  const EnvSpec& Spec() const { return env->Spec(); }
  Array Observe() {
    env->Observe(obs);
    return ToArray(obs);
  }
};

/// A spec parsed for one env's variables.
struct PySpec {
  Spec spec;
  Names variables;
};

PySpec MakeSpec(const PyEnv& e, const std::string& text, double delta, const std::string& semantics) {
  SpecOptions o;
  o.delta = delta;
  if (semantics == "paper") {
    o.semantics = SpecSemantics::kPaper;
  } else if (semantics == "stl") {
    o.semantics = SpecSemantics::kStl;
  } else {
    ThrowInput("semantics '{}' is not accepted; use paper or stl", semantics);
  }
  return {Spec::Parse(e.Spec().SpecText(text.empty() ? e.Spec().default_spec : text), e.Spec().variables, o),
          e.Spec().variables};
}

const Spec& SpecOrDefault(const PyEnv& e, const PySpec* given, std::optional<PySpec>& holder) {
  if (given != nullptr) {
    if (given->variables != e.Spec().variables)
      ThrowInput("the spec was made for another env than '{}'", e.Spec().name);
    return given->spec;
  }
  holder = MakeSpec(e, "", 1.0, "paper");
  return holder->spec;
}

/// A Python dict of option values as a YAML mapping, for the strict schema readers.
YAML::Node DictToYaml(const py::dict& d) {
  YAML::Node n(YAML::NodeType::Map);
  for (const auto& [k, v] : d) {
    const std::string key = py::str(k);
    if (py::isinstance<py::bool_>(v)) {
      n[key] = v.cast<bool>();
    } else if (py::isinstance<py::int_>(v)) {
      n[key] = v.cast<int64_t>();
    } else if (py::isinstance<py::float_>(v)) {
      n[key] = v.cast<double>();
    } else if (py::isinstance<py::str>(v)) {
      n[key] = v.cast<std::string>();
    } else {
      ThrowInput("option '{}': give a bool, int, float or str, not {}", key, std::string(py::str(v.get_type())));
    }
  }
  return n;
}

py::dict RolloutsDict(const std::vector<EpisodeResult>& results, int state_dim) {
  const auto n = static_cast<py::ssize_t>(results.size());
  Array ret(n), rob(n);
  py::array_t<bool> safe(n), diverged(n);
  py::array_t<int64_t> steps(n), first(n);
  Array final_state({n, static_cast<py::ssize_t>(state_dim)});
  for (py::ssize_t i = 0; i < n; ++i) {
    const EpisodeResult& r = results[static_cast<size_t>(i)];
    ret.mutable_at(i) = r.ret;
    rob.mutable_at(i) = r.min_robustness;
    safe.mutable_at(i) = r.safe;
    diverged.mutable_at(i) = r.diverged;
    steps.mutable_at(i) = r.steps;
    first.mutable_at(i) = r.first_violation;
    for (int j = 0; j < state_dim; ++j) final_state.mutable_at(i, j) = r.final_state[j];
  }
  py::dict d;
  d["return"] = ret;
  d["min_robustness"] = rob;
  d["safe"] = safe;
  d["diverged"] = diverged;
  d["steps"] = steps;
  d["first_violation"] = first;
  d["final_state"] = final_state;
  return d;
}

/// A Python callable as a Policy. Each call takes the GIL, so episodes on several threads take
/// turns in Python; an exception in the callable becomes an InputError carrying its message.
/// Batched, fn maps a (k, obs_dim) array to (k, action_dim) and rollouts and the random attack
/// call it once per step for blocks of episodes (Policy::BatchesAcrossEpisodes).
class CallablePolicy final : public Policy {
 public:
  CallablePolicy(py::function fn, int obs_dim, int action_dim, std::string name, bool batched)
      : fn_(std::move(fn)), n_(obs_dim), m_(action_dim), name_(std::move(name)), batched_(batched) {}
  ~CallablePolicy() override {
    py::gil_scoped_acquire locked;
    fn_ = py::function();
  }
  int ObsDim() const override { return n_; }
  int ActionDim() const override { return m_; }
  std::string Describe() const override { return name_; }
  bool BatchesAcrossEpisodes() const override { return batched_; }
  void Act(std::span<const double> obs, std::span<double> action, ActContext& ctx) const override {
    if (batched_) {
      const Mat o = Eigen::Map<const Mat>(obs.data(), n_, 1);
      Mat a;
      ActContext* const one[] = {&ctx};
      ActBatch(o, a, one);
      std::copy(a.data(), a.data() + m_, action.begin());
      return;
    }
    py::gil_scoped_acquire locked;
    try {
      const Array a = fn_(ToArray(obs));
      const std::span<const double> got = AsSpan(a, m_, "the callable's action");
      std::copy(got.begin(), got.end(), action.begin());
    } catch (py::error_already_set& e) {
      ThrowInput("the policy callable '{}' raised: {}", name_, e.what());
    }
  }
  void ActBatch(const Mat& obs, Mat& actions, std::span<ActContext* const> contexts) const override {
    if (!batched_) return Policy::ActBatch(obs, actions, contexts);
    const py::ssize_t k = obs.cols();
    actions.resize(m_, k);
    py::gil_scoped_acquire locked;
    try {
      // obs is obs_dim x k column-major: the bytes of a (k, obs_dim) C-order array.
      Array in({k, static_cast<py::ssize_t>(n_)});
      std::copy(obs.data(), obs.data() + obs.size(), in.mutable_data());
      const Array a = fn_(in);
      if (a.ndim() != 2 || a.shape(0) != k || a.shape(1) != m_) {
        ThrowInput("the batched policy callable '{}' must return an array of shape ({}, {}), got {}", name_, k, m_,
                   a.ndim() == 2 ? fmt::format("({}, {})", a.shape(0), a.shape(1)) : fmt::format("{}-D", a.ndim()));
      }
      std::copy(a.data(), a.data() + a.size(), actions.data());
    } catch (py::error_already_set& e) {
      ThrowInput("the policy callable '{}' raised: {}", name_, e.what());
    }
  }

 private:
  py::function fn_;
  int n_, m_;
  std::string name_;
  bool batched_;
};

}  // namespace
}  // namespace advshield

PYBIND11_MODULE(advshield, m) {
  using namespace advshield;  // NOLINT(google-build-using-namespace): the module's one scope
  m.doc() =
      "advshield: natural adversarial states of learning-enabled controllers, their recoverability, and shields "
      "against them (docs/python.md).";
  m.attr("__version__") = ADVSHIELD_VERSION;
  py::register_exception<InputError>(m, "InputError", PyExc_ValueError);

  py::class_<SimState>(m, "SimState", "An exact simulator snapshot (Env.save / Env.restore).");

  py::class_<PyEnv>(m, "Env", "One simulator instance (make with advshield.make_env).")
      .def_property_readonly("name", [](const PyEnv& e) { return e.Spec().name; })
      .def_property_readonly("description", [](const PyEnv& e) { return e.Spec().description; })
      .def_property_readonly("obs_dim", [](const PyEnv& e) { return e.Spec().ObsDim(); })
      .def_property_readonly("action_dim", [](const PyEnv& e) { return e.Spec().ActionDim(); })
      .def_property_readonly("state_dim", [](const PyEnv& e) { return e.Spec().StateDim(); })
      .def_property_readonly("horizon", [](const PyEnv& e) { return e.Spec().horizon; })
      .def_property_readonly("obs_names", [](const PyEnv& e) { return e.Spec().obs_names; })
      .def_property_readonly("state_names", [](const PyEnv& e) { return e.Spec().state_names; })
      .def_property_readonly("action_names", [](const PyEnv& e) { return e.Spec().action_names; })
      .def_property_readonly("variables", [](const PyEnv& e) { return e.Spec().variables; })
      .def_property_readonly("default_spec", [](const PyEnv& e) { return e.Spec().default_spec; })
      .def_property_readonly("default_filter", [](const PyEnv& e) { return e.Spec().default_filter; })
      .def_property_readonly("action_low", [](const PyEnv& e) { return ToArray(e.Spec().action_bounds.low); })
      .def_property_readonly("action_high", [](const PyEnv& e) { return ToArray(e.Spec().action_bounds.high); })
      .def(
          "reset",
          [](PyEnv& e, uint64_t seed) {
            e.env->Reset(seed);
            return e.Observe();
          },
          py::arg("seed"), "Draws an initial state from the env's initial set with `seed`; returns the observation.")
      .def(
          "step",
          [](PyEnv& e, const Array& action) {
            const StepResult r = e.env->Step(AsSpan(action, e.Spec().ActionDim(), "action"));
            return py::make_tuple(e.Observe(), r.reward, r.terminated, r.diverged);
          },
          py::arg("action"), "Applies one action; returns (obs, reward, terminated, diverged).")
      .def("observe", &PyEnv::Observe, "The current observation.")
      .def_property(
          "state",
          [](PyEnv& e) {
            e.env->GetState(e.state);
            return ToArray(e.state);
          },
          [](PyEnv& e, const Array& s) { e.env->SetState(AsSpan(s, e.Spec().StateDim(), "state")); },
          "The state vector (state_names); setting it moves the simulator there.")
      .def(
          "values",
          [](PyEnv& e) {
            e.env->Variables(e.vars);
            py::dict d;
            for (size_t i = 0; i < e.vars.size(); ++i) d[py::str(e.Spec().variables[i])] = e.vars[i];
            return d;
          },
          "The spec variables' current values, by name.")
      .def(
          "save",
          [](const PyEnv& e) {
            SimState s;
            e.env->Save(s);
            return s;
          },
          "An exact snapshot; restore() replays bit for bit.")
      .def(
          "restore", [](PyEnv& e, const SimState& s) { e.env->Restore(s); }, py::arg("snapshot"))
      .def(
          "linear_model",
          [](const PyEnv& e) {
            const auto* linear = dynamic_cast<const LinearEnv*>(e.env.get());
            if (linear == nullptr) ThrowInput("env '{}' is not a linear system", e.Spec().name);
            Mat Ad, Bd;
            linear->DiscreteModel(Ad, Bd);
            const auto rows = [](const Mat& x) {
              py::array_t<double> a({static_cast<py::ssize_t>(x.rows()), static_cast<py::ssize_t>(x.cols())});
              for (Eigen::Index i = 0; i < x.rows(); ++i) {
                for (Eigen::Index j = 0; j < x.cols(); ++j) a.mutable_at(i, j) = x(i, j);
              }
              return a;
            };
            py::dict d;
            d["A"] = rows(Ad);
            d["B"] = rows(Bd);
            d["c"] = ToArray(linear->DiscreteOffset());
            d["q_diag"] = ToArray(linear->System().q_diag);
            d["r_diag"] = ToArray(linear->System().r_diag);
            return d;
          },
          "Linear envs: the one-step model x+ = A x + B u + c (A, B, c) and the cost weights (q_diag, r_diag).")
      .def("__repr__", [](const PyEnv& e) { return fmt::format("<advshield.Env {}>", e.Spec().name); });

  m.def(
      "make_env",
      [](const std::string& name, const std::map<std::string, std::string>& options) {
        return PyEnv(MakeEnv(name, options));
      },
      py::arg("name"), py::arg("options") = std::map<std::string, std::string>{},
      "The env `name` (advshield envs lists them) with its options (e.g. {'health': 'paper'}).");

  py::class_<PySpec>(m, "Spec", "A safety specification parsed for one env's variables.")
      .def_property_readonly("text", [](const PySpec& s) { return s.spec.Text(); })
      .def(
          "robustness",
          [](const PySpec& s, PyEnv& e) {
            if (s.variables != e.Spec().variables)
              ThrowInput("the spec was made for another env than '{}'", e.Spec().name);
            e.env->Variables(e.vars);
            return s.spec.Robustness(e.vars);
          },
          py::arg("env"), "L(phi) of the env's current state (> 0: safe).");
  m.def("make_spec", &MakeSpec, py::arg("env"), py::arg("text") = "", py::arg("delta") = 1.0,
        py::arg("semantics") = "paper",
        "Parses `text` (a spec or the name of one of the env's specs; empty = the env's default, the paper's).");

  py::class_<Policy, std::shared_ptr<Policy>>(m, "Policy", "A controller o -> a.")
      .def_property_readonly("obs_dim", &Policy::ObsDim)
      .def_property_readonly("action_dim", &Policy::ActionDim)
      .def("describe", &Policy::Describe)
      .def(
          "act",
          [](const Policy& p, const Array& obs, uint64_t seed) {
            std::vector<double> a(static_cast<size_t>(p.ActionDim()));
            ActContext ctx;
            ctx.rng.Seed(seed);
            p.Act(AsSpan(obs, p.ObsDim(), "obs"), a, ctx);
            return ToArray(a);
          },
          py::arg("obs"), py::arg("seed") = 0,
          "The action for one observation (`seed` drives a stochastic policy's draw; model-based controllers such "
          "as the sampling MPC act only inside rollouts).");
  m.def(
      "load_policy",
      [](const std::string& arg, const PyEnv& e) {
        std::shared_ptr<Policy> p = ResolvePolicy(arg, *e.env);
        CheckPolicyFits(*p, e.Spec(), arg);
        return p;
      },
      py::arg("policy"), py::arg("env"),
      "A builtin of the env (e.g. 'lqr', '0.5*lqr'), 'zero', 'random', or a .policy / .pt file.");

  m.def(
      "callable_policy",
      [](py::function fn, const PyEnv& e, const std::string& name, bool batched) -> std::shared_ptr<Policy> {
        return std::make_shared<CallablePolicy>(std::move(fn), e.Spec().ObsDim(), e.Spec().ActionDim(), name, batched);
      },
      py::arg("fn"), py::arg("env"), py::arg("name") = "python callable", py::arg("batched") = false,
      "A victim (or any controller) computed in Python, usable wherever a Policy is; each call takes the GIL.\n"
      "batched=False: fn(obs) -> action, numpy 1-D arrays of the env's obs_dim and action_dim.\n"
      "batched=True: fn(obs_batch) -> actions, arrays of shape (k, obs_dim) and (k, action_dim); rollouts() and "
      "the random attack then step blocks of 64 episodes together and call fn once per step for all of them. "
      "The action must depend on the observation alone (no state kept between calls).");

  m.def(
      "rollouts",
      [](const PyEnv& e, const Policy& p, int64_t episodes, uint64_t seed, int steps, bool stop_at_violation,
         int threads, const PySpec* spec) {
        std::optional<PySpec> holder;
        const Spec& s = SpecOrDefault(e, spec, holder);
        CheckPolicyFits(p, e.Spec(), p.Describe());
        if (episodes < 1) ThrowInput("episodes {} must be at least 1", episodes);
        BatchOptions o;
        o.episodes = episodes;
        o.seed = seed;
        o.threads = threads;
        o.rollout.steps = steps;
        o.rollout.stop_at_violation = stop_at_violation;
        std::vector<EpisodeResult> r;
        {
          py::gil_scoped_release unlocked;
          r = RunEpisodes(*e.env, p, s, o);
        }
        return RolloutsDict(r, e.Spec().StateDim());
      },
      py::arg("env"), py::arg("policy"), py::arg("episodes") = 1, py::arg("seed") = 0, py::arg("steps") = -1,
      py::arg("stop_at_violation") = false, py::arg("threads") = 1, py::arg("spec") = nullptr,
      "Episodes from Reset(StreamSeed(seed, i)), as `advshield rollout`: a dict of arrays (return, "
      "min_robustness, safe, diverged, steps, first_violation, final_state). Thread-count independent.");

  m.def(
      "attack",
      [](const PyEnv& e, const Policy& p, const std::string& method, double eps, bool eps_from_initial_set,
         int64_t samples, int stride, uint64_t seed, int threads, const std::string& out, const py::dict& bo,
         const std::vector<std::string>& filter, int nominal_draws, const PySpec* spec) {
        std::optional<PySpec> holder;
        const Spec& s = SpecOrDefault(e, spec, holder);
        const EnvSpec& es = e.Spec();
        CheckPolicyFits(p, es, p.Describe());
        AttackRequest req;
        req.box = AttackBox(es, filter.empty() ? es.default_filter : filter, eps, eps_from_initial_set);
        StrictMap bo_map(DictToYaml(bo), "bo options");
        schema::ReadYaml(bo_map, req.bo);
        bo_map.Finish();
        SetAttackMethod(req, method);
        if (req.method == "bo") bo::CheckBoOptions(req.bo, "bo options");
        req.samples = samples;
        req.stride = stride;
        req.nominal_draws = nominal_draws;
        req.options.seed = seed;
        req.options.threads = threads;
        ValidateAttackRequest(req, es);
        if (!out.empty()) EnsureWritableDirectory(out);
        std::optional<AttackRun> run;
        {
          py::gil_scoped_release unlocked;
          const NominalTrajectory nominal = MakeNominal(*e.env, p, s, seed, nominal_draws);
          run = RunAttack(*e.env, p, s, nominal, req);
        }
        const AttackSet& set = run->set;
        py::dict d;
        d["method"] = set.method;
        d["evaluations"] = static_cast<int64_t>(set.evals.size());
        d["unsafe"] = set.UnsafeCount();
        d["diverged"] = set.DivergedCount();
        d["env_steps"] = set.env_steps;
        const auto n = static_cast<py::ssize_t>(set.evals.size());
        py::array_t<int64_t> k(n);
        Array rob(n);
        py::array_t<bool> unsafe(n);
        for (py::ssize_t i = 0; i < n; ++i) {
          const AttackEvaluation& ev = set.evals[static_cast<size_t>(i)];
          k.mutable_at(i) = ev.k;
          rob.mutable_at(i) = ev.robustness;
          unsafe.mutable_at(i) = ev.unsafe;
        }
        d["k"] = k;
        d["robustness"] = rob;
        d["is_unsafe"] = unsafe;
        if (!out.empty()) {
          const std::string h5 = (std::filesystem::path(out) / ("attack_" + set.method + ".h5")).string();
          SaveAttackSet(set, h5);
          d["file"] = h5;
        }
        return d;
      },
      py::arg("env"), py::arg("policy"), py::arg("method") = "random", py::arg("eps") = 0.0,
      py::arg("eps_from_initial_set") = false, py::arg("samples") = 40000, py::arg("stride") = 1, py::arg("seed") = 0,
      py::arg("threads") = 1, py::arg("out") = "", py::arg("bo") = py::dict(),
      py::arg("filter") = std::vector<std::string>{}, py::arg("nominal_draws") = 100, py::arg("spec") = nullptr,
      "A random, BO (GP-EI) or TuRBO attack on `policy` around its safe nominal trajectory, as `advshield "
      "attack`: the L-inf box of radius `eps` on the `filter` dims (default: the env's), or the initial set's "
      "half-widths (eps_from_initial_set). `bo` holds BO settings by their config names (calls, initial, ...). "
      "With `out` the attack set is written there as attack_METHOD.h5 (docs/attackset.md). Returns counts and "
      "per-evaluation arrays (k, robustness, is_unsafe).");

  m.def(
      "ceiling",
      [](const PyEnv& e, const Policy& victim, const std::string& attack, const std::string& method, int64_t max_states,
         uint64_t seed, int threads, const std::string& out, const Policy* fallback, const py::dict& options) {
        const AttackSet set = LoadAttackSet(attack);
        CheckAttackSetEnv(set, attack, e.Spec());
        const Spec spec = Spec::Parse(set.spec, e.Spec().variables);  // the attack's own spec
        CeilingOptions o;
        StrictMap map(DictToYaml(options), "ceiling options");
        schema::ReadYaml(map, o);
        map.Finish();
        o.method = method;
        o.max_states = max_states;
        o.seed = seed;
        o.threads = threads;
        schema::Validate(o, "ceiling options");
        if (!out.empty()) EnsureWritableDirectory(out);
        std::optional<CeilingResult> r;
        {
          py::gil_scoped_release unlocked;
          r = CeilingOfAttackSet(*e.env, victim, spec, set, attack, o, fallback);
        }
        const nlohmann::json j = CeilingJson(*r);
        if (!out.empty()) {
          SaveCeiling(*r, (std::filesystem::path(out) / "ceiling.h5").string());
          WriteFileAtomic((std::filesystem::path(out) / "ceiling.json").string(), j.dump(2) + "\n");
        }
        py::dict d = py::module_::import("json").attr("loads")(j.dump());
        const auto n = static_cast<py::ssize_t>(r->states.size());
        py::array_t<int64_t> index(n), k(n);
        py::list label;
        Array margin(n);
        for (py::ssize_t i = 0; i < n; ++i) {
          const CeilingState& st = r->states[static_cast<size_t>(i)];
          index.mutable_at(i) = st.eval_index;
          k.mutable_at(i) = st.k;
          label.append(RecoveryLabelName(st.label));
          margin.mutable_at(i) = st.margin;
        }
        d["eval_index"] = index;
        d["k"] = k;
        d["label"] = label;
        d["margin"] = margin;
        return d;
      },
      py::arg("env"), py::arg("policy"), py::arg("attack"), py::arg("method") = "auto", py::arg("max_states") = 0,
      py::arg("seed") = 0, py::arg("threads") = 1, py::arg("out") = "", py::arg("fallback") = nullptr,
      py::arg("options") = py::dict(),
      "The recoverability ceiling of an attack set file made with `policy` on `env`, as `advshield ceiling`: for "
      "each of its unsafe states (or a seeded sample of max_states), whether some admissible action sequence "
      "keeps the spec (exact LPs on linear envs; certified sampling, a lower bound, elsewhere; docs/ceiling.md). "
      "`fallback` is a second base controller of the sampling search; `options` holds its settings by their "
      "config names (samples, iterations, ...). Returns ceiling.json's numbers and per-state arrays (eval_index, "
      "k, label, margin); with `out` writes ceiling.h5 and ceiling.json there.");

  py::class_<Detector, std::shared_ptr<Detector>>(m, "Detector",
                                                  "An adversarial-state detector (docs/detector.md): Margin(obs) <= C "
                                                  "fires the shield.")
      .def(
          "margin", [](const Detector& d, const Array& obs) { return d.Margin(AsSpan(obs, d.ObsDim(), "obs")); },
          py::arg("obs"), "The detector's margin of one observation (low: adversarial).")
      .def(
          "fires",
          [](const Detector& d, const Array& obs, double c) { return d.Fires(AsSpan(obs, d.ObsDim(), "obs"), c); },
          py::arg("obs"), py::arg("c") = 0.0, "True if the shield hands over at threshold C.");
  m.def(
      "load_detector",
      [](const std::string& path, const PyEnv& e) -> std::shared_ptr<Detector> {
        return LoadDetector(path, &e.Spec());
      },
      py::arg("path"), py::arg("env"), "A detector file (detector.det of a run, or `advshield detector train`).");
  m.def(
      "make_mpc",
      [](const PyEnv& e, std::shared_ptr<Policy> victim, const PySpec* spec, const py::dict& options) {
        std::optional<PySpec> holder;
        const Spec& sp = SpecOrDefault(e, spec, holder);
        MpcOptions o;
        StrictMap map(DictToYaml(options), "mpc options");
        schema::ReadYaml(map, o);
        map.Finish();
        CheckPolicyFits(*victim, e.Spec(), victim->Describe());
        return std::shared_ptr<Policy>(ResolveFallbackPolicy("mpc", *e.env, sp, o, std::move(victim)));
      },
      py::arg("env"), py::arg("victim"), py::arg("spec") = nullptr, py::arg("options") = py::dict(),
      "The MPC fallback of `env` for `spec` (default: the env's): the linear MPC on a linear env with an affine "
      "spec, else the sampling MPC correcting `victim` (docs/fallbacks.md). `options` are the aux.mpc_NAME "
      "settings without the prefix (horizon, samples, plan_steps, ...). A Policy for make_shield, rollouts and "
      "attacks; it acts only inside them.");
  m.def(
      "make_shield",
      [](std::shared_ptr<Policy> victim, std::shared_ptr<Policy> fallback, std::shared_ptr<Detector> detector,
         double c) -> std::shared_ptr<Policy> {
        return std::make_shared<ShieldPolicy>(std::move(victim), std::move(fallback), std::move(detector), c);
      },
      py::arg("victim"), py::arg("fallback"), py::arg("detector"), py::arg("c") = 0.0,
      "The shield as a Policy: the fallback acts where detector.fires(obs, c), the victim elsewhere (docs/"
      "pipeline.md). Usable in rollouts and attacks like any policy.");
  m.def(
      "evaluate",
      [](const PyEnv& e, const Policy& shield_policy, const std::string& attack, int64_t episodes, int c_sweep,
         int64_t c_sweep_episodes, uint64_t seed, int threads, const std::string& out) {
        const auto* shield = dynamic_cast<const ShieldPolicy*>(&shield_policy);
        if (shield == nullptr) {
          ThrowInput("evaluate needs a shield (make_shield(victim, fallback, detector, c)); got '{}'",
                     shield_policy.Describe());
        }
        const AttackSet set = LoadAttackSet(attack);
        CheckAttackSetEnv(set, attack, e.Spec());
        const Spec spec = Spec::Parse(set.spec, e.Spec().variables);  // the attack's own spec
        ShieldEvaluationOptions budget;
        budget.episodes = episodes;
        budget.c_sweep = c_sweep;
        budget.c_sweep_episodes = c_sweep_episodes;
        if (!out.empty()) EnsureWritableDirectory(out);
        std::optional<ShieldEvaluation> r;
        {
          py::gil_scoped_release unlocked;
          r = EvaluateShieldOnAttackSet(*e.env, spec, *shield, set, "the shield's detector", budget, seed, threads);
        }
        const nlohmann::json j = EvaluationJson(r->defense, r->original, r->shielded, r->sweep);
        if (!out.empty()) WriteFileAtomic((std::filesystem::path(out) / "evaluation.json").string(), j.dump(2) + "\n");
        return py::module_::import("json").attr("loads")(j.dump());
      },
      py::arg("env"), py::arg("shield"), py::arg("attack"), py::arg("episodes") = 1000, py::arg("c_sweep") = 10,
      py::arg("c_sweep_episodes") = 1000, py::arg("seed") = 0, py::arg("threads") = 0, py::arg("out") = "",
      "The shield's evaluation against a BO attack set file (`advshield evaluate`, docs/pipeline.md): defense "
      "success on every unsafe evaluation, victim and shield performance on the same `episodes` starts, and "
      "the C sweep over the detector's training margins (c_sweep values; 0 = none). Returns evaluation.json as a "
      "dict (and writes it into `out` when given).");

  m.def(
      "run",
      [](const std::string& config, const std::string& out, int threads, bool force, const std::string& stop_after) {
        RunConfig cfg = LoadRunConfig(config);
        if (threads >= 0) cfg.threads = threads;
        PipelineOptions o;
        o.quiet = true;
        o.force = force;
        o.stop_after = stop_after;
#ifdef ADVSHIELD_HAVE_TORCH
        o.learners = TorchLearners();
#endif
        {
          py::gil_scoped_release unlocked;
          RunPipeline(cfg, out, o);
        }
        const std::string metrics = (std::filesystem::path(out) / "metrics.json").string();
        if (!std::filesystem::exists(metrics)) return py::object(py::none());
        return py::module_::import("json").attr("loads")(ReadFile(metrics));
      },
      py::arg("config"), py::arg("out"), py::arg("threads") = -1, py::arg("force") = false, py::arg("stop_after") = "",
      "Runs (or resumes) the pipeline of a config file into `out`, as `advshield run`; returns metrics.json as a "
      "dict (None when stopped before the report).");
}
