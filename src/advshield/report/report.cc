#include "advshield/report/report.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "advshield/core/error.h"
#include "advshield/core/stats.h"
#include "advshield/io/files.h"

namespace advshield::report {
namespace {

namespace fs = std::filesystem;

const std::string kAbsentSection = "Not in this run (the stage was disabled or has not run).\n";

std::string Cell(const std::optional<double>& v) { return v ? FormatNumber(*v) : kMissingCell; }
std::string Cell(const std::optional<int64_t>& v) { return v ? fmt::format("{}", *v) : kMissingCell; }
std::string Cell(const std::optional<std::string>& v) { return v ? *v : kMissingCell; }
std::string Cell(const std::optional<RateValue>& v) { return v ? FormatRateCell(*v) : kMissingCell; }
std::string DurationCell(const std::optional<double>& v) { return v ? FormatDuration(*v) : kMissingCell; }

/// Accuracy with its count and interval when accuracy * n is a whole number of observations.
std::string AccuracyCell(const std::optional<double>& accuracy, const std::optional<int64_t>& n) {
  if (!accuracy) return kMissingCell;
  if (n && *n > 0 && std::isfinite(*accuracy)) {
    const double k = *accuracy * static_cast<double>(*n);
    if (std::fabs(k - std::round(k)) < 1e-6 && k >= 0 && k <= static_cast<double>(*n)) {
      const Rate cp = ClopperPearson(std::llround(k), *n);
      return FormatRateCell(RateValue{*accuracy, cp.count, cp.total, cp.lo, cp.hi});
    }
  }
  return FormatPercent(*accuracy);
}

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '|') out += '\\';
    out += c == '\n' ? ' ' : c;
  }
  return out;
}

/// A two-column Markdown table of (name, value) lines.
std::string KeyValueTable(const std::vector<std::pair<std::string, std::string>>& items) {
  std::string out = "| | |\n|---|---|\n";
  for (const auto& [k, v] : items) out += fmt::format("| {} | {} |\n", k, Escape(v));
  return out;
}

std::string NumberList(const std::optional<std::vector<double>>& v) {
  if (!v) return kMissingCell;
  std::string s;
  for (const double x : *v) s += (s.empty() ? "" : ", ") + FormatNumber(x);
  return s;
}

std::string StringList(const std::optional<std::vector<std::string>>& v) {
  if (!v) return kMissingCell;
  std::string s;
  for (const auto& x : *v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

void ConfigurationSection(const Metrics& m, const TableRow& row, std::string& out) {
  const SystemInfo& system = m.system;
  const RunInfo run = m.run.value_or(RunInfo{});
  out += "## Configuration\n\n";
  std::string victim = Cell(system.victim);
  if (system.victim_description && !system.victim_description->empty())
    victim += " (" + *system.victim_description + ")";
  std::string eps = Cell(row.eps);
  if (row.eps && *row.eps == "*") eps += " (the benchmark's initial-state box)";
  std::string filter = StringList(system.filter);
  if (system.radius) filter += " (radius " + NumberList(system.radius) + ")";
  std::vector<std::pair<std::string, std::string>> items = {
      {"env", Cell(system.env)},
      {"victim", victim},
      {"spec", system.spec ? "`" + *system.spec + "`" : kMissingCell},
      {"dims (obs/state)", MarkdownCells(row)[1]},
      {"horizon T", Cell(row.horizon)},
      {"eps", eps},
      {"attacked dims", filter},
      {"seed", run.seed ? fmt::format("{}", *run.seed) : kMissingCell},
      {"run name", Cell(run.name)},
      {"config hash", Cell(run.config_hash)},
      {"advshield version", Cell(run.version)},
      {"started (UTC)", Cell(run.started)},
      {"wall time", DurationCell(row.wall_seconds)},
  };
  out += KeyValueTable(items) + "\n";
  out += "### Stages\n\n";
  if (!m.stages) {
    out += "No stage timings in this run's metrics.\n\n";
    return;
  }
  // "stages" is an object (docs/run-directory.md), whose key order JSON does not keep: list
  // the pipeline's stages in pipeline order, others after them by name. A list of
  // {"name", "wall_seconds", "skipped"} is accepted too, in its own order.
  std::vector<StageTime> list = *m.stages;
  if (!m.stages_as_list) {
    static const char* const kOrder[] = {"config",
                                         "nominal",
                                         "attack_random",
                                         "random",
                                         "attack_bo",
                                         "bo",
                                         "ceiling",
                                         "features",
                                         "feature_selection",
                                         "detector_data",
                                         "detector",
                                         "aux",
                                         "shield",
                                         "attack_bo_shielded",
                                         "bo_shielded",
                                         "defense",
                                         "evaluate",
                                         "evaluation",
                                         "performance",
                                         "c_sweep",
                                         "transfer",
                                         "report"};
    const auto rank = [](const std::string& name) {
      const auto* it = std::find(std::begin(kOrder), std::end(kOrder), name);
      return static_cast<size_t>(it - std::begin(kOrder));
    };
    std::stable_sort(list.begin(), list.end(),
                     [&](const StageTime& a, const StageTime& b) { return rank(a.name) < rank(b.name); });
  }
  out += "| stage | wall time | this invocation |\n|---|---|---|\n";
  for (const StageTime& stage : list) {
    const auto& skipped = stage.skipped;
    out += fmt::format("| {} | {} | {} |\n", Escape(stage.name), DurationCell(stage.wall_seconds),
                       !skipped ? kMissingCell : (*skipped ? "skipped (inputs unchanged)" : "ran"));
  }
  out += "\n";
}

void AttackSection(const Metrics& m, std::string& out) {
  out += "## Attacks\n\n";
  const auto& attacks = m.attacks;
  if (!attacks) {
    out += kAbsentSection + "\n";
    return;
  }
  out +=
      "| attack | unsafe rate (count) [95% CI] | unsafe at start | starts rejected | env steps | wall time | CPU time "
      "| "
      "attacked states |\n"
      "|---|---|---|---|---|---|---|---|\n";
  const std::pair<const char*, const char*> kinds[] = {
      {"random", "random, on the victim"}, {"bo", "BO, on the victim"}, {"bo_shielded", "BO, on the shielded policy"}};
  for (const auto& [key, label] : kinds) {
    const AttackMetrics* found = m.Attack(key);
    if (found == nullptr) {
      out += fmt::format("| {} | {} | | | | | | |\n", label, kMissingCell);
      continue;
    }
    const AttackMetrics& a = *found;
    out += fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} |\n", label, FormatRateCell(a.unsafe),
                       Cell(a.unsafe_at_start), Cell(a.start_unsafe_rejected), Cell(a.env_steps),
                       DurationCell(a.wall_seconds), DurationCell(a.cpu_seconds), Cell(a.attacked_states));
  }
  out +=
      "\n*unsafe at start*: unsafe evaluations whose perturbed state already violates the spec; *starts "
      "rejected*: perturbations refused because of that (`attack.safe_start_only`, docs/pipeline.md).\n\n";
}

void DetectorSection(const Metrics& m, const TableRow& row, std::string& out) {
  out += "## Detector\n\n";
  const auto& d = m.detector;
  if (!d) {
    out += kAbsentSection + "\n";
    return;
  }
  std::string train = Cell(d->train_size ? d->train_size : d->train_rows);
  if (d->train_unsafe) train += fmt::format(" ({} unsafe)", *d->train_unsafe);
  std::string held_out = Cell(row.detector_test_n);
  if (d->test_unsafe) held_out += fmt::format(" ({} unsafe)", *d->test_unsafe);
  std::string margin = NumberList(d->margin_range ? d->margin_range : d->train_margin_range);
  if (margin != kMissingCell) margin = "[" + margin + "]";
  std::string accuracy = AccuracyCell(row.detector_accuracy, row.detector_test_n);
  if (row.detector_correct && row.detector_test_n && *row.detector_test_n > 0 &&
      *row.detector_correct <= *row.detector_test_n) {
    const Rate cp = ClopperPearson(*row.detector_correct, *row.detector_test_n);
    accuracy = FormatRateCell(RateValue{cp.value, cp.count, cp.total, cp.lo, cp.hi});
  }
  out += KeyValueTable({
      {"kind", Cell(d->kind)},
      {"training observations", train},
      {"held-out observations", held_out},
      {"held-out accuracy", accuracy},
      {"true-positive rate (unsafe flagged)", Cell(row.detector_tpr)},
      {"false-positive rate (safe flagged)", Cell(row.detector_fpr)},
      {"ROC AUC", row.detector_auc ? fmt::format("{:.4f}", *row.detector_auc) : kMissingCell},
      {"threshold C (fires iff S_safe <= S_unsafe + C)", Cell(row.threshold)},
      {"margin range [l, h] of the C sweep", margin},
      {"training wall time", DurationCell(d->wall_seconds)},
  });
  out += "\n## Auxiliary policy\n\n";
  const auto& aux = m.aux;
  if (!aux) {
    out += kAbsentSection + "\n";
    return;
  }
  out += KeyValueTable({
      {"algorithm", Cell(aux->algo)},
      {"training steps", Cell(aux->steps)},
      {"training episodes", Cell(aux->episodes)},
      {"final mean training return", Cell(aux->final_mean_return)},
      {"training wall time", DurationCell(aux->wall_seconds)},
  });
  out += "\n";
}

void DefenseSection(const TableRow& row, std::string& out) {
  out += "## Defense\n\n";
  if (!row.defense && !row.attack_improvement) {
    out += kAbsentSection + "\n";
    return;
  }
  out +=
      "- Defense success rate (unsafe BO states of the victim whose shielded rollout is safe): " + Cell(row.defense) +
      (row.defense_states == "all"
           ? ""
           : fmt::format(" (replayed only on {}: evaluate.defense_states)", ReplayedStates(row.defense_states))) +
      "\n";
  if (row.attack_improvement) {
    std::string s = FormatPercent(*row.attack_improvement);
    if (row.u_original && row.u_shielded) {
      s += fmt::format(" = 1 - U_shielded / U_original = 1 - {} / {}", FormatNumber(*row.u_shielded),
                       FormatNumber(*row.u_original));
    }
    out += "- Attack improvement using the shielded policy (the same BO attack budget, same nominal trajectory): " + s +
           "\n";
  } else {
    out += std::string("- Attack improvement: ") + kMissingCell + "\n";
  }
  if (row.bo && row.bo_shielded) {
    out +=
        "- BO attack rate: victim " + FormatRateCell(*row.bo) + ", shielded " + FormatRateCell(*row.bo_shielded) + "\n";
  }
  out += "\n";
}

// Who was in control when the shield lost recoverable states, and a table of the first ones.
void LostStates(const LostRecoverable& lost, std::string& out) {
  if (!lost.states || lost.states->empty()) return;
  const std::vector<LostState>* states = &*lost.states;
  out += fmt::format(
      "  - Of those the fallback took over: it flew at least half of the steps up to the violation in {} (the "
      "fallback itself failed: its horizon, budget or model), fewer in {} (the detector handed control back to the "
      "victim for most of them).\n",
      Cell(lost.fallback_flew_most), Cell(lost.victim_flew_most));
  constexpr size_t kShown = 20;
  out += fmt::format(
      "\n{} lost recoverable states (eval index into attack_bo.h5; steps from the attacked state):\n\n",
      states->size() > kShown ? fmt::format("The first {} of the {}", kShown, states->size()) : std::string("The"));
  out +=
      "| eval index | k | ceiling margin | steps to the violation | steps the fallback flew |\n|---|---|---|---|---|\n";
  for (size_t i = 0; i < std::min(states->size(), kShown); ++i) {
    const LostState& s = (*states)[i];
    const auto steps = s.steps, flew = s.interventions;
    out +=
        fmt::format("| {} | {} | {} | {} | {}{} |\n", Cell(s.eval_index), Cell(s.k), Cell(s.margin), Cell(steps),
                    Cell(flew), steps && flew && *steps > 0 ? fmt::format(" ({:.0f}%)", 100.0 * *flew / *steps) : "");
  }
  out += "\n";
}

void CeilingSection(const Metrics& m, const TableRow& row, std::string& out) {
  out += "## Recoverability ceiling\n\n";
  const auto& c = m.ceiling;
  if (!c) {
    out += row.defense ? "The ceiling was not measured in this run, so the defense rate above cannot be read against "
                         "what any controller could save (enable the `ceiling` stage).\n\n"
                       : kAbsentSection + "\n";
    return;
  }
  const bool exact = c->method.value_or("") == "lp";
  out += fmt::format("- Method: {} ({}); window: {}\n", Cell(c->method),
                     exact ? "exact linear programs: every label is proven"
                           : "search for safe action sequences: a found sequence is a certificate, the rest is "
                             "`unknown`, so the ceiling is a lower bound",
                     c->window_of_attack ? "the attack's own rollout window" : Cell(c->window));
  out += fmt::format("- Tested: {} of {} unsafe BO states; recoverable {}, unrecoverable {}, unknown {}\n",
                     Cell(c->tested), Cell(c->unsafe_total), Cell(c->recoverable), Cell(c->unrecoverable),
                     Cell(c->unknown));
  out += "- Ceiling (recoverable / tested): " + (exact ? std::string() : std::string("\xE2\x89\xA5 ")) +
         Cell(row.ceiling) + "\n";
  out += fmt::format("- Certificates replayed safe: {} of {}\n", Cell(c->certificates_replayed_safe),
                     Cell(c->recoverable));
  if (const auto& d = m.defense_against_ceiling) {
    const LostRecoverable lost = d->lost.value_or(LostRecoverable{});
    out += "- Defense of the recoverable (shielded rollout safe, among the recoverable states): " +
           Cell(row.defense_recoverable) + "\n";
    out += fmt::format("- Recoverable states lost: {} (detector never fired: {}; fallback took over and failed: {})\n",
                       Cell(lost.count), Cell(lost.detector_silent), Cell(lost.fallback_failed));
    LostStates(lost, out);
    if (!d->saved_unrecoverable && !d->saved_unknown) {
      out += "- States not labelled recoverable: not replayed (evaluate.defense_states: recoverable)\n";
    } else if (exact) {
      out += fmt::format("- Check: shielded rollouts safe on proven-unrecoverable states: {} (must be 0)\n",
                         Cell(d->saved_unrecoverable));
    } else {
      out +=
          fmt::format("- Shielded rollouts safe on states the search could not certify: {}\n", Cell(d->saved_unknown));
    }
  }
  out += "\n";
}

void PerformanceSection(const TableRow& row, const FigureSet& figures, std::string& out) {
  out += "## Performance\n\n";
  if (!row.return_original && !row.return_shielded) {
    out += kAbsentSection + "\n";
    return;
  }
  if (row.performance_episodes) {
    out += fmt::format("{} rollouts from states drawn in the eps-box around the nominal trajectory.\n\n",
                       *row.performance_episodes);
  }
  out += "| policy | return mean | return std | safe rollouts |\n|---|---|---|---|\n";
  out += fmt::format("| original | {} | {} | {} |\n", Cell(row.return_original), Cell(row.return_original_std),
                     Cell(row.original_safe));
  out += fmt::format("| shielded | {} | {} | {} |\n\n", Cell(row.return_shielded), Cell(row.return_shielded_std),
                     Cell(row.shielded_safe));
  out += "- Relative change of the mean return ((shielded - original) / |original|): " +
         (row.relative_change ? (std::isfinite(*row.relative_change) && *row.relative_change > 0 ? "+" : "") +
                                    FormatPercent(*row.relative_change)
                              : std::string(kMissingCell)) +
         "\n";
  out += "- Interventions (steps on which the auxiliary policy acted / all steps): " + Cell(row.interventions) + "\n\n";
  if (const auto f = FigureMarkdown(figures, "performance"); !f.empty()) out += f + "\n";
}

void CSweepSection(const Metrics& m, const FigureSet& figures, std::string& out) {
  out += "## C sweep\n\n";
  if (!m.c_sweep) {
    out += kAbsentSection + "\n";
    return;
  }
  const std::vector<SweepEntry>& sweep = *m.c_sweep;
  // Entries may also carry "safe" (the shielded policy's safe rollouts at that C).
  const bool with_safe =
      std::any_of(sweep.begin(), sweep.end(), [](const SweepEntry& e) { return e.safe.has_value(); });
  out += "| C | defense success | return mean \xC2\xB1 std | interventions |";
  out += with_safe ? " safe rollouts |\n|---|---|---|---|---|\n" : "\n|---|---|---|---|\n";
  for (const SweepEntry& e : sweep) {
    const auto& mean = e.return_mean;
    const auto& sd = e.return_std;
    const std::string ret =
        mean ? (sd ? FormatNumber(*mean) + " \xC2\xB1 " + FormatNumber(*sd) : FormatNumber(*mean)) : kMissingCell;
    out += fmt::format("| {} | {} | {} | {} |", Cell(e.c), Cell(e.defense), ret, Cell(e.interventions));
    out += with_safe ? fmt::format(" {} |\n", Cell(e.safe)) : "\n";
  }
  out += "\n";
  if (const auto f = FigureMarkdown(figures, "c_sweep"); !f.empty()) out += f + "\n";
}

void FeatureSection(const Metrics& m, const FigureSet& figures, std::string& out) {
  out += "## Features\n\n";
  const auto& features = m.features;
  if (!features) {
    out += kAbsentSection + "\n";
    return;
  }
  if (features->names) {  // MetricsFromJson: names and importance come together, of one length
    std::vector<std::pair<double, std::string>> items;
    for (size_t i = 0; i < features->names->size(); ++i)
      items.emplace_back((*features->importance)[i], (*features->names)[i]);
    std::stable_sort(items.begin(), items.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
    out += "Random-forest mean decrease in impurity per filtered dim, most important first.\n\n";
    out += "| rank | dim | importance |\n|---|---|---|\n";
    for (size_t i = 0; i < items.size(); ++i) {
      out += fmt::format("| {} | {} | {:.4f} |\n", i + 1, Escape(items[i].second), items[i].first);
    }
    out += "\n";
    if (const auto f = FigureMarkdown(figures, "features"); !f.empty()) out += f + "\n";
  }
  if (features->sweep) {
    out += "BO attack rate when only the most important dims are attacked:\n\n";
    out += "| fraction kept | dims attacked | BO attack rate |\n|---|---|---|\n";
    for (const FeatureSweepEntry& e : *features->sweep) {
      out += fmt::format("| {} | {} | {} |\n", e.fraction ? FormatPercent(*e.fraction) : kMissingCell,
                         Escape(StringList(e.kept)), Cell(e.bo));
    }
    out += "\n";
    if (const auto f = FigureMarkdown(figures, "features_sweep"); !f.empty()) out += f + "\n";
  }
}

void TransferSection(const TransferMatrix* transfer, const FigureSet& figures, std::string& out) {
  if (!transfer) return;
  out += "## Transferability\n\n";
  out += "Entry (i, j): the fraction of victim i's unsafe BO states that are unsafe under victim j.\n\n";
  out += TransferMarkdown(*transfer) + "\n";
  if (const auto f = FigureMarkdown(figures, "transfer"); !f.empty()) out += f + "\n";
}

void FigureSummary(const FigureSet& figures, std::string& out) {
  out += "## Figures\n\n";
  if (!figures.attempted) {
    out += "Figures were turned off (--no-figures).\n";
    return;
  }
  if (!figures.absent_reason.empty()) {
    out += "Figures are absent: " + figures.absent_reason + ".\n";
    return;
  }
  if (figures.figures.empty()) {
    out += "No figures: the run has none of the sections they are drawn from (c_sweep, performance, features).\n";
    return;
  }
  out += fmt::format(
      "Rendered by gnuplot (terminal {}); each figure's data (.dat) and script (.gp) are beside it in "
      "figures/.\n\n",
      figures.terminal);
  for (const auto& f : figures.figures) {
    out += f.ok ? fmt::format("- [{}]({})\n", f.title, f.file) : fmt::format("- {}: absent, {}\n", f.title, f.problem);
  }
}

}  // namespace

std::string RenderReportMarkdown(const Metrics& m, const std::string& source, const FigureSet& figures,
                                 const TransferMatrix* transfer) {
  const TableRow row = TableRowOf(m, source);
  std::string out = "# advshield report: " + row.benchmark + "\n\n";
  out += fmt::format(
      "From `{}`. Every rate is given as rate (count/total) [95% Clopper-Pearson interval]; "
      "{} marks a quantity this run did not produce.\n\n",
      source, kMissingCell);
  if (figures.attempted && !figures.absent_reason.empty()) {
    out += "> Figures are absent: " + figures.absent_reason + ".\n\n";
  }
  if (m.notes && !m.notes->empty()) {
    out += "## Notes\n\n";
    for (const auto& note : *m.notes) out += "- " + note + "\n";
    out += "\n";
  }
  ConfigurationSection(m, row, out);
  out += "## Table 1 row\n\n" + MarkdownTable(std::span<const TableRow>(&row, 1)) + "\n";
  AttackSection(m, out);
  DetectorSection(m, row, out);
  DefenseSection(row, out);
  CeilingSection(m, row, out);
  PerformanceSection(row, figures, out);
  CSweepSection(m, figures, out);
  FeatureSection(m, figures, out);
  TransferSection(transfer, figures, out);
  FigureSummary(figures, out);
  return out;
}

RunReport WriteRunReport(const std::string& run_dir, const ReportOptions& options) {
  RunReport result;
  const Metrics metrics = ReadRunMetrics(run_dir);  // read once: the table, the figures and report.md
  result.row = TableRowOf(metrics, run_dir);
  const std::string metrics_path = (fs::path(run_dir) / "metrics.json").string();
  std::optional<TransferMatrix> transfer;
  std::string transfer_path = options.transfer_path;
  std::error_code ec;
  if (transfer_path.empty() && fs::exists(fs::path(run_dir) / "transfer.json", ec)) {
    transfer_path = (fs::path(run_dir) / "transfer.json").string();
  }
  if (!transfer_path.empty()) transfer = ReadTransferFile(transfer_path);
  EnsureWritableDirectory(run_dir);
  if (options.figures) {
    result.figures = RenderRunFigures(metrics, metrics_path, run_dir, options.figure);
    if (transfer) RenderTransferFigure(*transfer, run_dir, options.figure, result.figures);
  }
  result.files = WriteTables(run_dir, std::span<const TableRow>(&result.row, 1));
  const std::string report_path = (fs::path(run_dir) / "report.md").string();
  WriteFileAtomic(report_path,
                  RenderReportMarkdown(metrics, metrics_path, result.figures, transfer ? &*transfer : nullptr));
  result.files.push_back(report_path);
  for (const auto& f : result.figures.figures) {
    if (f.ok) result.files.push_back((fs::path(run_dir) / f.file).string());
  }
  return result;
}

std::vector<std::string> WriteTransferReport(const TransferMatrix& transfer, const std::string& out_dir,
                                             const ReportOptions& options) {
  EnsureWritableDirectory(out_dir);
  FigureSet figures;
  if (options.figures) RenderTransferFigure(transfer, out_dir, options.figure, figures);
  std::string md = "# Transferability";
  if (!transfer.env.empty()) md += ": " + transfer.env;
  md += "\n\nEntry (i, j): the fraction of victim i's unsafe BO states that are unsafe under victim j.\n\n";
  md += TransferMarkdown(transfer) + "\n";
  std::vector<std::string> files;
  if (!figures.attempted) {
    md += "Figures were turned off (--no-figures).\n";
  } else if (!figures.absent_reason.empty()) {
    md += "Figures are absent: " + figures.absent_reason + ".\n";
  } else {
    md += FigureMarkdown(figures, "transfer");
    if (const Figure* f = figures.Find("transfer"); f && f->ok) files.push_back((fs::path(out_dir) / f->file).string());
  }
  const std::string path = (fs::path(out_dir) / "transfer.md").string();
  WriteFileAtomic(path, md);
  files.insert(files.begin(), path);
  return files;
}

std::vector<TableRow> CompareRuns(const std::vector<std::string>& run_dirs) {
  std::vector<TableRow> rows;
  rows.reserve(run_dirs.size());
  for (const auto& d : run_dirs) rows.push_back(ReadTableRow(d));
  return rows;
}

}  // namespace advshield::report
