#include "advshield/report/figures.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <sstream>

#include "advshield/core/cluster.h"
#include "advshield/core/error.h"
#include "advshield/io/files.h"
#include "advshield/report/metrics.h"
#include "advshield/report/table.h"

extern char** environ;

namespace advshield::report {
namespace {

namespace fs = std::filesystem;

/// The outcome of running a program to completion.
struct ProcessResult {
  std::string spawn_error;  ///< Non-empty when the program could not be started.
  int exit_code = -1;       ///< Exit status (-1 when killed by a signal).
  int signal = 0;           ///< The terminating signal, 0 if it exited.
  std::string output;       ///< stdout and stderr, interleaved.
  bool timed_out = false;   ///< Killed after the timeout.
};

/// Runs `args` (args[0] looked up in PATH) in directory `cwd` with stdin from /dev/null and
/// stdout/stderr captured, and waits for it (killing it after `timeout_seconds`).
ProcessResult RunProcess(const std::vector<std::string>& args, const std::string& cwd, double timeout_seconds) {
  ProcessResult result;
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    result.spawn_error = fmt::format("pipe: {}", std::strerror(errno));
    return result;
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, fds[1], 1);
  posix_spawn_file_actions_adddup2(&actions, fds[1], 2);
  if (!cwd.empty()) posix_spawn_file_actions_addchdir_np(&actions, cwd.c_str());
  std::vector<char*> argv;
  argv.reserve(args.size() + 1);
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(fds[1]);
  if (rc != 0) {
    ::close(fds[0]);
    result.spawn_error = std::strerror(rc);
    return result;
  }
  // Read until EOF; a program that outlives the deadline is killed.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_seconds);
  char buf[4096];
  for (;;) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      ::kill(pid, SIGKILL);
      result.timed_out = true;
      break;
    }
    pollfd pfd{fds[0], POLLIN, 0};
    const int ready = ::poll(&pfd, 1, static_cast<int>(std::min<int64_t>(left.count(), 1000)));
    if (ready < 0 && errno != EINTR) break;
    if (ready <= 0) continue;
    const ssize_t n = ::read(fds[0], buf, sizeof buf);
    if (n > 0) {
      if (result.output.size() < (1u << 20)) result.output.append(buf, static_cast<size_t>(n));
    } else if (n == 0 || errno != EINTR) {
      break;
    }
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status)) {
    result.exit_code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    result.signal = WTERMSIG(status);
  }
  return result;
}

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

/// True when `line` contains "line N:" (gnuplot's location of an error in a script).
bool HasLineLocation(const std::string& line) {
  for (size_t p = line.find("line "); p != std::string::npos; p = line.find("line ", p + 1)) {
    size_t q = p + 5;
    while (q < line.size() && std::isdigit(static_cast<unsigned char>(line[q]))) ++q;
    if (q > p + 5 && q < line.size() && line[q] == ':') return true;
  }
  return false;
}

/// The line of gnuplot's output that says what went wrong: the first `"file" line N: ...`
/// that is not a warning, else the first such line, else the first non-empty line.
std::string ErrorLine(const std::string& output) {
  std::istringstream in(output);
  std::string line, first_nonempty, first_located;
  while (std::getline(in, line)) {
    line = Trim(line);
    if (line.empty()) continue;
    if (first_nonempty.empty()) first_nonempty = line;
    if (HasLineLocation(line)) {
      if (line.find("warning:") == std::string::npos) return line;
      if (first_located.empty()) first_located = line;
    }
  }
  if (!first_located.empty()) return first_located;
  return first_nonempty.empty() ? "(no output)" : first_nonempty;
}

std::string CommandText(const std::vector<std::string>& args) {
  std::string s;
  for (const auto& a : args) {
    const bool quote = a.find_first_of(" \t'\"$;") != std::string::npos;
    s += (s.empty() ? "" : " ") + (quote ? "'" + a + "'" : a);
  }
  return s;
}

std::string Failure(const std::vector<std::string>& args, const ProcessResult& r) {
  if (!r.spawn_error.empty()) return fmt::format("cannot run `{}`: {}", CommandText(args), r.spawn_error);
  if (r.timed_out) return fmt::format("`{}` did not finish within the timeout and was killed", CommandText(args));
  if (r.signal != 0) return fmt::format("`{}` was killed by signal {}", CommandText(args), r.signal);
  return fmt::format("`{}` exited with status {}: {}", CommandText(args), r.exit_code, ErrorLine(r.output));
}

constexpr double kProbeTimeoutSeconds = 20.0;

GnuplotInfo Probe(const std::string& gnuplot) {
  GnuplotInfo info;
  const std::vector<std::string> args = {gnuplot, "-e", "print GPVAL_TERMINALS; print GPVAL_VERSION, GPVAL_PATCHLEVEL"};
  const ProcessResult r = RunProcess(args, "", kProbeTimeoutSeconds);
  if (!r.spawn_error.empty() || r.signal != 0 || r.exit_code != 0) {
    info.problem = Failure(args, r);
    return info;
  }
  std::istringstream in(r.output);
  std::string terminals, version;
  std::getline(in, terminals);
  std::getline(in, version);
  std::istringstream words(terminals);
  std::vector<std::string> names;
  for (std::string w; words >> w;) names.push_back(w);
  const auto has = [&](const char* t) { return std::find(names.begin(), names.end(), t) != names.end(); };
  for (const char* t : {"pngcairo", "png", "svg"}) {
    if (has(t)) {
      info.terminal = t;
      break;
    }
  }
  if (info.terminal.empty()) {
    info.problem = fmt::format("`{}` offers none of the terminals pngcairo, png, svg (it printed: {})",
                               CommandText(args), ErrorLine(r.output));
    return info;
  }
  info.available = true;
  info.extension = info.terminal == "svg" ? "svg" : "png";
  std::istringstream vw(version);
  std::string major, patch;
  vw >> major >> patch;
  info.version = fmt::format("gnuplot {} patchlevel {}", major, patch);
  return info;
}

/// A gnuplot single-quoted string literal ('' stands for ').
std::string Quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += '\'';
    if (c == '\n') {
      out += ' ';
      continue;
    }
    out += c;
  }
  return out + "'";
}

/// A data-file value: "?" (declared missing) for absent or non-finite values.
std::string Dat(const std::optional<double>& v) {
  if (!v || !std::isfinite(*v)) return "?";
  return fmt::format("{}", *v);
}

bool AnyFinite(const std::vector<std::optional<double>>& v) {
  return std::any_of(v.begin(), v.end(), [](const auto& x) { return x && std::isfinite(*x); });
}

/// Renders one figure: writes NAME.dat and NAME.gp (atomically) into `fig_dir`, runs gnuplot
/// there and checks that the image appeared.
class Renderer {
 public:
  Renderer(const GnuplotInfo& info, const FigureOptions& options, std::string fig_dir)
      : info_(info), options_(options), fig_dir_(std::move(fig_dir)) {}

  Figure Render(const std::string& name, const std::string& title, const std::string& data, int width, int height,
                const std::string& body) {
    Figure f;
    f.name = name;
    f.title = title;
    const std::string image = name + "." + info_.extension;
    f.file = "figures/" + image;
    const std::string image_path = (fs::path(fig_dir_) / image).string();
    if (!cluster::IsRoot()) {  // rank 0 alone writes a run's files (core/cluster.h)
      f.ok = true;
      return f;
    }
    std::error_code ec;
    fs::remove(image_path, ec);  // never embed a stale image from an earlier report
    std::string script = fmt::format("# {} ({}); run `gnuplot {}.gp` in this directory to remake {}\n", title,
                                     "advshield report", name, image);
    if (info_.terminal == "pngcairo") {
      script += fmt::format("set terminal pngcairo size {},{} font 'sans,10'\n", width, height);
    } else {
      script += fmt::format("set terminal {} size {},{}\n", info_.terminal, width, height);
    }
    script += "set termoption noenhanced\n";
    script += fmt::format("set output {}\n", Quote(image));
    script += "set datafile missing '?'\n";
    script += body;
    script += "set output\n";
    WriteFileAtomic((fs::path(fig_dir_) / (name + ".dat")).string(), data);
    WriteFileAtomic((fs::path(fig_dir_) / (name + ".gp")).string(), script);
    // gnuplot runs in fig_dir_: a relative program path ("./bin/gnuplot") is made absolute.
    std::string program = options_.gnuplot;
    if (program.find('/') != std::string::npos) program = fs::absolute(program, ec).string();
    const std::vector<std::string> args = {program, name + ".gp"};
    const ProcessResult r = RunProcess(args, fig_dir_, options_.timeout_seconds);
    if (!r.spawn_error.empty() || r.signal != 0 || r.exit_code != 0) {
      f.problem = Failure(args, r) + fmt::format(" (in {})", fig_dir_);
      fs::remove(image_path, ec);
      return f;
    }
    if (!fs::exists(image_path, ec) || fs::file_size(image_path, ec) == 0) {
      f.problem = fmt::format("`{}` (in {}) succeeded but wrote no {}", CommandText(args), fig_dir_, image);
      return f;
    }
    f.ok = true;
    return f;
  }

 private:
  const GnuplotInfo& info_;
  const FigureOptions& options_;
  std::string fig_dir_;
};

/// Prepares DIR/figures and the renderer; false (with set.absent_reason) when gnuplot is
/// unavailable.
bool Begin(FigureSet& set, const std::string& out_dir, const FigureOptions& options, GnuplotInfo& info,
           std::string& fig_dir) {
  set.attempted = true;
  info = DetectGnuplot(options.gnuplot);
  if (!info.available) {
    set.absent_reason = "gnuplot is not available: " + info.problem;
    return false;
  }
  set.terminal = info.terminal;
  fig_dir = (fs::path(out_dir) / "figures").string();
  EnsureWritableDirectory(fig_dir);
  return true;
}

/// (a) The C sweep figure; nullopt when the metrics have no usable "c_sweep".
std::optional<Figure> CSweepFigure(const Metrics& m, const std::string& benchmark, Renderer& renderer) {
  if (!m.c_sweep) return std::nullopt;
  std::vector<std::optional<double>> c, d, dlo, dhi, rm, rs, iv, ilo, ihi;
  for (const SweepEntry& e : *m.c_sweep) {
    c.push_back(e.c);
    const auto& def = e.defense;
    d.push_back(def ? std::optional(def->rate) : std::nullopt);
    dlo.push_back(def && def->HasInterval() ? std::optional(def->lo) : d.back());
    dhi.push_back(def && def->HasInterval() ? std::optional(def->hi) : d.back());
    rm.push_back(e.return_mean);
    rs.push_back(e.return_std);
    if (!rs.back() && rm.back()) rs.back() = 0.0;
    const auto& inter = e.interventions;
    iv.push_back(inter ? std::optional(inter->rate) : std::nullopt);
    ilo.push_back(inter && inter->HasInterval() ? std::optional(inter->lo) : iv.back());
    ihi.push_back(inter && inter->HasInterval() ? std::optional(inter->hi) : iv.back());
  }
  if (!AnyFinite(c)) return std::nullopt;
  std::string data =
      "# c defense_rate defense_lo defense_hi return_mean return_std interventions_rate interventions_lo "
      "interventions_hi\n";
  for (size_t i = 0; i < c.size(); ++i) {
    data += fmt::format("{} {} {} {} {} {} {} {} {}\n", Dat(c[i]), Dat(d[i]), Dat(dlo[i]), Dat(dhi[i]), Dat(rm[i]),
                        Dat(rs[i]), Dat(iv[i]), Dat(ilo[i]), Dat(ihi[i]));
  }
  std::vector<std::string> panels;
  if (AnyFinite(d)) {
    panels.push_back(
        "set key bottom right\nset ylabel 'defense success (%)'\n"
        "plot 'c_sweep.dat' using 1:($2*100):($3*100):($4*100) with yerrorlines pt 7 lc rgb '#1f77b4' "
        "title 'defense success rate, 95% CI'\n");
  }
  if (AnyFinite(rm)) {
    panels.push_back(
        "set key top right\nset ylabel 'return'\n"
        "plot 'c_sweep.dat' using 1:5:6 with yerrorlines pt 7 lc rgb '#2ca02c' title 'mean return +- std'\n");
  }
  if (AnyFinite(iv)) {
    panels.push_back(
        "set key top left\nset ylabel 'interventions (% of steps)'\n"
        "plot 'c_sweep.dat' using 1:($7*100):($8*100):($9*100) with yerrorlines pt 7 lc rgb '#d62728' "
        "title 'intervention fraction, 95% CI'\n");
  }
  if (panels.empty()) return std::nullopt;
  std::string body = fmt::format("set multiplot layout {},1 title {}\n", panels.size(),
                                 Quote("C sweep: " + benchmark + " (the detector fires iff S_safe <= S_unsafe + C)"));
  body += "set grid\nset xlabel 'C'\nset offsets 0, 0, graph 0.08, graph 0.08\n";
  for (const auto& p : panels) body += p;
  body += "unset multiplot\n";
  return renderer.Render("c_sweep", "C sweep", data, 800, 280 * static_cast<int>(panels.size()) + 60, body);
}

}  // namespace

const Figure* FigureSet::Find(const std::string& name) const {
  for (const auto& f : figures) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

GnuplotInfo DetectGnuplot(const std::string& gnuplot) {
  static std::mutex mutex;
  static std::map<std::string, GnuplotInfo> cache;
  std::lock_guard<std::mutex> lock(mutex);
  const auto it = cache.find(gnuplot);
  if (it != cache.end()) return it->second;
  return cache[gnuplot] = Probe(gnuplot);
}

FigureSet RenderRunFigures(const Metrics& m, const std::string& source, const std::string& out_dir,
                           const FigureOptions& options) {
  FigureSet set;
  GnuplotInfo info;
  std::string fig_dir;
  if (!Begin(set, out_dir, options, info, fig_dir)) return set;
  Renderer renderer(info, options, fig_dir);
  const std::string benchmark = TableRowOf(m, source).benchmark;

  // (a) C sweep.
  if (auto f = CSweepFigure(m, benchmark, renderer)) set.figures.push_back(std::move(*f));

  // (b) Return of the original and the shielded policy.
  {
    const PerformanceMetrics p = m.performance.value_or(PerformanceMetrics{});
    const PolicyPerformance orig = p.original.value_or(PolicyPerformance{});
    const PolicyPerformance shd = p.shielded.value_or(PolicyPerformance{});
    const auto om = orig.return_mean;
    const auto sm = shd.return_mean;
    if (om || sm) {
      const auto os = orig.return_std.value_or(0.0);
      const auto ss = shd.return_std.value_or(0.0);
      const auto episodes = p.episodes;
      const std::string data =
          fmt::format("# index return_mean return_std\n0 {} {}\n1 {} {}\n", Dat(om), Dat(os), Dat(sm), Dat(ss));
      std::string body = fmt::format("set title {}\n", Quote("Return: " + benchmark));
      body += fmt::format("set ylabel {}\n",
                          Quote(episodes ? fmt::format("return (mean +- std over {} episodes)", *episodes)
                                         : std::string("return (mean +- std)")));
      // Bars grow from 0: keep 0 on the axis (returns are often all negative).
      const double lo = std::min(om.value_or(0.0) - os, sm.value_or(0.0) - ss);
      const double hi = std::max(om.value_or(0.0) + os, sm.value_or(0.0) + ss);
      if (std::isfinite(lo) && std::isfinite(hi)) {
        body += hi <= 0.0 ? "set yrange [*:0]\n" : (lo >= 0.0 ? "set yrange [0:*]\n" : "");
      }
      body += "set offsets 0, 0, graph 0.05, graph 0.05\n";
      body +=
          "set style fill solid 0.7 border -1\nset boxwidth 0.5\nset xrange [-0.6:1.6]\n"
          "set xtics ('original' 0, 'shielded' 1)\nset grid ytics\nset xzeroaxis lt -1\n"
          "plot 'performance.dat' using 1:2 with boxes lc rgb '#1f77b4' notitle, \\\n"
          "     '' using 1:2:3 with yerrorbars lc rgb 'black' pt 0 lw 1.5 notitle\n";
      set.figures.push_back(renderer.Render("performance", "Return, original vs shielded", data, 640, 440, body));
    }
  }

  // (c) Feature importance and (d) BO attack rate against the fraction of features kept.
  if (const auto& features = m.features) {
    if (features->names) {  // MetricsFromJson: names and importance come together, of one length
      std::vector<std::pair<double, std::string>> items;
      for (size_t i = 0; i < features->names->size(); ++i) {
        items.emplace_back((*features->importance)[i], (*features->names)[i]);
      }
      std::stable_sort(items.begin(), items.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
      if (!items.empty()) {
        std::string data = "# rank importance name (sorted by importance)\n";
        std::string tics;
        for (size_t i = 0; i < items.size(); ++i) {
          data += fmt::format("{} {} # {}\n", i, Dat(items[i].first), items[i].second);
          tics += fmt::format("{}{} {}", i ? ", " : "", Quote(items[i].second), i);
        }
        std::string body = fmt::format("set title {}\n", Quote("Feature importance (forest MDI): " + benchmark));
        body += fmt::format("set xtics ({}) rotate by -45\n", tics);
        body += fmt::format("set xrange [-0.6:{}]\nset yrange [0:*]\nset offsets 0, 0, graph 0.08, 0\n",
                            static_cast<double>(items.size()) - 0.4);
        body +=
            "set ylabel 'mean decrease in impurity'\nset style fill solid 0.7 border -1\nset boxwidth 0.7\n"
            "set grid ytics\nplot 'features.dat' using 1:2 with boxes lc rgb '#9467bd' notitle\n";
        const int width = std::clamp(200 + 28 * static_cast<int>(items.size()), 520, 1600);
        set.figures.push_back(renderer.Render("features", "Feature importance", data, width, 460, body));
      }
    }
    if (features->sweep) {
      std::string data = "# fraction bo_rate bo_lo bo_hi\n";
      bool any = false;
      for (const FeatureSweepEntry& e : *features->sweep) {
        const auto& fraction = e.fraction;
        const auto& bo = e.bo;
        if (!fraction || !bo) continue;
        any = true;
        data += fmt::format("{} {} {} {}\n", Dat(fraction), Dat(bo->rate), Dat(bo->HasInterval() ? bo->lo : bo->rate),
                            Dat(bo->HasInterval() ? bo->hi : bo->rate));
      }
      if (any) {
        std::string body = fmt::format("set title {}\n", Quote("BO attack rate vs features kept: " + benchmark));
        body +=
            "set xlabel 'fraction of filtered dims attacked (top by importance)'\n"
            "set ylabel 'BO attack rate (%)'\nset grid\nset key top left\nset xrange [0:1.05]\nset yrange [0:*]\n";
        std::string plot =
            "plot 'features_sweep.dat' using 1:($2*100):($3*100):($4*100) with yerrorlines pt 7 lc rgb '#ff7f0e' "
            "title 'BO attack, 95% CI'";
        if (const AttackMetrics* random = m.Attack("random"); random && std::isfinite(random->unsafe.rate)) {
          plot += fmt::format(", {} with lines dt 2 lc rgb '#7f7f7f' title 'random attack, all dims'",
                              random->unsafe.rate * 100.0);
        }
        body += plot + "\n";
        set.figures.push_back(
            renderer.Render("features_sweep", "BO attack rate vs features kept", data, 640, 440, body));
      }
    }
  }
  return set;
}

void RenderTransferFigure(const TransferMatrix& transfer, const std::string& out_dir, const FigureOptions& options,
                          FigureSet& set) {
  GnuplotInfo info;
  std::string fig_dir;
  if (!set.absent_reason.empty()) return;
  if (!Begin(set, out_dir, options, info, fig_dir)) return;
  const size_t n = transfer.victims.size();
  if (n == 0) return;
  Renderer renderer(info, options, fig_dir);
  std::string data = "# matrix: row i = adversarial states of victim i, column j = unsafe fraction under victim j\n";
  std::string tics;
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = 0; j < n; ++j) data += fmt::format("{}{}", j ? " " : "", Dat(transfer.matrix[i][j].rate));
    data += "\n";
    tics += fmt::format("{}{} {}", i ? ", " : "", Quote(transfer.victims[i]), i);
  }
  std::string body = fmt::format(
      "set title {}\n",
      Quote(transfer.env.empty() ? std::string("Transferability") : fmt::format("Transferability: {}", transfer.env)));
  body += fmt::format("set xtics ({}) rotate by -30\nset ytics ({})\n", tics, tics);
  body += fmt::format("set xrange [-0.5:{0}]\nset yrange [{0}:-0.5]\n", static_cast<double>(n) - 0.5);
  body +=
      "set xlabel 'unsafe under victim j'\nset ylabel 'adversarial states of victim i'\n"
      "set cbrange [0:1]\nset cblabel 'fraction unsafe'\nset palette defined (0 '#ffffff', 1 '#b2182b')\n"
      "plot 'transfer.dat' matrix with image notitle, \\\n"
      "     '' matrix using 1:2:(sprintf('%.1f%%', $3*100)) with labels tc rgb 'black' notitle\n";
  const int size = std::clamp(260 + 90 * static_cast<int>(n), 480, 1400);
  set.figures.push_back(renderer.Render("transfer", "Transferability", data, size + 120, size, body));
}

std::string FigureMarkdown(const FigureSet& set, const std::string& name) {
  if (!set.attempted) return "";
  if (!set.absent_reason.empty()) return "";
  const Figure* f = set.Find(name);
  if (!f) return "";
  if (f->ok) return fmt::format("![{}]({})\n", f->title, f->file);
  return fmt::format("*Figure \"{}\" is absent: {}*\n", f->title, f->problem);
}

}  // namespace advshield::report
