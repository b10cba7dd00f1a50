// advshield report: table.md, table.csv, report.md and figures of a run directory, or one
// table comparing several runs (docs/report.md).
#include <fmt/format.h>

#include <iostream>

#include "advshield/core/error.h"
#include "advshield/report/report.h"
#include "command.h"

namespace advshield::cli {
namespace {

struct ReportFlags {
  std::vector<std::string> run_dirs;
  bool compare = false;
  std::string out;
  bool no_figures = false;
  std::string gnuplot = "gnuplot";
  std::string transfer;
};

int RunCompare(const ReportFlags& f, const report::ReportOptions& options) {
  const auto rows = report::CompareRuns(f.run_dirs);
  std::optional<report::TransferMatrix> transfer;
  if (!f.transfer.empty()) transfer = report::ReadTransferFile(f.transfer);
  std::cout << report::MarkdownTable(rows);
  if (transfer)
    std::cout << "\nTransferability (row i: adversarial states of victim i; column j: unsafe under j)\n\n"
              << report::TransferMarkdown(*transfer);
  if (f.out.empty()) return 0;
  const auto files = report::WriteTables(f.out, rows);
  for (const auto& p : files) fmt::print(stderr, "wrote {}\n", p);
  if (transfer) {
    for (const auto& p : report::WriteTransferReport(*transfer, f.out, options)) fmt::print(stderr, "wrote {}\n", p);
  }
  return 0;
}

int RunReport(const ReportFlags& f) {
  report::ReportOptions options;
  options.figures = !f.no_figures;
  options.figure.gnuplot = f.gnuplot;
  options.transfer_path = f.transfer;
  if (f.run_dirs.empty()) ThrowInput("advshield report needs a RUN_DIR (the --out of `advshield run`)");
  if (f.compare) return RunCompare(f, options);
  if (f.run_dirs.size() != 1) {
    ThrowInput("advshield report takes one RUN_DIR, got {}; use --compare RUN_DIR... to put runs side by side",
               f.run_dirs.size());
  }
  if (!f.out.empty()) ThrowInput("--out is for --compare; a single run's report is written into its RUN_DIR");
  const auto result = report::WriteRunReport(f.run_dirs[0], options);
  std::cout << report::MarkdownTable(std::span<const report::TableRow>(&result.row, 1));
  for (const auto& p : result.files) fmt::print(stderr, "wrote {}\n", p);
  if (!result.figures.absent_reason.empty()) fmt::print(stderr, "figures absent: {}\n", result.figures.absent_reason);
  for (const auto& fig : result.figures.figures) {
    if (!fig.ok) fmt::print(stderr, "figure {} absent: {}\n", fig.name, fig.problem);
  }
  return 0;
}

RegisterCommand reg("report", "Tables, report.md and figures of a run directory, or --compare several runs",
                    [](CLI::App& app) -> std::function<int()> {
                      auto f = std::make_shared<ReportFlags>();
                      app.add_option("RUN_DIR", f->run_dirs, "Run directory (several with --compare)");
                      app.add_flag("--compare", f->compare, "One table with a row per RUN_DIR (Markdown to stdout)");
                      app.add_option("--out", f->out, "With --compare: also write table.md and table.csv here");
                      app.add_flag("--no-figures", f->no_figures, "Do not run gnuplot");
                      app.add_option("--gnuplot", f->gnuplot, "The gnuplot program")->capture_default_str();
                      app.add_option("--transfer", f->transfer,
                                     "A transfer.json (advshield transfer) to include; default RUN_DIR/transfer.json");
                      return [f] { return RunReport(*f); };
                    });

}  // namespace
}  // namespace advshield::cli
