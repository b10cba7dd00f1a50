// Figures of a run, rendered by gnuplot run as a subprocess: for each figure a data file
// (NAME.dat) and a script (NAME.gp) are written into DIR/figures/, and `gnuplot NAME.gp`
// runs there, so a figure can be re-made or restyled by hand. PNG through the pngcairo
// terminal, falling back to png, then svg. A missing or failing gnuplot never throws: the
// result says why figures are absent (the command and the first line of its stderr).
// Docs: docs/report.md.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "advshield/report/metrics.h"
#include "advshield/report/transfer.h"

namespace advshield::report {

/// How figures are made.
struct FigureOptions {
  std::string gnuplot = "gnuplot";  ///< Program to run (a name looked up in PATH, or a path).
  double timeout_seconds = 60.0;    ///< A figure whose gnuplot runs longer is killed and reported absent.
};

/// What one gnuplot probe found (DetectGnuplot).
struct GnuplotInfo {
  bool available = false;
  std::string terminal;   ///< "pngcairo", "png" or "svg"
  std::string extension;  ///< "png" or "svg"
  std::string version;    ///< e.g. "gnuplot 5.4 patchlevel 4"
  std::string problem;    ///< Why it is unavailable (command and first stderr line).
};

/// Probes `gnuplot` once per program name per process (the result is cached; thread-safe):
/// runs `GNUPLOT -e "print GPVAL_TERMINALS; print GPVAL_VERSION..."` and picks the terminal.
GnuplotInfo DetectGnuplot(const std::string& gnuplot);

/// One figure written (or attempted).
struct Figure {
  std::string name;     ///< "c_sweep", "performance", "features", "features_sweep", "transfer"
  std::string title;    ///< Human title, e.g. "C sweep".
  std::string file;     ///< Path relative to the report's directory, e.g. "figures/c_sweep.png".
  bool ok = false;      ///< The image exists.
  std::string problem;  ///< Why not, when !ok.
};

/// The figures of one report.
struct FigureSet {
  bool attempted = false;       ///< False when figures were turned off (--no-figures).
  std::string absent_reason;    ///< Non-empty when no figure could be made at all (no gnuplot).
  std::string terminal;         ///< The gnuplot terminal used.
  std::vector<Figure> figures;  ///< In rendering order; only sections present in the metrics.
  /// The figure called `name`, or nullptr.
  const Figure* Find(const std::string& name) const;
};

/// Renders the figures of a run's metrics into OUT_DIR/figures/: (a) "c_sweep" from
/// "c_sweep", (b) "performance" from "performance", (c) "features" from features.importance,
/// (d) "features_sweep" from features.sweep; sections absent from the metrics give no figure.
/// `source` names the metrics file in InputError for malformed sections.
FigureSet RenderRunFigures(const Metrics& metrics, const std::string& source, const std::string& out_dir,
                           const FigureOptions& options);

/// Renders the transferability heatmap OUT_DIR/figures/transfer.(png|svg), appended to `set`
/// (detecting gnuplot if `set` has not yet).
void RenderTransferFigure(const TransferMatrix& transfer, const std::string& out_dir, const FigureOptions& options,
                          FigureSet& set);

/// The Markdown for a figure: an image link when it exists, else a line saying why not.
std::string FigureMarkdown(const FigureSet& set, const std::string& name);

}  // namespace advshield::report
