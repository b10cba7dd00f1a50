#include "advshield/pipeline/pipeline.h"

#include <fmt/format.h>
#include <mujoco/mujoco.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>

#include "advshield/attack/attack.h"
#include "advshield/attack/attack_runner.h"
#include "advshield/ceiling/ceiling.h"
#include "advshield/core/cluster.h"
#include "advshield/core/error.h"
#include "advshield/core/progress.h"
#include "advshield/core/rng.h"
#include "advshield/core/timing.h"
#include "advshield/envs/registry.h"
#include "advshield/eval/eval_json.h"
#include "advshield/eval/evaluate.h"
#include "advshield/fallback/plan_library.h"
#include "advshield/io/files.h"
#include "advshield/io/json_schema.h"
#include "advshield/report/metrics.h"
#include "advshield/report/table.h"
#include "advshield/shield/aux_env.h"
#include "advshield/shield/detector.h"
#include "advshield/shield/shield_policy.h"

namespace advshield {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

/// Streams of the stages that draw randomness of their own (attacks all use the master seed,
/// so that the nominal trajectory replays and the shielded re-attack matches the original).
enum StageStream : uint64_t {
  kDataStream = 101,
  kDetectorStream = 102,
  kAuxStream = 103,
  kPerfStream = 104,
  kFeatureStream = 105,
  kCeilingStream = 106,
  kPlanScorerStream = 107
};

std::string Key(const std::vector<std::string>& parts) {
  std::string joined;
  for (const auto& p : parts) joined += p + '\x1f';
  return HexDigest(HashBytes(joined));
}

/// The way stage keys are made. 2: the stage's name and code version, its settings as its
/// option sets' whole serialised schemas (core/schema.h) and the keys of the stages it reads;
/// 1 (no record): hand-picked fields. A record of another format is stale (its key cannot be
/// compared).
constexpr int kKeyFormat = 2;

std::string BoxKey(const PerturbationBox& box) {
  std::string s;
  for (int j = 0; j < box.Dim(); ++j) s += fmt::format("{}={:.17g};", box.names[static_cast<size_t>(j)], box.radius[j]);
  return s;
}

std::string IsoNow() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

/// Percent label of a kept fraction in file names: 0.2 -> "20".
std::string PercentLabel(double fraction) { return fmt::format("{:g}", 100.0 * fraction); }

class Pipeline {
 public:
  Pipeline(const RunConfig& config, std::string dir, const PipelineOptions& options)
      : cfg_(config), dir_(std::move(dir)), opt_(options) {}

  void Run() {
    CheckLearnersFor(cfg_, opt_.learners, "the run config");
    EnsureWritableDirectory(dir_);
    Setup();
    const auto& stages = PipelineStages();
    if (!opt_.stop_after.empty() && std::find(stages.begin(), stages.end(), opt_.stop_after) == stages.end()) {
      ThrowInput("--stop-after {} is not a stage; stages: {}", opt_.stop_after, fmt::join(stages, ", "));
    }
    const Stopwatch total;
    for (size_t i = 0; i < Table().size(); ++i) {
      const StageEntry& e = Table()[i];
      stage_index_ = static_cast<int>(i);
      if ((this->*e.applies)()) Stage(e);
      if (e.name == opt_.stop_after) break;
    }
    manifest_["wall_seconds_last_invocation"] = total.WallSeconds();
    SaveManifest();
  }

 private:
  // ---- setup ------------------------------------------------------------------------------
  void Setup() {
    env_ = MakeEnv(cfg_.env, cfg_.env_options);
    const EnvSpec& es = env_->Spec();
    SpecOptions so;
    so.delta = cfg_.delta;
    so.semantics = cfg_.semantics == "stl" ? SpecSemantics::kStl : SpecSemantics::kPaper;
    spec_ = std::make_shared<Spec>(Spec::Parse(es.SpecText(cfg_.spec), es.variables, so));
    victim_ = ResolvePolicy(cfg_.victim, *env_);
    CheckPolicyFits(*victim_, es, cfg_.victim);
    const Names filter = cfg_.filter.empty() ? es.default_filter : cfg_.filter;
    box_ = cfg_.eps_from_initial_set ? MakeBoxFromInitialSet(es, filter) : MakeBox(es, filter, cfg_.eps);
    victim_hash_ = PolicyHash(cfg_.victim);

    const std::string config_yaml = RunConfigYaml(cfg_);
    WriteFileAtomic(Path("config.yaml"), config_yaml);
    if (fs::exists(Path("manifest.json"))) {
      try {
        manifest_ = json::parse(ReadFile(Path("manifest.json")));
      } catch (const json::exception&) {
        ThrowInput("'{}' is not JSON; delete it to rerun every stage", Path("manifest.json"));
      }
    }
    if (!manifest_.is_object()) manifest_ = json::object();
    if (!manifest_.contains("started")) manifest_["started"] = IsoNow();
    manifest_["config_hash"] = HexDigest(HashBytes(config_yaml));
    manifest_["seed"] = cfg_.seed;
    manifest_["threads"] = cfg_.threads;
    manifest_["ranks"] = cluster::Size();  // MPI ranks of the last invocation (docs/cluster.md)
    manifest_["versions"] = {
        {"advshield", ADVSHIELD_VERSION},
        {"mujoco", mj_versionString()},
        {"libtorch", opt_.learners.libtorch_version.empty() ? "none" : opt_.learners.libtorch_version},
        {"compiler", fmt::format("gcc {}.{}.{}", __GNUC__, __GNUC_MINOR__, __GNUC_PATCHLEVEL__)}};
    if (!manifest_.contains("stages")) manifest_["stages"] = json::object();

    for (const StageEntry& e : Table()) {
      if (!e.cached) continue;
      std::vector<std::string> parts = {e.name, fmt::format("v{}", e.code_version), (this->*e.settings)().dump()};
      for (const std::string& input : (this->*e.inputs)()) parts.push_back(keys_.at(input));
      keys_[e.name] = Key(parts);
    }
  }

  // ---- the stage table ------------------------------------------------------------------
 public:
  /// One stage: what it reads and how it is keyed, when it applies, what it does. Its key hashes
  /// its name, its code version, its own settings and the keys of the stages it reads, so a
  /// changed setting reruns exactly the stages downstream of it. Adding a stage is one entry
  /// here and its functions below.
  struct StageEntry {
    std::string name;
    /// Bump when a change to the code makes the stage give other outputs for the same settings
    /// and inputs (docs/pipeline.md "Code versions"): a rerun recomputes it and says why.
    int code_version;
    std::vector<std::string> (Pipeline::*inputs)() const;  ///< Stages whose keys enter this key.
    json (Pipeline::*settings)() const;                    ///< The stage's own settings.
    /// False: the stage does not apply to this run (it may add a note) and is not run.
    bool (Pipeline::*applies)();
    std::vector<std::string> (Pipeline::*run)();  ///< The work; returns the files written.
    /// False: the stage has no key and no record and runs every time (the report, made from
    /// the other stages' files).
    bool cached = true;
  };
  static const std::vector<StageEntry>& Table() {
    using P = Pipeline;
    static const std::vector<StageEntry> table = {
        {"nominal", 1, &P::NoInputs, &P::NominalSettings, &P::Always, &P::RunNominal},
        {"attack_random", 1, &P::NominalInput, &P::RandomSettings, &P::RandomApplies, &P::RunRandomAttack},
        {"attack_bo", 1, &P::NominalInput, &P::BoSettings, &P::Always, &P::RunBoAttack},
        {"ceiling", kCeilingCodeVersion, &P::BoInput, &P::CeilingSettings, &P::CeilingApplies, &P::RunCeiling},
        {"features", 1, &P::BoInput, &P::FeatureSettings, &P::FeaturesApply, &P::RunFeatures},
        {"detector_data", 1, &P::DataInputs, &P::DataSettings, &P::DefenseApplies, &P::RunDetectorData},
        {"detector", 1, &P::DetectorInputs, &P::DetectorSettings, &P::DefenseApplies, &P::RunDetector},
        {"aux", 1, &P::AuxInputs, &P::AuxSettings, &P::DefenseApplies, &P::RunAux},
        {"attack_bo_shielded", 2, &P::ShieldInputs, &P::NoSettings, &P::ReattackApplies, &P::RunShieldedAttack},
        {"evaluate", 2, &P::EvaluateInputs, &P::EvaluateSettings, &P::DefenseApplies, &P::RunEvaluate},
        {"report", 1, &P::NoInputs, &P::NoSettings, &P::Always, &P::RunReport, false},
    };
    return table;
  }

 private:
  // Inputs (the stages each stage reads).
  std::vector<std::string> NoInputs() const { return {}; }
  std::vector<std::string> NominalInput() const { return {"nominal"}; }
  std::vector<std::string> BoInput() const { return {"attack_bo"}; }
  std::vector<std::string> DataInputs() const {
    std::vector<std::string> in;
    for (const auto& d : cfg_.detector.data) in.push_back("attack_" + d);
    return in;
  }
  std::vector<std::string> DetectorInputs() const { return {"detector_data"}; }
  std::vector<std::string> AuxInputs() const { return {"detector", "attack_bo"}; }
  std::vector<std::string> ShieldInputs() const { return {"aux", "attack_bo"}; }
  std::vector<std::string> EvaluateInputs() const {
    std::vector<std::string> in = {"aux", "attack_bo"};
    if (cfg_.ceiling.enabled) in.push_back("ceiling");
    return in;
  }

  // Settings (each stage's own part of the config).
  json NoSettings() const { return json::object(); }
  json NominalSettings() const {
    json j = {{"env", cfg_.env},
              {"env_options", cfg_.env_options},
              {"victim_hash", victim_hash_},
              {"spec", spec_->Text()},
              {"delta", fmt::format("{:.17g}", cfg_.delta)},
              {"semantics", cfg_.semantics},
              {"seed", cfg_.seed},
              {"nominal_draws", cfg_.nominal_draws}};
    // A system file is keyed by its name and content, not by where it lies.
    if (const EnvSpec& es = env_->Spec(); !es.definition_hash.empty()) {
      j["env"] = es.name;
      j["env_file_hash"] = es.definition_hash;
    }
    return j;
  }
  json AttackSettings() const { return {{"box", BoxKey(box_)}, {"attack", schema::ToKeyJson(cfg_.attack)}}; }
  json RandomSettings() const {
    json j = AttackSettings();
    j["random"] = schema::ToKeyJson(cfg_.random);
    return j;
  }
  json BoSettings() const {
    json j = AttackSettings();
    j["bo"] = schema::ToKeyJson(cfg_.bo);
    return j;
  }
  json CeilingSettings() const { return schema::ToKeyJson(cfg_.ceiling.options); }
  json FeatureSettings() const {
    return {{"fractions", cfg_.features.fractions}, {"forest", schema::ToKeyJson(cfg_.features.forest)}};
  }
  json DataSettings() const {
    return {
        {"data", cfg_.detector.data}, {"max_safe", cfg_.detector.max_safe}, {"max_unsafe", cfg_.detector.max_unsafe}};
  }
  json EvaluateSettings() const { return schema::ToKeyJson(cfg_.evaluate); }
  json DetectorSettings() const {
    const auto& d = cfg_.detector;
    return {{"kind", d.kind},
            {"test_fraction", d.test_fraction},
            {"threshold", d.threshold},
            {d.kind, FitSettings(d.kind)}};
  }
  /// The detector.* settings a classifier of `kind` (the detector, the plan scorer) is fitted with.
  json FitSettings(const std::string& kind) const {
    return kind == "mlp" ? schema::ToKeyJson(cfg_.detector.mlp) : schema::ToKeyJson(cfg_.detector.forest);
  }
  /// How a plan library (the fallback or DAgger's teacher) chooses.
  json LibrarySettings() const {
    const auto& a = cfg_.aux;
    json library = {{"neighbours", a.mpc.samples}, {"lookahead", a.mpc.horizon}, {"margin", a.mpc.margin}};
    if (a.library_search.samples > 0) library["search"] = SearchSettings();
    AddPickSettings(library);
    return library;
  }
  /// When and what a library picks, each only when not the default, so runs made before they
  /// were options keep their keys.
  void AddPickSettings(json& j) const {
    const PlanSearchOptions& o = cfg_.aux.library_search;
    if (o.replan != "hand-over") j["replan"] = o.replan;
    if (o.pick != "first") j["pick"] = o.pick;
  }
  /// The search where no stored plan holds; its start only when not the default, so runs made
  /// before the start was an option keep their keys (when and what the library picks: AddPickSettings).
  json SearchSettings() const {
    json search = schema::ToJson(cfg_.aux.library_search);
    if (cfg_.aux.library_search.start == "best") search.erase("start");
    search.erase("replan");
    search.erase("pick");
    return search;
  }
  /// The aux stage's settings, with the flight limit only when there is one, so runs made before
  /// it was an option keep their keys.
  json AuxSettings() const {
    json j = FallbackSettings();
    if (cfg_.aux.flight_steps > 0) j["flight_steps"] = cfg_.aux.flight_steps;
    return j;
  }
  json FallbackSettings() const {
    const auto& a = cfg_.aux;
    if (a.policy == "mpc") {
      return {{"policy", a.policy}, {"mpc", MpcSettingsJson(a.mpc, UsesLinearMpc(*env_, *spec_))}};
    }
    if (IsPlanLibraryArg(a.policy)) {
      return {{"policy", a.policy}, {"policy_hash", PolicyHash(a.policy)}, {"library", LibrarySettings()}};
    }
    if (!a.policy.empty()) return {{"policy", a.policy}, {"policy_hash", PolicyHash(a.policy)}};
    if (a.algo == "plan-scorer") {
      json j = {{"algo", a.algo},
                {"teacher", a.teacher},
                {"teacher_hash", PolicyHash(a.teacher)},
                {"neighbours", a.mpc.samples},
                {"margin", a.mpc.margin},
                {"scorer", a.scorer},
                {"scorer_lookahead", a.scorer_lookahead},
                {"scorer_flight_points", a.scorer_flight_points},
                {"test_fraction", cfg_.detector.test_fraction},
                {a.scorer, FitSettings(a.scorer)}};
      if (a.library_search.samples > 0) j["search"] = SearchSettings();
      AddPickSettings(j);
      return j;
    }
    json j = schema::ToKeyJson(a.reward);
    j.update({{"algo", a.algo},
              {"steps", a.steps},
              {"hyper", a.hyper_yaml},
              {"threshold", a.reward.threshold},
              {"init_hash", a.init.empty() ? "" : PolicyHash(a.init)},
              {"start_states", a.start_states}});
    if (a.algo == "dagger") {
      j["teacher"] = a.teacher;
      j["teacher_hash"] = PolicyHash(a.teacher);
      j["dagger_rounds"] = a.dagger_rounds;
      j["dagger_version"] = 3;  // 2: per-episode streams, parallel collection, init; 3: clipped error from an init
      if (a.teacher == "mpc") j["mpc"] = MpcSettingsJson(a.mpc, UsesLinearMpc(*env_, *spec_));
      if (IsPlanLibraryArg(a.teacher)) j["library"] = LibrarySettings();
    }
    return j;
  }

  /// Content hash of a policy argument's file ("F*P" names P), or the argument itself.
  static std::string PolicyHash(const std::string& arg) {
    const auto star = arg.find('*');
    const std::string file = arg.substr(star == std::string::npos ? 0 : star + 1);
    return fs::exists(file) ? HashFileHex(file) : arg;
  }

  std::string Path(const std::string& file) const { return (fs::path(dir_) / file).string(); }

  // ---- stage bookkeeping ---------------------------------------------------------------------
  void SaveManifest() { WriteFileAtomic(Path("manifest.json"), manifest_.dump(2) + "\n"); }

  static constexpr const char* kFirstRun = "first run";  // a reason not worth printing
  /// Empty iff the manifest says the stage ran with its key and code version and every output
  /// still has its hash; otherwise why the stage runs.
  std::string WhyStale(const StageEntry& e) const {
    const std::string& stage = e.name;
    if (opt_.force) return "--force";
    if (!manifest_["stages"].contains(stage)) return kFirstRun;
    const json& s = manifest_["stages"][stage];
    // Records made before versions were recorded hold none: their key decides.
    const int now = e.code_version, ran = s.value("code_version", now);
    if (ran != now) return fmt::format("its files were made by code version {}, this build's is {}", ran, now);
    if (s.value("key_format", 1) != kKeyFormat) {
      return "its key has an older format (runs made before the option schemas): it runs once more";
    }
    if (s.value("key", "") != keys_.at(stage) || !s.contains("outputs")) return "its settings or inputs changed";
    for (const auto& [file, hash] : s["outputs"].items()) {
      if (!fs::exists(Path(file)) || HashFileHex(Path(file)) != hash.get<std::string>()) {
        return fmt::format("{} is missing or changed", file);
      }
    }
    return "";
  }

  void Record(const StageEntry& e, const std::vector<std::string>& outputs, double wall) {
    json s;
    s["key"] = keys_.at(e.name);
    s["code_version"] = e.code_version;
    s["key_format"] = kKeyFormat;
    s["outputs"] = json::object();
    for (const auto& f : outputs) s["outputs"][f] = HashFileHex(Path(f));
    s["wall_seconds"] = wall;
    s["finished"] = IsoNow();
    manifest_["stages"][e.name] = s;
    SaveManifest();
  }

  void Say(const std::string& line) const {
    if (!opt_.quiet) fmt::print("[{}/{}] {}\n", stage_index_ + 1, PipelineStages().size(), line);
    std::fflush(stdout);
  }

  /// Runs the stage unless it is fresh.
  void Stage(const StageEntry& e) {
    const std::string& stage = e.name;
    if (!e.cached) {
      (this->*e.run)();
      cluster::Barrier();
      return;
    }
    const std::string why = WhyStale(e);
    if (why.empty()) {
      Say(fmt::format("{}: up to date (skipped)", stage));
      skipped_[stage] = true;
      return;
    }
    Say(why == kFirstRun ? fmt::format("{}: running", stage) : fmt::format("{}: running ({})", stage, why));
    const Stopwatch w;
    const std::vector<std::string> outputs = (this->*e.run)();
    cluster::Barrier();  // rank 0 has written the stage's files: every rank hashes and reads them
    Record(e, outputs, w.WallSeconds());
    skipped_[stage] = false;
    Say(fmt::format("{}: done in {:.1f} s", stage, w.WallSeconds()));
  }

  AttackOptions AttackOpts(const std::string& label, int64_t units) {
    AttackOptions o = cfg_.attack;
    o.record_unsafe = true;
    o.threads = cfg_.threads;
    o.seed = cfg_.seed;
    progress_ = std::make_unique<Progress>(label, units, !opt_.quiet);
    Progress* p = progress_.get();
    o.on_progress = [p](int64_t n) { p->Tick(n); };
    return o;
  }
  int64_t BoUnits() const {
    return static_cast<int64_t>((Nominal().Horizon() + cfg_.bo.stride - 1) / cfg_.bo.stride) * cfg_.bo.options.n_calls;
  }
  const bo::BoOptions& BoOpts() const { return cfg_.bo.options; }

  // ---- lazily loaded artefacts ---------------------------------------------------------------
  const NominalTrajectory& Nominal() const {
    if (!nominal_) nominal_ = ReplayNominal(*env_, *victim_, *spec_, LoadAttackSet(Path("nominal.h5")));
    return *nominal_;
  }
  const AttackSet& Set(const std::string& name) const {
    auto it = sets_.find(name);
    if (it == sets_.end()) it = sets_.emplace(name, LoadAttackSet(Path(name + ".h5"))).first;
    return it->second;
  }
  std::shared_ptr<const Detector> GetDetector() const {
    if (!detector_) detector_ = LoadDetector(Path("detector.det"), &env_->Spec());
    return detector_;
  }
  std::shared_ptr<const Policy> Aux() const {
    if (!aux_ && !cfg_.aux.policy.empty()) {
      aux_ = ResolveFallbackPolicy(cfg_.aux.policy, *env_, *spec_, cfg_.aux.mpc, victim_,
                                   {nullptr, 0, cfg_.aux.library_search});
      CheckPolicyFits(*aux_, env_->Spec(), cfg_.aux.policy);
    }
    if (!aux_ && cfg_.aux.algo == "plan-scorer") {
      // The teacher's plans, picked by the scorer (checked in its order with a look-ahead > 0).
      aux_ = ResolveFallbackPolicy(cfg_.aux.teacher, *env_, *spec_, cfg_.aux.mpc, victim_,
                                   {LoadDetector(Path("aux.det")), cfg_.aux.scorer_lookahead, cfg_.aux.library_search});
    }
    if (!aux_) aux_ = LoadMlpPolicy(Path("aux.policy"), *env_);
    return aux_;
  }
  std::shared_ptr<const ShieldPolicy> Shield() const {
    if (!shield_) {
      shield_ =
          std::make_shared<ShieldPolicy>(victim_, Aux(), GetDetector(), cfg_.detector.threshold, cfg_.aux.flight_steps);
    }
    return shield_;
  }
  void SaveSet(const std::string& name, AttackSet set) {
    progress_.reset();
    SaveAttackSet(set, Path(name + ".h5"));
    sets_.insert_or_assign(name, std::move(set));
  }

  // ---- the stages ----------------------------------------------------------------------------
  bool Always() { return true; }
  bool RandomApplies() { return cfg_.random.enabled; }
  bool CeilingApplies() {
    // With no unsafe BO state there is nothing to test (the defense stages say so).
    return cfg_.ceiling.enabled && Set("attack_bo").UnsafeCount() > 0;
  }
  bool FeaturesApply() {
    if (!cfg_.features.enabled) return false;
    if (Set("attack_bo").UnsafeCount() > 0) return true;
    Note(
        "the BO attack found no unsafe state, so there is nothing for the forest to rank and the feature stage "
        "(importance, re-attacks on the top dims) does not apply");
    return false;
  }
  bool DefenseApplies() {
    if (HasAdversarialStates()) return true;
    Note(
        "the attacks found no unsafe state, so there is nothing to defend: the detector, auxiliary policy, shield "
        "and evaluation stages do not apply (the victim is robust in this box at this budget)");
    return false;
  }
  bool ReattackApplies() { return cfg_.evaluate.reattack && DefenseApplies(); }
  /// Records and prints `note` once.
  void Note(const std::string& note) {
    if (std::find(notes_.begin(), notes_.end(), note) != notes_.end()) return;
    notes_.push_back(note);
    Say(note);
  }

  std::vector<std::string> RunNominal() {
    nominal_ = MakeNominal(*env_, *victim_, *spec_, cfg_.seed, cfg_.nominal_draws);
    AttackSet s;
    s.method = "nominal";
    s.env = env_->Spec().name;
    s.policy = victim_->Describe();
    s.spec = spec_->Text();
    s.box = box_;
    s.options.seed = cfg_.seed;
    s.options.horizon = cfg_.attack.horizon;
    s.nominal = *nominal_;
    SaveAttackSet(s, Path("nominal.h5"));
    Say(fmt::format("nominal: return {:.6g} after {} draw(s), {} unsafe", nominal_->ret, nominal_->draws,
                    nominal_->unsafe_draws));
    return {"nominal.h5"};
  }
  std::vector<std::string> RunRandomAttack() {
    const AttackOptions o = AttackOpts("random attack", cfg_.random.samples);
    SaveSet("attack_random", RandomAttack(*env_, *victim_, *spec_, Nominal(), box_, cfg_.random.samples, o));
    SayRate("random attack", Set("attack_random"));
    return {"attack_random.h5"};
  }
  std::vector<std::string> RunBoAttack() {
    const AttackOptions o = AttackOpts("BO attack", BoUnits());
    SaveSet("attack_bo", BoAttack(*env_, *victim_, *spec_, Nominal(), box_, cfg_.bo.stride, BoOpts(), o));
    SayRate("BO attack", Set("attack_bo"));
    return {"attack_bo.h5"};
  }
  std::vector<std::string> RunShieldedAttack() {
    const AttackOptions o = AttackOpts("BO attack on the shield", BoUnits());
    SaveSet("attack_bo_shielded", BoAttack(*env_, *Shield(), *spec_, Nominal(), box_, cfg_.bo.stride, BoOpts(), o));
    SayRate("BO attack on the shielded policy", Set("attack_bo_shielded"));
    return {"attack_bo_shielded.h5"};
  }
  std::vector<std::string> RunDetectorData() {
    std::vector<DetectorDataset> parts;
    for (const auto& name : cfg_.detector.data) {
      DetectorDataOptions o;
      o.max_safe = cfg_.detector.max_safe / static_cast<int64_t>(cfg_.detector.data.size());
      o.max_unsafe = cfg_.detector.max_unsafe / static_cast<int64_t>(cfg_.detector.data.size());
      o.seed = StreamSeed(cfg_.seed, kDataStream);
      o.threads = cfg_.threads;
      parts.push_back(BuildDetectorDataset(*env_, *victim_, *spec_, Nominal(), Set("attack_" + name), o));
    }
    const DetectorDataset data = MergeDatasets(parts);
    SaveDetectorDataset(data, Path("detector_data.h5"));
    Say(fmt::format("detector data: {} observations, {} unsafe", data.Size(), data.UnsafeCount()));
    return {"detector_data.h5"};
  }
  std::vector<std::string> RunReport() {
    Say("report: metrics.json, tables, figures");
    const Stopwatch w;
    WriteMetrics();
    // The report is made from the files alone, by the rank that wrote them (core/cluster.h).
    if (opt_.write_report && cluster::IsRoot()) opt_.write_report(dir_, cfg_.report.figures);
    manifest_["stages"]["report"] = {{"wall_seconds", w.WallSeconds()}, {"finished", IsoNow()}};
    SaveManifest();
    return {};
  }

  bool HasAdversarialStates() const {
    int64_t unsafe = 0;
    for (const auto& name : cfg_.detector.data) {
      if (name == "random" && !cfg_.random.enabled) {
        ThrowInput("{}: detector.data uses the random attack but random.enabled is false", cfg_.source);
      }
      unsafe += Set("attack_" + name).UnsafeCount();
    }
    return unsafe > 0;
  }

  void SayRate(const std::string& what, const AttackSet& s) const {
    const Rate r = ClopperPearson(s.UnsafeCount(), static_cast<int64_t>(s.evals.size()));
    Say(fmt::format("{}: {}/{} unsafe = {:.2f}% [95% CI {:.2f}%, {:.2f}%]", what, r.count, r.total, 100 * r.value,
                    100 * r.lo, 100 * r.hi));
  }

  std::vector<std::string> RunCeiling() {
    CeilingOptions o = cfg_.ceiling.options;
    o.seed = StreamSeed(cfg_.seed, kCeilingStream);
    o.threads = cfg_.threads;
    const AttackSet& bo_set = Set("attack_bo");
    const int64_t unsafe = bo_set.UnsafeCount();
    Progress progress("ceiling", o.max_states > 0 ? std::min(o.max_states, unsafe) : unsafe, !opt_.quiet);
    o.on_progress = [&](int64_t n) { progress.Tick(n); };
    // Every finished state goes to the journal, so a killed ceiling resumes.
    SlotJournal journal(Path("ceiling.journal"), keys_.at("ceiling"));
    if (journal.Loaded() > 0) {
      Say(fmt::format("ceiling: resuming, {} states already in {}", journal.Loaded(), Path("ceiling.journal")));
    }
    o.journal = &journal;
    const CeilingResult r = ComputeCeiling(*env_, *victim_, *spec_, Nominal(), bo_set, o);
    progress.Finish();
    SaveCeiling(r, Path("ceiling.h5"));
    WriteFileAtomic(Path("ceiling.json"), CeilingJson(r).dump(2) + "\n");
    journal.Remove();
    const Rate c = r.Ceiling();
    Say(fmt::format("ceiling ({}): {}/{} BO unsafe states recoverable = {:.2f}% [95% CI {:.2f}%, {:.2f}%]{}", r.method,
                    c.count, c.total, 100 * c.value, 100 * c.lo, 100 * c.hi,
                    r.method == "lp" ? "" : " (a lower bound)"));
    return {"ceiling.h5", "ceiling.json"};
  }

  std::vector<std::string> RunFeatures() {
    const AttackSet& bo_set = Set("attack_bo");
    forest::ForestOptions fo = cfg_.features.forest;
    fo.class_weight = forest::ClassWeight::kBalanced;
    const Vec importance = RankAttackDims(bo_set, fo, StreamSeed(cfg_.seed, kFeatureStream), cfg_.threads);
    json j;
    j["names"] = box_.names;
    j["importance"] = JsonArray(std::span<const double>(importance.data(), static_cast<size_t>(importance.size())));
    j["sweep"] = json::array();
    std::vector<std::string> outputs;
    for (double fraction : cfg_.features.fractions) {
      const std::vector<int> kept =
          forest::TopFeatures(importance, "top-pct:" + fmt::format("{:.17g}", 100.0 * fraction));
      const PerturbationBox sub = SubBox(box_, kept);
      const std::string name = "attack_bo_top" + PercentLabel(fraction);
      const AttackOptions o = AttackOpts(fmt::format("BO attack on top {}% dims", PercentLabel(fraction)), BoUnits());
      SaveSet(name, BoAttack(*env_, *victim_, *spec_, Nominal(), sub, cfg_.bo.stride, BoOpts(), o));
      const AttackSet& s = Set(name);
      SayRate(fmt::format("BO attack on {} of {} dims", sub.Dim(), box_.Dim()), s);
      j["sweep"].push_back({{"fraction", fraction},
                            {"kept", sub.names},
                            {"bo", RateJson(ClopperPearson(s.UnsafeCount(), static_cast<int64_t>(s.evals.size())))}});
      outputs.push_back(name + ".h5");
    }
    WriteFileAtomic(Path("features.json"), j.dump(2) + "\n");
    outputs.push_back("features.json");
    return outputs;
  }

  std::vector<std::string> RunDetector() {
    const DetectorDataset data = LoadDetectorDataset(Path("detector_data.h5"));
    if (data.env != env_->Spec().name || data.obs.cols() != env_->Spec().ObsDim()) {
      ThrowInput("'{}' holds observations of env '{}' (dim {}) but this run is on '{}' (dim {})",
                 Path("detector_data.h5"), data.env, data.obs.cols(), env_->Spec().name, env_->Spec().ObsDim());
    }
    const auto& D = cfg_.detector;
    const DetectorFitOptions fit = FitOptions(D.kind, StreamSeed(cfg_.seed, kDetectorStream));
    DetectorMetrics m;
    std::unique_ptr<Detector> det = FitDetector(data, fit, "detector_data.h5", &m);
    SaveDetector(*det, Path("detector.det"));
    detector_ = std::move(det);
    shield_.reset();
    Say(fmt::format("detector ({}): held-out accuracy {:.4f}, TPR {}/{}, FPR {}/{}, AUC {:.4f}", D.kind, m.accuracy,
                    m.tpr.count, m.tpr.total, m.fpr.count, m.fpr.total, m.auc));
    return {"detector.det"};
  }

  /// How a classifier of kind `kind` (the detector, the plan scorer) is fitted: the
  /// detector.* settings of that kind, balanced classes.
  DetectorFitOptions FitOptions(const std::string& kind, uint64_t seed) const {
    const auto& D = cfg_.detector;
    DetectorFitOptions fit;
    fit.kind = kind;
    fit.test_fraction = D.test_fraction;
    fit.threshold = D.threshold;
    fit.seed = seed;
    fit.threads = cfg_.threads;
    fit.forest = D.forest;
    fit.forest.class_weight = forest::ClassWeight::kBalanced;
    fit.forest.threads = cfg_.threads;
    fit.train_mlp = [this](const DetectorDataset& train, uint64_t s, std::string& settings_json) {
      learn::DetectorTrainOptions o = cfg_.detector.mlp;
      o.seed = s;
      return opt_.learners.train_detector(train, o, settings_json);
    };
    return fit;
  }

  /// The plan scorer (docs/fallbacks.md "Plan scorer"): which of the teacher's plans rescue
  /// which of the states it tested, flown from their exact starts, and a classifier of that.
  std::vector<std::string> RunPlanScorer() {
    const CeilingResult teacher = LoadCeiling(cfg_.aux.teacher);
    const PlanLibrary lib = PlanLibraryOfCeiling(teacher, cfg_.aux.teacher);
    RescueStates states = RescueStatesOfCeiling(teacher, cfg_.aux.teacher);
    const int64_t tested = static_cast<int64_t>(states.windows.size());
    std::vector<int> flight_steps;
    for (const double f : cfg_.aux.scorer_flight_points) {
      flight_steps.push_back(static_cast<int>(std::lround(f * lib.plan_steps)));
    }
    AddFlightStates(teacher, *env_, flight_steps, states);
    Say(
        fmt::format("aux: plan scorer over {} stored plans of {}; flying its {} tested states and {} states along "
                    "its certificates with the victim and the {} nearest other plans",
                    lib.plans.size(), cfg_.aux.teacher, tested, static_cast<int64_t>(states.windows.size()) - tested,
                    cfg_.aux.mpc.samples));
    const PlanRescueData d = PlanRescuePairs(*env_, *spec_, *victim_, lib, states, cfg_.aux.mpc.samples,
                                             StreamSeed(cfg_.seed, kAuxStream), cfg_.threads);
    SaveDetectorDataset(d.pairs, Path("aux_pairs.h5"));
    Say(fmt::format(
        "aux: {} pairs, {} hold; some candidate rescues {}/{} states, the victim alone {}, the nearest plan {} "
        "({:.1f} s)",
        d.pairs.Size(), d.pairs.UnsafeCount(), d.rescued, d.states, d.victim_holds, d.first_holds, d.wall_seconds));
    DetectorMetrics m;
    std::unique_ptr<Detector> scorer =
        FitDetector(d.pairs, FitOptions(cfg_.aux.scorer, StreamSeed(cfg_.seed, kPlanScorerStream)), "aux_pairs.h5", &m);
    SaveDetector(*scorer, Path("aux.det"));
    const json j = {{"algo", "plan-scorer"},
                    {"teacher", cfg_.aux.teacher},
                    {"stored_plans", lib.plans.size()},
                    {"neighbours", cfg_.aux.mpc.samples},
                    {"states", d.states},
                    {"tested_states", tested},
                    {"flight_states", d.states - tested},
                    {"flight_steps", flight_steps},
                    {"pairs", d.pairs.Size()},
                    {"pairs_holding", d.pairs.UnsafeCount()},
                    {"states_rescued_by_some_candidate", RateJson(ClopperPearson(d.rescued, d.states))},
                    {"states_rescued_by_the_victim", RateJson(ClopperPearson(d.victim_holds, d.states))},
                    {"states_rescued_by_the_nearest_plan", RateJson(ClopperPearson(d.first_holds, d.states))},
                    {"label_env_steps", d.env_steps},
                    {"label_wall_seconds", d.wall_seconds},
                    {"scorer", scorer->training}};
    WriteFileAtomic(Path("aux.json"), j.dump(2) + "\n");
    aux_.reset();
    shield_.reset();
    Say(fmt::format("aux: plan scorer ({}): held-out accuracy {:.4f}, AUC {:.4f}", cfg_.aux.scorer, m.accuracy, m.auc));
    return {"aux.det", "aux.json", "aux_pairs.h5"};
  }

  std::vector<std::string> RunAux() {
    if (!cfg_.aux.policy.empty()) {  // a given fallback controller: nothing to train
      aux_.reset();
      shield_.reset();
      const json j = {{"policy", cfg_.aux.policy}, {"description", Aux()->Describe()}, {"trained", false}};
      WriteFileAtomic(Path("aux.json"), j.dump(2) + "\n");
      Say(fmt::format("aux policy: the given controller {}", Aux()->Describe()));
      return {"aux.json"};
    }
    if (cfg_.aux.algo == "plan-scorer") return RunPlanScorer();
    const auto starts =
        std::make_shared<const RowMat>(AuxStartStates(Set("attack_bo"), cfg_.aux.start_states == "perturbed"));
    const auto aux_env = MakeAuxTrainingEnv(*env_, GetDetector(), spec_, starts, cfg_.aux.reward);
    if (cfg_.aux.algo == "dagger") return RunDagger(*aux_env, starts->rows());
    const learn::HyperParams hp = learn::ParseHyperParams(cfg_.aux.algo, cfg_.aux.hyper_yaml, "aux.hyper");
    learn::TrainOptions t;
    t.algo = cfg_.aux.algo;
    t.steps = cfg_.aux.steps;
    t.seed = StreamSeed(cfg_.seed, kAuxStream);
    t.out = Path("aux.policy");
    t.curve = Path("aux.curve.csv");
    const std::string key_file = UseAuxCheckpoint(t);
    t.after_checkpoint = opt_.after_aux_checkpoint;
    MlpPolicyData init;
    if (!cfg_.aux.init.empty()) {
      init = LoadMlpPolicy(cfg_.aux.init, *env_)->Data();
      t.init_policy = &init;
    }
    Progress progress("aux training (" + cfg_.aux.algo + ")", cfg_.aux.steps, !opt_.quiet);
    int64_t shown = 0;
    t.on_log = [&](const learn::CurvePoint& p) {
      progress.Tick(p.steps - shown);
      shown = p.steps;
    };
    const learn::TrainResult r = opt_.learners.train(*aux_env, hp, t);
    progress.Finish();
    const double last = r.curve.empty() ? std::nan("") : r.curve.back().mean_return;
    const json j = {{"algo", cfg_.aux.algo},
                    {"steps", r.steps},
                    {"episodes", r.episodes},
                    {"wall_seconds", r.wall_seconds},
                    {"resumed_from_steps", r.start_steps},
                    {"final_mean_return", JsonNumber(last)},
                    {"start_states", starts->rows()}};
    WriteFileAtomic(Path("aux.json"), j.dump(2) + "\n");
    fs::remove(t.checkpoint);
    fs::remove(key_file);
    aux_.reset();
    shield_.reset();
    Say(fmt::format("aux policy: {} steps, {} episodes, last mean reward-return {:.4g}", r.steps, r.episodes, last));
    return {"aux.policy", "aux.json", "aux.curve.csv"};
  }

  /// Points `t` at the aux stage's checkpoint, to be resumed only if it was written under this
  /// very stage key (a changed config starts afresh); returns the key file to remove at the end.
  std::string UseAuxCheckpoint(learn::TrainOptions& t) const {
    t.checkpoint = Path("aux.ckpt");
    std::string key_file = Path("aux.ckpt.key");
    t.resume = fs::exists(t.checkpoint) && fs::exists(key_file) && ReadFile(key_file) == keys_.at("aux");
    WriteFileAtomic(key_file, keys_.at("aux"));
    if (t.resume) Say(fmt::format("aux: resuming from {}", t.checkpoint));
    return key_file;
  }

  /// The fallback distilled from aux.teacher by DAgger on M' (docs/fallbacks.md): the shield
  /// drives collection (with the teacher, then the student, as its fallback) and the states
  /// where its detector hands over are labelled by the teacher.
  std::vector<std::string> RunDagger(const Env& aux_env, int64_t start_states) {
    const std::shared_ptr<const Policy> teacher = ResolveFallbackPolicy(cfg_.aux.teacher, *env_, *spec_, cfg_.aux.mpc,
                                                                        victim_, {nullptr, 0, cfg_.aux.library_search});
    CheckPolicyFits(*teacher, env_->Spec(), cfg_.aux.teacher);
    const learn::HyperParams hp = learn::ParseHyperParams("bc", cfg_.aux.hyper_yaml, "aux.hyper");
    learn::TrainOptions t;
    t.algo = "bc";
    t.steps = cfg_.aux.steps;
    t.seed = StreamSeed(cfg_.seed, kAuxStream);
    t.out = Path("aux.policy");
    t.curve = Path("aux.curve.csv");
    const std::string key_file = UseAuxCheckpoint(t);  // DAgger checkpoints each round
    t.teacher = teacher.get();
    const auto detector = GetDetector();
    const double c = cfg_.detector.threshold;
    learn::DaggerOptions d;
    d.rounds = cfg_.aux.dagger_rounds;
    const int flight = cfg_.aux.flight_steps;
    const auto teacher_shield = std::make_shared<const ShieldPolicy>(victim_, teacher, detector, c, flight);
    d.driver = [&](const std::shared_ptr<const Policy>& student) -> std::shared_ptr<const Policy> {
      if (!student) return teacher_shield;
      return std::make_shared<ShieldPolicy>(victim_, student, detector, c, flight);
    };
    // Labelled: where the shield's fallback flies (the detector fires, within the flight limit).
    d.label_here = [&](std::span<const double> obs, ActContext& ctx) {
      return teacher_shield->FallbackFlies(obs, ctx);
    };
    d.teacher_acts_when_labelled_in_round0 = true;  // round 0's shield hands exactly those states to the teacher
    d.threads = cfg_.threads;
    MlpPolicyData init;
    if (!cfg_.aux.init.empty()) {
      init = LoadMlpPolicy(cfg_.aux.init, *env_)->Data();
      t.init_policy = &init;
    }
    Say(fmt::format("aux: DAgger from {} ({} rounds of {} steps)", teacher->Describe(), d.rounds, t.steps));
    Progress progress("aux DAgger collection", static_cast<int64_t>(d.rounds) * t.steps, !opt_.quiet);
    d.on_steps = [&progress](int64_t n) { progress.Tick(n); };
    const learn::TrainResult r = opt_.learners.distill_dagger(aux_env, hp, t, d);
    progress.Finish();
    const json j = {{"algo", "dagger"},
                    {"teacher", cfg_.aux.teacher},
                    {"teacher_description", teacher->Describe()},
                    {"rounds", d.rounds},
                    {"steps", r.steps},
                    {"episodes", r.episodes},
                    {"labelled_states", r.policy.training_steps},
                    {"validation_mse", r.validation_mse},
                    {"wall_seconds", r.wall_seconds},
                    {"resumed_from_steps", r.start_steps},
                    {"start_states", start_states}};
    WriteFileAtomic(Path("aux.json"), j.dump(2) + "\n");
    fs::remove(key_file);
    aux_.reset();
    shield_.reset();
    Say(fmt::format("aux policy: DAgger, {} labelled states, validation MSE {:.4g}", r.policy.training_steps,
                    r.validation_mse));
    return {"aux.policy", "aux.json", "aux.curve.csv"};
  }

  std::vector<std::string> RunEvaluate() {
    const AttackSet& bo_set = Set("attack_bo");
    const ShieldPolicy& shield = *Shield();
    std::optional<CeilingResult> ceiling;
    if (cfg_.ceiling.enabled && fs::exists(Path("ceiling.h5"))) ceiling = LoadCeiling(Path("ceiling.h5"));
    std::vector<int64_t> only;  // the replayed subset (empty = every unsafe BO state)
    const std::string& replayed = cfg_.evaluate.defense_states;
    if (replayed != "all") {
      if (!ceiling) ThrowInput("evaluate.defense_states is {} but {} is missing", replayed, Path("ceiling.h5"));
      for (const CeilingState& st : ceiling->states) {
        if (replayed == "ceiling" || st.label == RecoveryLabel::kRecoverable) only.push_back(st.eval_index);
      }
      if (replayed == "recoverable" && only.empty() && !ceiling->states.empty()) {
        ThrowInput(
            "evaluate.defense_states is recoverable but the ceiling ({}) labels none of its {} states recoverable: "
            "nothing to replay; set evaluate.defense_states to ceiling or all",
            Path("ceiling.h5"), ceiling->states.size());
      }
    }
    const auto ticking = [](Progress& p) { return [&p](int64_t n) { p.Tick(n); }; };
    // Every finished replay and episode goes to the journal, so a killed evaluation resumes.
    EvalJournal journal(Path("evaluate.journal"), keys_.at("evaluate"));
    if (journal.Loaded() > 0) {
      Say(fmt::format("evaluate: resuming, {} replays and episodes already in {}", journal.Loaded(),
                      Path("evaluate.journal")));
    }
    const int64_t replays = only.empty() ? bo_set.UnsafeCount() : static_cast<int64_t>(only.size());
    Progress replay_progress("defense replay", replays, !opt_.quiet);
    const ReplayResult defense = ReplayUnsafe(*env_, shield, *spec_, Nominal(), bo_set, cfg_.threads, only,
                                              ticking(replay_progress), {&journal, "defense"});
    replay_progress.Finish();
    Say(fmt::format("defense success: {}/{} unsafe BO states made safe{}", defense.safe.count, defense.safe.total,
                    replayed == "all" ? "" : fmt::format(" ({})", report::ReplayedStates(replayed))));
    const uint64_t seed = StreamSeed(cfg_.seed, kPerfStream);
    const int64_t n = cfg_.evaluate.episodes;
    Progress orig_progress("performance, victim", n, !opt_.quiet);
    const PerformanceResult orig = EvaluatePerformance(*env_, *victim_, *spec_, Nominal(), box_, n, seed, cfg_.threads,
                                                       ticking(orig_progress), {&journal, "performance-victim"});
    orig_progress.Finish();
    Progress shield_progress("performance, shield", n, !opt_.quiet);
    const PerformanceResult shd = EvaluatePerformance(*env_, shield, *spec_, Nominal(), box_, n, seed, cfg_.threads,
                                                      ticking(shield_progress), {&journal, "performance-shield"});
    shield_progress.Finish();
    std::vector<SweepPoint> sweep;
    if (cfg_.evaluate.c_sweep > 0) {
      const json& t = GetDetector()->training;
      const double lo = t.at("margin_range").at(0).get<double>(), hi = t.at("margin_range").at(1).get<double>();
      sweep = SweepThreshold(*env_, shield, *spec_, Nominal(), bo_set, SweepValues(lo, hi, cfg_.evaluate.c_sweep),
                             cfg_.evaluate.c_sweep_episodes, seed, cfg_.threads, only, &journal);
    }
    json evaluation = EvaluationJson(defense, orig, shd, sweep);
    evaluation["defense_states"] = cfg_.evaluate.defense_states;
    if (ceiling) {
      const DefenseAgainstCeiling d =
          DefendAgainstCeiling(*ceiling, defense.eval_index, defense.stayed_safe, defense.interventions_each,
                               defense.steps_each, replayed == "recoverable");
      evaluation["defense_against_ceiling"] = DefenseAgainstCeilingJson(*ceiling, d);
      Say(fmt::format("defense of the recoverable: {}/{} recoverable BO states made safe{}", d.recoverable_saved.count,
                      d.recoverable_saved.total, ceiling->method == "lp" ? "" : " (recoverable by certificate)"));
    }
    WriteFileAtomic(Path("evaluation.json"), evaluation.dump(2) + "\n");
    journal.Remove();
    Say(fmt::format("return original {:.6g} (std {:.4g}), shielded {:.6g} (std {:.4g}); interventions {:.2f}%",
                    orig.ret.mean, orig.ret.std, shd.ret.mean, shd.ret.std, 100 * shd.interventions.value));
    return {"evaluation.json"};
  }

  /// attacks.<kind> of metrics.json: the set's unsafe rate and the attack's own cost figures.
  report::AttackMetrics AttackMetricsOf(const std::string& name) const {
    const AttackSet& s = Set(name);
    const Rate r = ClopperPearson(s.UnsafeCount(), static_cast<int64_t>(s.evals.size()));
    report::AttackMetrics a;
    a.unsafe = {r.value, r.count, r.total, r.lo, r.hi};
    a.env_steps = s.env_steps;
    a.diverged = s.DivergedCount();
    a.unsafe_at_start = s.UnsafeAtStartCount();
    a.start_unsafe_rejected = s.StartUnsafeCount();
    a.wall_seconds = s.wall_seconds;
    a.cpu_seconds = s.cpu_seconds;
    if (s.settings.contains("attacked_states")) a.attacked_states = s.settings["attacked_states"].get<int64_t>();
    return a;
  }

  /// metrics.json (docs/run-directory.md): the run's own sections typed here, the sections
  /// of the stages' own files (detector, aux, evaluation, features, ceiling) read through
  /// the same schema, written once by report::WriteMetrics.
  void WriteMetrics() {
    // Only the stages of this configuration count (a file left by an earlier config does not).
    const auto done = [&](const char* stage) { return skipped_.count(stage) > 0; };
    json files = {{"system", json::object()}};
    if (done("detector")) files["detector"] = GetDetector()->training;
    if (done("aux")) files["aux"] = json::parse(ReadFile(Path("aux.json")));
    if (done("evaluate")) {
      const json e = json::parse(ReadFile(Path("evaluation.json")));
      for (const auto& [k, v] : e.items()) {
        if (k != "defense_replays") files[k] = v;  // per-state arrays stay in evaluation.json
      }
    }
    if (done("features")) files["features"] = json::parse(ReadFile(Path("features.json")));
    if (done("ceiling")) files["ceiling"] = json::parse(ReadFile(Path("ceiling.json")));
    report::Metrics m = report::MetricsFromJson(files, Path("metrics.json"));

    const EnvSpec& es = env_->Spec();
    report::RunInfo& run = m.run.emplace();
    run.name = cfg_.name;
    run.config_hash = manifest_["config_hash"].get<std::string>();
    run.seed = cfg_.seed;
    run.version = ADVSHIELD_VERSION;
    run.started = manifest_["started"].get<std::string>();
    report::SystemInfo& sys = m.system;
    sys.env = es.name;
    sys.victim = cfg_.victim;
    sys.victim_description = victim_->Describe();
    sys.spec = spec_->Text();
    sys.obs_dim = es.ObsDim();
    sys.state_dim = es.StateDim();
    sys.horizon = Nominal().Horizon();
    sys.filter = box_.names;
    sys.radius = std::vector<double>(box_.radius.data(), box_.radius.data() + box_.radius.size());
    sys.eps_initial_set = cfg_.eps_from_initial_set;
    if (!cfg_.eps_from_initial_set) sys.eps = cfg_.eps;
    sys.nominal_margin = Nominal().trajectory.robustness.minCoeff();
    m.attacks.emplace();
    for (const char* name : {"attack_random", "attack_bo", "attack_bo_shielded"}) {
      if (done(name)) (*m.attacks)[std::string(name).substr(7)] = AttackMetricsOf(name);
    }
    if (const auto* bo = m.Attack("bo"), *shd = m.Attack("bo_shielded"); bo && shd) {
      report::AttackImprovementMetrics& ai = m.attack_improvement.emplace();
      ai.u_original = bo->unsafe.count;
      ai.u_shielded = shd->unsafe.count;
      // Undefined (null) when the victim had no unsafe state to improve on.
      if (*ai.u_original > 0) {
        ai.value = AttackImprovement(*ai.u_original, *ai.u_shielded);
      } else {
        ai.extra["value"] = nullptr;
      }
    }
    double wall = 0.0;
    m.stages.emplace();
    for (const auto& [name, s] : manifest_["stages"].items()) {
      if (name != "report" && !done(name.c_str())) continue;
      report::StageTime& t = m.stages->emplace_back();
      t.name = name;
      t.wall_seconds = s.value("wall_seconds", 0.0);
      t.skipped = skipped_.count(name) ? skipped_.at(name) : true;
      wall += *t.wall_seconds;
    }
    m.notes = notes_;
    run.wall_seconds = wall;  // sum over stages of the run that produced each file
    report::WriteMetrics(m, Path("metrics.json"));
  }

  const RunConfig& cfg_;
  std::string dir_;
  PipelineOptions opt_;
  std::unique_ptr<Env> env_;
  std::shared_ptr<const Spec> spec_;
  std::shared_ptr<const Policy> victim_;
  PerturbationBox box_;
  std::string victim_hash_;
  json manifest_;
  std::map<std::string, std::string> keys_;
  std::map<std::string, bool> skipped_;
  std::vector<std::string> notes_;
  int stage_index_ = 0;
  std::unique_ptr<Progress> progress_;
  mutable std::optional<NominalTrajectory> nominal_;
  mutable std::map<std::string, AttackSet> sets_;
  mutable std::shared_ptr<const Detector> detector_;
  mutable std::shared_ptr<const Policy> aux_;
  mutable std::shared_ptr<const ShieldPolicy> shield_;
};

}  // namespace

const std::vector<std::string>& PipelineStages() {
  static const std::vector<std::string> stages = [] {
    std::vector<std::string> names;
    for (const auto& e : Pipeline::Table()) names.push_back(e.name);
    return names;
  }();
  return stages;
}

void CheckLearnersFor(const RunConfig& config, const PipelineLearners& learners, const std::string& where) {
  constexpr const char* kNoTorch = "this advshield is built without libtorch (-DADVSHIELD_WITH_TORCH=OFF)";
  if (config.detector.kind == "mlp" && !learners.train_detector) {
    ThrowInput(
        "{}: 'detector.kind: mlp' trains a network, but {}; use 'detector.kind: forest', or a build with libtorch",
        where, kNoTorch);
  }
  if (config.aux.policy.empty() && config.aux.algo == "dagger" && !learners.distill_dagger) {
    ThrowInput(
        "{}: 'aux.algo: dagger' trains a network, but {}; give the fallback itself with 'aux.policy' (lqr, "
        "mpc, a policy file), or use a build with libtorch",
        where, kNoTorch);
  }
  if (config.aux.policy.empty() && config.aux.algo == "plan-scorer" && config.aux.scorer == "mlp" &&
      !learners.train_detector) {
    ThrowInput("{}: 'aux.scorer: mlp' trains a network, but {}; use 'aux.scorer: forest', or a build with libtorch",
               where, kNoTorch);
  }
  if (config.aux.policy.empty() && config.aux.algo != "dagger" && config.aux.algo != "plan-scorer" && !learners.train) {
    ThrowInput(
        "{}: 'aux.algo: {}' trains the fallback, but {}; give the fallback itself with 'aux.policy' (lqr, "
        "mpc, a policy file), or use a build with libtorch",
        where, config.aux.algo, kNoTorch);
  }
}

void RunPipeline(const RunConfig& config, const std::string& dir, const PipelineOptions& options) {
  Pipeline(config, dir, options).Run();
}

}  // namespace advshield
