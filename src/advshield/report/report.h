// The report of a run directory (docs/report.md): table.md, table.csv, report.md and
// figures/ written into the run directory from its metrics.json (docs/run-directory.md),
// and the side-by-side comparison of several runs.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "advshield/report/figures.h"
#include "advshield/report/table.h"
#include "advshield/report/transfer.h"

namespace advshield::report {

/// How a report is made.
struct ReportOptions {
  bool figures = true;        ///< False: no gnuplot, report.md says figures were turned off.
  FigureOptions figure;       ///< gnuplot program.
  std::string transfer_path;  ///< A transfer.json to include; "" = RUN_DIR/transfer.json if present.
};

/// What WriteRunReport produced.
struct RunReport {
  TableRow row;                    ///< The run's table row.
  FigureSet figures;               ///< Figures made (or why not).
  std::vector<std::string> files;  ///< Paths written.
};

/// The text of report.md for one run: title, configuration (env, victim, spec, eps, seed,
/// version, wall time per stage), the table row, attacks, detector, defense, performance,
/// interventions, C sweep, features, transferability (when `transfer` is non-null), and the
/// figures with links relative to the run directory. `source` names the metrics file.
std::string RenderReportMarkdown(const Metrics& metrics, const std::string& source, const FigureSet& figures,
                                 const TransferMatrix* transfer);

/// Reads RUN_DIR/metrics.json and writes RUN_DIR/{table.md, table.csv, report.md, figures/}.
/// InputError for a missing directory, an unreadable or non-JSON metrics.json, one without
/// "system", or malformed present sections. A missing or failing gnuplot is not an error.
RunReport WriteRunReport(const std::string& run_dir, const ReportOptions& options);

/// Writes OUT_DIR/transfer.md (the matrix and its heatmap, or why the figure is absent) and
/// OUT_DIR/figures/transfer.(png|svg); returns the paths written.
std::vector<std::string> WriteTransferReport(const TransferMatrix& transfer, const std::string& out_dir,
                                             const ReportOptions& options);

/// The rows of several runs (in the order given) for `advshield report --compare`.
std::vector<TableRow> CompareRuns(const std::vector<std::string>& run_dirs);

}  // namespace advshield::report
