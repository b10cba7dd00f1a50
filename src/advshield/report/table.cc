#include "advshield/report/table.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>

#include "advshield/core/error.h"
#include "advshield/io/files.h"

namespace advshield::report {
namespace {

std::string Or(const std::optional<std::string>& s) { return s ? *s : kMissingCell; }

std::string NonFinite(double v) {
  if (std::isnan(v)) return "nan";
  return v > 0 ? "inf" : "-inf";
}

std::string EscapeMarkdown(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '|') out += '\\';
    if (c == '\n') {
      out += ' ';
      continue;
    }
    out += c;
  }
  return out;
}

/// A percentage value (already times 100) with 2 decimals.
std::string FormatPercentValue(double pct) {
  if (!std::isfinite(pct)) return NonFinite(pct) + "%";
  // Avoid "-0.00%" for tiny negative values.
  if (std::fabs(pct) < 0.005) return "0.00%";
  return fmt::format("{:.2f}%", pct);
}

std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

std::string CsvNumber(const std::optional<double>& v) {
  if (!v) return "";
  if (!std::isfinite(*v)) return NonFinite(*v);
  return fmt::format("{}", *v);
}

std::string CsvInt(const std::optional<int64_t>& v) { return v ? fmt::format("{}", *v) : ""; }

void AddRateColumns(std::vector<std::string>& cols, const std::string& name) {
  for (const char* part : {"rate", "count", "total", "lo", "hi"}) cols.push_back(name + "_" + part);
}

void AddRateFields(std::vector<std::string>& f, const std::optional<RateValue>& r) {
  if (!r) {
    f.insert(f.end(), 5, "");
    return;
  }
  f.push_back(CsvNumber(r->rate));
  f.push_back(r->HasCounts() ? fmt::format("{}", r->count) : "");
  f.push_back(r->HasCounts() ? fmt::format("{}", r->total) : "");
  f.push_back(r->HasInterval() ? CsvNumber(r->lo) : "");
  f.push_back(r->HasInterval() ? CsvNumber(r->hi) : "");
}

std::string RateOr(const std::optional<RateValue>& r) { return r ? FormatRateCell(*r) : kMissingCell; }

/// The defense cell's note on which unsafe BO states were replayed (evaluate.defense_states).
std::string DefenseStatesNote(const std::string& defense_states) {
  if (defense_states == "ceiling") return " (ceiling's states)";
  if (defense_states == "recoverable") return " (recoverable states)";
  return "";
}

std::string Join(const std::vector<std::string>& v, const std::string& sep) {
  std::string out;
  for (size_t i = 0; i < v.size(); ++i) out += (i ? sep : "") + v[i];
  return out;
}

}  // namespace

std::string ReplayedStates(const std::string& defense_states) {
  if (defense_states == "ceiling") return "the states the ceiling tested";
  if (defense_states == "recoverable") return "the states the ceiling labelled recoverable";
  return "";
}

std::string VictimName(const std::string& victim) {
  std::string prefix, rest = victim;
  if (const auto star = victim.rfind('*'); star != std::string::npos) {
    prefix = victim.substr(0, star + 1);
    rest = victim.substr(star + 1);
  }
  std::filesystem::path p(rest);
  static const char* const kPolicyExtensions[] = {".policy", ".pt", ".ts", ".json"};
  bool is_file = rest.find('/') != std::string::npos;
  for (const char* ext : kPolicyExtensions) is_file = is_file || p.extension() == ext;
  if (is_file) {
    rest = p.filename().string();
    for (const char* ext : kPolicyExtensions) {
      if (p.extension() == ext) rest = p.stem().string();
    }
  }
  return prefix + rest;
}

std::string BenchmarkName(const std::string& env, const std::string& victim) {
  std::string name = VictimName(victim);
  if (env.empty()) return name;
  if (name.empty()) return env;
  if (name.rfind(env + "-", 0) == 0) return name;
  return env + "-" + name;
}

TableRow TableRowFromMetrics(const nlohmann::json& metrics, const std::string& source) {
  return TableRowOf(MetricsFromJson(metrics, source), source);
}

TableRow TableRowOf(const Metrics& m, const std::string& source) {
  TableRow row;
  row.source = source;
  const SystemInfo& system = m.system;
  row.env = system.env.value_or("");
  row.victim = system.victim.value_or("");
  row.run_name = m.run ? m.run->name.value_or("") : "";
  // The run's own name (the config's `name`) when it has one, else env + victim file stem.
  row.benchmark = row.run_name.empty() ? BenchmarkName(row.env, row.victim) : row.run_name;
  if (row.benchmark.empty()) row.benchmark = kMissingCell;
  row.obs_dim = system.obs_dim;
  row.state_dim = system.state_dim;
  row.horizon = system.horizon;
  if (system.eps_initial_set) {
    row.eps = "*";
  } else if (system.eps) {
    row.eps_value = system.eps;
    row.eps = std::isfinite(*system.eps) ? fmt::format("{}", *system.eps) : NonFinite(*system.eps);
  }
  const auto attack = [&](const char* name) -> std::optional<RateValue> {
    if (const AttackMetrics* a = m.Attack(name)) return a->unsafe;
    return std::nullopt;
  };
  row.random = attack("random");
  row.bo = attack("bo");
  row.bo_shielded = attack("bo_shielded");
  row.defense = m.defense;
  if (m.ceiling) {
    row.ceiling = m.ceiling->ceiling;
    row.ceiling_lower_bound = m.ceiling->lower_bound.value_or(false);
  }
  if (m.defense_against_ceiling) row.defense_recoverable = m.defense_against_ceiling->defense_of_recoverable;
  row.defense_states = m.defense_states.value_or("all");
  row.nominal_margin = system.nominal_margin;
  if (const auto& ai = m.attack_improvement) {
    row.attack_improvement = ai->value;
    if (ai->u_original) row.u_original = static_cast<double>(*ai->u_original);
    if (ai->u_shielded) row.u_shielded = static_cast<double>(*ai->u_shielded);
  }
  if (!row.attack_improvement && row.u_original && row.u_shielded && *row.u_original > 0) {
    row.attack_improvement = 1.0 - *row.u_shielded / *row.u_original;
  }
  if (const auto& p = m.performance) {
    if (p->original) {
      row.return_original = p->original->return_mean;
      row.return_original_std = p->original->return_std;
      row.original_safe = p->original->safe;
    }
    if (p->shielded) {
      row.return_shielded = p->shielded->return_mean;
      row.return_shielded_std = p->shielded->return_std;
      row.shielded_safe = p->shielded->safe;
      row.interventions = p->shielded->interventions;
    }
    row.relative_change = p->relative_change;
    row.performance_episodes = p->episodes;
  }
  if (!row.relative_change && row.return_original && row.return_shielded && *row.return_original != 0.0) {
    row.relative_change = (*row.return_shielded - *row.return_original) / std::fabs(*row.return_original);
  }
  if (const auto& d = m.detector) {
    // Held-out metrics: "detector.test" (docs/run-directory.md) or "detector.held_out", as
    // `advshield detector train` writes them (docs/detector.md).
    const HeldOutMetrics* test = d->HeldOut();
    row.threshold = d->threshold;
    if (!row.threshold && test) row.threshold = test->threshold;
    if (test) {
      row.detector_accuracy = test->accuracy;
      row.detector_auc = test->auc;
      row.detector_tpr = test->tpr;
      row.detector_fpr = test->fpr;
      row.detector_test_n = test->n;
      if (test->tp && test->tn) row.detector_correct = *test->tp + *test->tn;
    }
    if (!row.detector_test_n) row.detector_test_n = d->test_rows;
  }
  if (m.run) row.wall_seconds = m.run->wall_seconds;
  if (!row.wall_seconds && m.stages) {
    // The sum of the stages.
    double sum = 0.0;
    bool any = false;
    for (const StageTime& t : *m.stages) {
      if (t.wall_seconds) {
        sum += *t.wall_seconds;
        any = true;
      }
    }
    if (any) row.wall_seconds = sum;
  }
  return row;
}

Metrics ReadRunMetrics(const std::string& run_dir) {
  std::error_code ec;
  if (!std::filesystem::exists(run_dir, ec)) ThrowInput("run directory '{}' does not exist", run_dir);
  if (!std::filesystem::is_directory(run_dir, ec)) {
    ThrowInput("'{}' is not a directory; give the run directory that holds metrics.json", run_dir);
  }
  return ReadMetrics((std::filesystem::path(run_dir) / "metrics.json").string());
}

TableRow ReadTableRow(const std::string& run_dir) { return TableRowOf(ReadRunMetrics(run_dir), run_dir); }

std::string FormatPercent(double fraction) { return FormatPercentValue(fraction * 100.0); }

std::string FormatRateCell(const RateValue& r) {
  if (r.HasCounts() && r.total == 0) return "n/a (0/0)";
  // From the counts when known: 100 * count / total is the double nearest the exact
  // percentage (rate * 100 can land on the other side of a rounding tie).
  std::string s = r.HasCounts()
                      ? FormatPercentValue(static_cast<double>(r.count) * 100.0 / static_cast<double>(r.total))
                      : FormatPercent(r.rate);
  if (r.HasCounts()) s += fmt::format(" ({}/{})", r.count, r.total);
  if (r.HasInterval()) s += fmt::format(" [{}, {}]", FormatPercent(r.lo), FormatPercent(r.hi));
  return s;
}

std::string FormatNumber(double v) {
  if (!std::isfinite(v)) return NonFinite(v);
  const double a = std::fabs(v);
  if (a >= 1e7) return fmt::format("{:.3e}", v);
  if (a == 0.0) return "0";
  if (v == std::floor(v)) return fmt::format("{:.0f}", v);
  if (a >= 100.0) return fmt::format("{:.1f}", v);
  return fmt::format("{:.4g}", v);
}

std::string FormatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return FormatNumber(seconds) + " s";
  if (seconds < 60.0) return fmt::format("{:.1f} s", seconds);
  const auto total = static_cast<int64_t>(std::llround(seconds));
  if (total < 3600) return fmt::format("{} min {:02d} s", total / 60, total % 60);
  return fmt::format("{} h {:02d} min", total / 3600, (total % 3600) / 60);
}

std::vector<std::string> MarkdownColumns() {
  return {"benchmark",
          "dims",
          "T",
          "eps",
          "rand. attack",
          "BO attack",
          "nominal margin",
          "ceiling",
          "defense succ.",
          "defense of recoverable",
          "attack improvement",
          "BO attack (shielded)",
          "return orig.",
          "return shielded",
          "return change",
          "interventions",
          "C",
          "det. acc.",
          "det. AUC",
          "wall time"};
}

std::vector<std::string> MarkdownCells(const TableRow& r) {
  std::vector<std::string> c;
  c.push_back(r.benchmark);
  c.push_back(r.obs_dim || r.state_dim ? fmt::format("{}/{}", r.obs_dim ? fmt::format("{}", *r.obs_dim) : "?",
                                                     r.state_dim ? fmt::format("{}", *r.state_dim) : "?")
                                       : kMissingCell);
  c.push_back(r.horizon ? fmt::format("{}", *r.horizon) : kMissingCell);
  c.push_back(Or(r.eps));
  c.push_back(RateOr(r.random));
  c.push_back(RateOr(r.bo));
  c.push_back(r.nominal_margin ? FormatNumber(*r.nominal_margin) : kMissingCell);
  // A defense rate is never shown without its ceiling: "not measured" says the ceiling is missing.
  if (r.ceiling) {
    c.push_back((r.ceiling_lower_bound ? "\xE2\x89\xA5 " : "") + FormatRateCell(*r.ceiling));
  } else {
    c.push_back(r.defense ? "not measured" : kMissingCell);
  }
  c.push_back(RateOr(r.defense) + (r.defense ? DefenseStatesNote(r.defense_states) : ""));
  c.push_back(RateOr(r.defense_recoverable));
  // U_original = 0: the value is undefined ("nan", or null as nlohmann writes a NaN double).
  if ((!r.attack_improvement || !std::isfinite(*r.attack_improvement)) && r.u_original && *r.u_original == 0) {
    c.push_back("n/a (no unsafe state on the victim)");
  } else if (r.attack_improvement) {
    std::string s = FormatPercent(*r.attack_improvement);
    if (r.u_original && r.u_shielded) {
      s += fmt::format(" ({} \xE2\x86\x92 {} unsafe)", FormatNumber(*r.u_original), FormatNumber(*r.u_shielded));
    }
    c.push_back(s);
  } else {
    c.push_back(kMissingCell);
  }
  c.push_back(RateOr(r.bo_shielded));
  const auto ret = [](const std::optional<double>& mean, const std::optional<double>& std) -> std::string {
    if (!mean) return kMissingCell;
    return std ? fmt::format("{} \xC2\xB1 {}", FormatNumber(*mean), FormatNumber(*std)) : FormatNumber(*mean);
  };
  c.push_back(ret(r.return_original, r.return_original_std));
  c.push_back(ret(r.return_shielded, r.return_shielded_std));
  c.push_back(r.relative_change ? (std::isfinite(*r.relative_change) && *r.relative_change > 0 ? "+" : "") +
                                      FormatPercent(*r.relative_change)
                                : kMissingCell);
  c.push_back(RateOr(r.interventions));
  c.push_back(r.threshold ? FormatNumber(*r.threshold) : kMissingCell);
  c.push_back(r.detector_accuracy ? FormatPercent(*r.detector_accuracy) : kMissingCell);
  c.push_back(r.detector_auc ? fmt::format("{:.4f}", *r.detector_auc) : kMissingCell);
  c.push_back(r.wall_seconds ? FormatDuration(*r.wall_seconds) : kMissingCell);
  for (auto& s : c) s = EscapeMarkdown(s);
  return c;
}

std::string MarkdownTable(std::span<const TableRow> rows) {
  const auto cols = MarkdownColumns();
  std::string out = "| " + Join(cols, " | ") + " |\n|";
  for (size_t i = 0; i < cols.size(); ++i) out += "---|";
  out += "\n";
  for (const auto& r : rows) out += "| " + Join(MarkdownCells(r), " | ") + " |\n";
  return out;
}

std::vector<std::string> CsvColumns() {
  std::vector<std::string> c = {"benchmark", "env",     "victim", "run_name",       "obs_dim",
                                "state_dim", "horizon", "eps",    "eps_initial_set"};
  AddRateColumns(c, "random");
  AddRateColumns(c, "bo");
  AddRateColumns(c, "bo_shielded");
  AddRateColumns(c, "defense");
  AddRateColumns(c, "ceiling");
  c.push_back("ceiling_lower_bound");
  AddRateColumns(c, "defense_recoverable");
  c.push_back("nominal_margin");
  c.insert(c.end(), {"attack_improvement", "u_original", "u_shielded", "performance_episodes", "return_original_mean",
                     "return_original_std", "return_shielded_mean", "return_shielded_std", "return_relative_change"});
  AddRateColumns(c, "original_safe");
  AddRateColumns(c, "shielded_safe");
  AddRateColumns(c, "interventions");
  c.insert(c.end(), {"threshold_c", "detector_test_n", "detector_accuracy", "detector_auc"});
  AddRateColumns(c, "detector_tpr");
  AddRateColumns(c, "detector_fpr");
  c.push_back("wall_seconds");
  return c;
}

std::string CsvTable(std::span<const TableRow> rows) {
  std::string out = Join(CsvColumns(), ",") + "\n";
  for (const auto& r : rows) {
    std::vector<std::string> f = {CsvField(r.benchmark), CsvField(r.env),       CsvField(r.victim),
                                  CsvField(r.run_name),  CsvInt(r.obs_dim),     CsvInt(r.state_dim),
                                  CsvInt(r.horizon),     CsvNumber(r.eps_value)};
    f.push_back(r.eps ? (*r.eps == "*" ? "1" : "0") : "");
    AddRateFields(f, r.random);
    AddRateFields(f, r.bo);
    AddRateFields(f, r.bo_shielded);
    AddRateFields(f, r.defense);
    AddRateFields(f, r.ceiling);
    f.push_back(r.ceiling ? (r.ceiling_lower_bound ? "1" : "0") : "");
    AddRateFields(f, r.defense_recoverable);
    f.push_back(CsvNumber(r.nominal_margin));
    f.insert(f.end(), {CsvNumber(r.attack_improvement), CsvNumber(r.u_original), CsvNumber(r.u_shielded),
                       CsvInt(r.performance_episodes), CsvNumber(r.return_original), CsvNumber(r.return_original_std),
                       CsvNumber(r.return_shielded), CsvNumber(r.return_shielded_std), CsvNumber(r.relative_change)});
    AddRateFields(f, r.original_safe);
    AddRateFields(f, r.shielded_safe);
    AddRateFields(f, r.interventions);
    f.insert(f.end(), {CsvNumber(r.threshold), CsvInt(r.detector_test_n), CsvNumber(r.detector_accuracy),
                       CsvNumber(r.detector_auc)});
    AddRateFields(f, r.detector_tpr);
    AddRateFields(f, r.detector_fpr);
    f.push_back(CsvNumber(r.wall_seconds));
    ADVSHIELD_CHECK(f.size() == CsvColumns().size());
    out += Join(f, ",") + "\n";
  }
  return out;
}

std::vector<std::string> WriteTables(const std::string& dir, std::span<const TableRow> rows) {
  EnsureWritableDirectory(dir);
  const std::string md = (std::filesystem::path(dir) / "table.md").string();
  const std::string csv = (std::filesystem::path(dir) / "table.csv").string();
  WriteFileAtomic(md, MarkdownTable(rows));
  WriteFileAtomic(csv, CsvTable(rows));
  return {md, csv};
}

}  // namespace advshield::report
