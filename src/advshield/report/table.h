// The results table (the paper's Table 1 columns plus counts, intervals, returns,
// interventions, detector quality and wall time): one TableRow per run, built from the run's
// metrics.json (docs/run-directory.md), written as Markdown (table.md) and CSV (table.csv).
// Docs: docs/report.md.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "advshield/report/metrics.h"

namespace advshield::report {

/// The cell text for a value that a run did not produce (a disabled stage): an em dash.
inline constexpr const char* kMissingCell = "\xE2\x80\x94";

/// One row of the results table. Every optional is empty when the run's metrics.json lacks
/// the section it comes from.
struct TableRow {
  std::string source;                            ///< Where the row was read from (run directory or file).
  std::string benchmark;                         ///< "<env>-<victim name>", e.g. "pendulum-ddpg".
  std::string env;                               ///< system.env
  std::string victim;                            ///< system.victim (the policy argument)
  std::string run_name;                          ///< run.name ("" when absent)
  std::optional<int64_t> obs_dim, state_dim;     ///< system.obs_dim / state_dim
  std::optional<int64_t> horizon;                ///< T, system.horizon (steps)
  std::optional<std::string> eps;                ///< "*" or the number as written (shortest form)
  std::optional<double> eps_value;               ///< eps when it is a number
  std::optional<RateValue> random;               ///< attacks.random: random attack rate
  std::optional<RateValue> bo;                   ///< attacks.bo: BO attack rate on the victim
  std::optional<RateValue> bo_shielded;          ///< attacks.bo_shielded: BO attack rate on the shield
  std::optional<RateValue> defense;              ///< defense success rate
  std::string defense_states = "all";            ///< evaluate.defense_states: all, ceiling or recoverable
  std::optional<RateValue> ceiling;              ///< ceiling.ceiling: recoverable / tested BO unsafe states
  bool ceiling_lower_bound = false;              ///< ceiling.lower_bound (sampling certificates only)
  std::optional<RateValue> defense_recoverable;  ///< defense_against_ceiling.defense_of_recoverable
  std::optional<double> nominal_margin;          ///< system.nominal_margin: min L(phi) on the nominal trajectory
  std::optional<double> attack_improvement;      ///< 1 - U_shielded / U_original (fraction)
  std::optional<double> u_original, u_shielded;  ///< unsafe evaluations found by the BO attacks
  std::optional<double> return_original, return_original_std;  ///< performance.original
  std::optional<double> return_shielded, return_shielded_std;  ///< performance.shielded
  std::optional<double> relative_change;                       ///< (shielded - original) / |original| (fraction)
  std::optional<RateValue> original_safe, shielded_safe;       ///< performance.*.safe
  std::optional<RateValue> interventions;                      ///< performance.shielded.interventions (steps)
  std::optional<int64_t> performance_episodes;                 ///< performance.episodes
  std::optional<double> threshold;                             ///< detector.threshold (C)
  // The detector fields are read from "detector.test" or, as `advshield detector train`
  // writes them (docs/detector.md), "detector.held_out".
  std::optional<double> detector_accuracy;              ///< detector.test.accuracy (fraction)
  std::optional<int64_t> detector_test_n;               ///< detector.test.n (held-out observations)
  std::optional<int64_t> detector_correct;              ///< tp + tn when the confusion counts are given
  std::optional<double> detector_auc;                   ///< detector.test.auc
  std::optional<RateValue> detector_tpr, detector_fpr;  ///< detector.test.tpr / fpr
  std::optional<double> wall_seconds;                   ///< run.wall_seconds, else the sum of stages.*.wall_seconds
};

/// The victim's short name from a policy argument: the file stem for a path
/// ("zoo/pendulum-ddpg/pendulum-ddpg.policy" -> "pendulum-ddpg"), the argument itself for a
/// builtin ("lqr", "0.35*lqr"); a scale prefix "F*" is kept.
std::string VictimName(const std::string& victim);

/// "<env>-<victim name>", without repeating the env when the victim name starts with
/// "<env>-" ("pendulum" + "pendulum-ddpg" -> "pendulum-ddpg").
std::string BenchmarkName(const std::string& env, const std::string& victim);

/// The row of one run from its parsed metrics.json. `source` names the file in errors.
/// InputError when "system" is absent or a present value has the wrong type.
TableRow TableRowFromMetrics(const nlohmann::json& metrics, const std::string& source);
/// The row of one run from its typed metrics; `source` goes into TableRow::source.
TableRow TableRowOf(const Metrics& metrics, const std::string& source);

/// Reads RUN_DIR/metrics.json and builds its row (InputError for a missing directory or file,
/// invalid JSON, or no "system").
TableRow ReadTableRow(const std::string& run_dir);
/// RUN_DIR/metrics.json, typed (the errors of ReadTableRow).
Metrics ReadRunMetrics(const std::string& run_dir);

/// Which unsafe BO states a defense was replayed on, for evaluate.defense_states "ceiling" and
/// "recoverable" ("the states the ceiling tested", "... labelled recoverable"); "" for "all".
std::string ReplayedStates(const std::string& defense_states);

/// A percentage with 2 decimals: 0.0805 -> "8.05%" ("nan%" and "inf%" for non-finite).
std::string FormatPercent(double fraction);

/// "rate (count/total) [lo, hi]" in percent: "8.05% (644/8000) [7.46%, 8.67%]"; parts that
/// the rate object lacks are left out; total 0 gives "n/a (0/0)".
std::string FormatRateCell(const RateValue& r);

/// A number for a table cell: integers as such, else 4 significant digits, 1 decimal above 100
/// (-152.34 -> "-152.3", 0.123456 -> "0.1235").
std::string FormatNumber(double v);

/// Seconds as "42.0 s", "12 min 03 s" or "1 h 02 min".
std::string FormatDuration(double seconds);

/// The Markdown header names of the table (in column order).
std::vector<std::string> MarkdownColumns();

/// The Markdown cells of one row, in MarkdownColumns() order ("—" for missing values).
std::vector<std::string> MarkdownCells(const TableRow& row);

/// A Markdown table with a header and one line per row (table.md).
std::string MarkdownTable(std::span<const TableRow> rows);

/// The CSV header names (one numeric column per quantity; rates as _rate, _count, _total,
/// _lo, _hi).
std::vector<std::string> CsvColumns();

/// A CSV table (RFC 4180 quoting) with a header and one line per row (table.csv). Missing
/// values are empty fields; non-finite numbers are "inf", "-inf", "nan".
std::string CsvTable(std::span<const TableRow> rows);

/// Writes DIR/table.md and DIR/table.csv atomically; returns their paths.
std::vector<std::string> WriteTables(const std::string& dir, std::span<const TableRow> rows);

}  // namespace advshield::report
