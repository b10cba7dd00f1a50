// Tolerant reading of a run's metrics.json (schema: docs/run-directory.md). Absent sections
// or keys read as std::nullopt (a run that disabled a stage); present values of the wrong
// type are bad input (InputError naming the file and the key).
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace advshield::report {

/// A rate object {"count", "total", "rate", "ci95": [lo, hi]} (95% Clopper-Pearson).
/// Readers fill `rate` from count/total and the interval by Clopper-Pearson when absent.
struct RateValue {
  double rate = 0.0;   ///< Fraction in [0, 1] (NaN when total is 0 and no rate was given).
  int64_t count = -1;  ///< -1 when the object had no count.
  int64_t total = -1;  ///< -1 when the object had no total.
  double lo = 0.0;     ///< Interval low end; NaN when unknown.
  double hi = 0.0;     ///< Interval high end; NaN when unknown.
  /// The object's other keys (e.g. the defense's "interventions" and "steps"), kept verbatim.
  nlohmann::json extra = nlohmann::json::object();
  /// True when count and total are known.
  bool HasCounts() const { return count >= 0 && total >= 0; }
  /// True when the interval is known.
  bool HasInterval() const;
};

/// Reads the metrics.json at `path`: InputError naming the file when it cannot be read, is
/// not JSON, is not an object, or lacks the "system" section.
nlohmann::json ReadMetricsFile(const std::string& path);

// ---- The typed metrics.json (docs/run-directory.md "metrics.json") ----
//
// Each section is a struct of the keys the schema names; `extra` keeps the section's other
// keys (a module's own details, such as the detector's settings or the aux trainer's curve)
// and any key whose value is null, verbatim, so that reading and writing a file loses
// nothing. Absent keys are empty optionals; absent sections are empty optionals.

/// The version of the metrics.json schema that MetricsToJson writes ("schema_version").
/// 0 is a file from before the key existed (read the same way).
inline constexpr int kMetricsSchemaVersion = 1;

/// "run": which run produced the file.
struct RunInfo {
  std::optional<std::string> name, config_hash, version;
  std::optional<std::string> started;  ///< ISO 8601 UTC.
  std::optional<uint64_t> seed;
  std::optional<double> wall_seconds;  ///< Sum over the stages of the run that made each file (s).
  nlohmann::json extra = nlohmann::json::object();
};

/// "system": the env, the victim and the attacked box.
struct SystemInfo {
  std::optional<std::string> env, victim, victim_description, spec;
  std::optional<int64_t> obs_dim, state_dim, horizon;  ///< horizon: T (steps).
  bool eps_initial_set = false;                        ///< eps is "*": the benchmark's initial-state box.
  std::optional<double> eps;                           ///< The L-inf radius when a number.
  std::optional<std::vector<std::string>> filter;      ///< Attacked dims.
  std::optional<std::vector<double>> radius;           ///< Per attacked dim.
  std::optional<double> nominal_margin;                ///< min L(phi) along the nominal trajectory.
  nlohmann::json extra = nlohmann::json::object();
};

/// "attacks.<kind>": an attack's unsafe rate and cost.
struct AttackMetrics {
  RateValue unsafe;  ///< Unsafe evaluations / evaluations (the section itself is the rate object).
  std::optional<int64_t> env_steps, diverged, unsafe_at_start, start_unsafe_rejected, attacked_states;
  std::optional<double> wall_seconds, cpu_seconds;
  nlohmann::json extra = nlohmann::json::object();
};

/// "detector.test" (or "detector.held_out", as `advshield detector train` names it).
struct HeldOutMetrics {
  std::optional<int64_t> n, tp, tn;
  std::optional<double> accuracy, auc, threshold;
  std::optional<RateValue> tpr, fpr;
  nlohmann::json extra = nlohmann::json::object();
};

/// "detector": the trained detector.
struct DetectorMetrics {
  std::optional<std::string> kind;
  std::optional<int64_t> train_size, train_rows, train_unsafe, test_unsafe, test_rows;
  std::optional<HeldOutMetrics> test, held_out;
  std::optional<double> threshold;                                      ///< C.
  std::optional<std::vector<double>> margin_range, train_margin_range;  ///< [l, h] of the C sweep.
  std::optional<double> wall_seconds;
  nlohmann::json extra = nlohmann::json::object();
  /// The held-out metrics under either name ("test" first); null when neither.
  const HeldOutMetrics* HeldOut() const { return test ? &*test : held_out ? &*held_out : nullptr; }
};

/// "aux": the fallback's training.
struct AuxMetrics {
  std::optional<std::string> algo;
  std::optional<int64_t> steps, episodes;
  std::optional<double> final_mean_return, wall_seconds;
  nlohmann::json extra = nlohmann::json::object();
};

/// "performance.original" / "performance.shielded".
struct PolicyPerformance {
  std::optional<double> return_mean, return_std;
  std::optional<RateValue> safe, interventions;  ///< interventions: shielded only (steps).
  nlohmann::json extra = nlohmann::json::object();
};

/// "performance": the victim and the shield from the same starts.
struct PerformanceMetrics {
  std::optional<int64_t> episodes;
  std::optional<PolicyPerformance> original, shielded;
  std::optional<double> relative_change;  ///< (shielded - original) / |original| of the mean return.
  nlohmann::json extra = nlohmann::json::object();
};

/// One entry of "c_sweep".
struct SweepEntry {
  std::optional<double> c, return_mean, return_std;
  std::optional<RateValue> defense, interventions, safe;
  nlohmann::json extra = nlohmann::json::object();
};

/// One entry of "defense_against_ceiling.lost.states".
struct LostState {
  std::optional<int64_t> eval_index, k, steps, interventions;
  std::optional<double> margin;  ///< The ceiling's certified margin.
  nlohmann::json extra = nlohmann::json::object();
};

/// "defense_against_ceiling.lost": the recoverable states the shield lost, and who flew them.
struct LostRecoverable {
  std::optional<int64_t> count, detector_silent, fallback_failed, fallback_flew_most, victim_flew_most;
  std::optional<std::vector<LostState>> states;
  nlohmann::json extra = nlohmann::json::object();
};

/// "defense_against_ceiling".
struct DefenseAgainstCeilingMetrics {
  std::optional<RateValue> defense_of_recoverable;
  std::optional<int64_t> saved_unrecoverable, saved_unknown;
  std::optional<LostRecoverable> lost;
  nlohmann::json extra = nlohmann::json::object();
};

/// "ceiling": the recoverability ceiling (docs/ceiling.md).
struct CeilingMetrics {
  std::optional<std::string> method;
  bool window_of_attack = false;  ///< window is "attack": the attack's own rollout window.
  std::optional<int64_t> window;  ///< Steps, when a number.
  std::optional<int64_t> tested, unsafe_total, recoverable, unrecoverable, unknown, certificates_replayed_safe;
  std::optional<RateValue> ceiling;  ///< recoverable / tested.
  std::optional<bool> lower_bound;   ///< Sampling certificates only.
  std::optional<double> wall_seconds;
  nlohmann::json extra = nlohmann::json::object();
};

/// One entry of "features.sweep".
struct FeatureSweepEntry {
  std::optional<double> fraction;
  std::optional<std::vector<std::string>> kept;
  std::optional<RateValue> bo;
  nlohmann::json extra = nlohmann::json::object();
};

/// "features": forest importance of the attacked dims and the BO sweep over kept fractions.
struct FeatureMetrics {
  std::optional<std::vector<std::string>> names;
  std::optional<std::vector<double>> importance;  ///< MDI per name, sums to 1.
  std::optional<std::vector<FeatureSweepEntry>> sweep;
  nlohmann::json extra = nlohmann::json::object();
};

/// "attack_improvement": 1 - u_shielded / u_original.
struct AttackImprovementMetrics {
  std::optional<int64_t> u_original, u_shielded;
  std::optional<double> value;  ///< Empty (null in the file) when u_original is 0.
  nlohmann::json extra = nlohmann::json::object();
};

/// One stage's time ("stages.<name>").
struct StageTime {
  std::string name;
  std::optional<double> wall_seconds;
  std::optional<bool> skipped;  ///< True when this invocation reused the stage's outputs.
  nlohmann::json extra = nlohmann::json::object();
};

/// A whole metrics.json.
struct Metrics {
  int schema_version = kMetricsSchemaVersion;  ///< As read (MetricsToJson writes kMetricsSchemaVersion).
  std::optional<RunInfo> run;
  SystemInfo system;
  std::optional<std::map<std::string, AttackMetrics>> attacks;  ///< "random", "bo", "bo_shielded".
  std::optional<CeilingMetrics> ceiling;
  std::optional<DetectorMetrics> detector;
  std::optional<AuxMetrics> aux;
  std::optional<RateValue> defense;           ///< Unsafe BO states whose shielded rollout is safe.
  std::optional<std::string> defense_states;  ///< "all" or "ceiling".
  std::optional<DefenseAgainstCeilingMetrics> defense_against_ceiling;
  std::optional<AttackImprovementMetrics> attack_improvement;
  std::optional<PerformanceMetrics> performance;
  std::optional<std::vector<SweepEntry>> c_sweep;
  std::optional<FeatureMetrics> features;
  std::optional<std::vector<StageTime>> stages;  ///< In the file's order (an object's keys sort by name).
  bool stages_as_list = false;                   ///< The file gave a list of {name, ...} (older readers' form).
  std::optional<std::vector<std::string>> notes;
  nlohmann::json extra = nlohmann::json::object();  ///< Other top-level keys.
  /// attacks.<name>, or null when the run has no such attack.
  const AttackMetrics* Attack(const std::string& name) const;
};

/// The typed form of a parsed metrics.json; `source` names the file in errors. InputError
/// when it is not an object, has no "system" object, or a present value has the wrong type.
Metrics MetricsFromJson(const nlohmann::json& j, const std::string& source);
/// The file's JSON: MetricsToJson(MetricsFromJson(j)) == j for any file this schema reads,
/// plus "schema_version".
nlohmann::json MetricsToJson(const Metrics& m);
/// ReadMetricsFile + MetricsFromJson.
Metrics ReadMetrics(const std::string& path);
/// Writes MetricsToJson(m) to `path` atomically (temporary file, then rename).
void WriteMetrics(const Metrics& m, const std::string& path);

/// A read-only view of a JSON object with dotted-path accessors ("attacks.bo.count").
/// `source` (a file name) and `prefix` (the path of `node` inside the file, e.g.
/// "c_sweep[3]") only go into error messages. The node must outlive the view.
class JsonView {
 public:
  /// Views `node`; errors name `source` and keys as `prefix.key`.
  JsonView(const nlohmann::json& node, std::string source, std::string prefix = "");

  /// The value at a dotted path, or nullptr when any part is absent or null.
  const nlohmann::json* Find(std::string_view path) const;
  /// True when Find(path) is not null.
  bool Has(std::string_view path) const { return Find(path) != nullptr; }
  /// A view of the object at `path` (InputError when present but not an object).
  std::optional<JsonView> Object(std::string_view path) const;
  /// A number, or one of the strings "inf", "-inf", "nan".
  std::optional<double> Number(std::string_view path) const;
  /// An integral number (InputError when fractional).
  std::optional<int64_t> Integer(std::string_view path) const;
  /// A string.
  std::optional<std::string> String(std::string_view path) const;
  /// A boolean.
  std::optional<bool> Bool(std::string_view path) const;
  /// A rate object (InputError when count > total or counts are negative).
  std::optional<RateValue> Rate(std::string_view path) const;
  /// The viewed node itself as a rate object (InputError as for Rate).
  RateValue AsRate() const;
  /// The whole viewed node.
  const nlohmann::json& node() const { return *node_; }
  /// The name used for `path` in messages ("prefix.path").
  std::string Where(std::string_view path) const;
  /// The file name given at construction.
  const std::string& source() const { return source_; }
  /// Throws InputError "<source>: <where> is <value>, expected <expected>".
  [[noreturn]] void Fail(std::string_view path, const nlohmann::json& value, std::string_view expected) const;

 private:
  const nlohmann::json* node_;
  std::string source_;
  std::string prefix_;
};

/// A number that may be stored as the strings "inf", "-inf", "nan"; nullopt for other types.
std::optional<double> JsonToNumber(const nlohmann::json& j);

}  // namespace advshield::report
