#include "bench_graph.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include "maploc/common/build_paths.hpp"
#include "maploc/common/data_dir.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/result.hpp"
#include "maploc/graph/io.hpp"
#include "maploc/graph/perturb.hpp"
#include "maploc/graph/solver.hpp"
#include "gtsam_anchor.hpp"

namespace maploc::graph {
namespace {

namespace fs = std::filesystem;

std::string DefaultGraphDir() { return DefaultDataDir(MAPLOC_SOURCE_DIR, "posegraph_2d"); }

std::vector<std::string> DefaultFiles(const std::string& dir) {
  if (!fs::is_directory(dir)) {
    throw Error(dir + ": benchmark graph directory not found (pass FILE... or get ../shared/data/posegraph_2d)");
  }
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string ext = e.path().extension().string();
    if (e.is_regular_file() && (ext == ".g2o" || ext == ".txt" || ext == ".graph")) files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) throw Error(dir + ": no .g2o, .txt or .graph files");
  return files;
}

/// JsonObject prints 6 significant digits; chi2 is compared at 1e-4 relative, so give it 10.
std::string Num10(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.10g", v);
  return std::isfinite(v) ? buf : "null";
}

double PeakRssMb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024.0;  // Linux reports kB
}

/// A heading sigma as written on the command line (and in the perturbed files' names).
std::string LevelName(double deg) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", deg);
  return buf;
}

/// The value named `name` among a flag's choices; an error listing them otherwise.
template <typename E>
E ParseChoice(const params::Choices<E>& choices, const std::string& name, const std::string& flag) {
  std::string names;
  for (const auto& [n, v] : choices) {
    if (name == n) return v;
    names += (names.empty() ? "" : ", ") + std::string(n);
  }
  throw Error(flag + " '" + name + "': expected one of " + names);
}

SolverOptions MakeOptions(const BenchGraphArgs& a) {
  SolverOptions o;
  if (a.method == "lm") {
    o.method = Method::kLevenbergMarquardt;
  } else if (a.method == "gn") {
    o.method = Method::kGaussNewton;
  } else {
    throw Error("--method '" + a.method + "': expected lm or gn");
  }
  o.factorization = ParseChoice(FactorizationChoices(), a.factorization, "--factorization");
  o.damping = ParseChoice(DampingChoices(), a.damping, "--damping");
  o.ordering = ParseChoice(OrderingChoices(), a.ordering, "--ordering");
  if (a.repeats < 1) throw Error("--repeats must be >= 1");
  for (double d : a.perturb_deg) {
    if (!std::isfinite(d) || d < 0.0) throw Error("--perturb " + LevelName(d) + ": expected heading sigmas >= 0 [deg]");
  }
  o.max_iterations = a.max_iterations;
  if (a.tau > 0.0) o.initial_lambda_tau = a.tau;
  o.linear_init = !a.no_linear_init;
  return o;
}

/// A pure pose graph (poses, odometry edges, nothing fixed): the kind whose chain is perturbed.
bool IsPurePoseGraph(const Graph& g) {
  for (const Variable& v : g.variables()) {
    if (v.type != VariableType::kPose || v.fixed) return false;
  }
  for (const Edge& e : g.edges()) {
    if (e.type != EdgeType::kOdometry) return false;
  }
  return g.variables().size() > 1;
}

/// One benchmark case: a file as read, or a perturbed copy of one (written to a temporary g2o
/// file, which the GTSAM anchor reads).
struct Case {
  std::string name;       // table row
  std::string path;       // the g2o file that holds exactly `graph`
  std::string source;     // the file it came from
  double perturb_deg = -1.0;  // < 0: as read
  Graph graph;
};

/// The temporary folder of the perturbed files and solved graphs, made on first use and removed on
/// every exit path.
struct TempDir {
  fs::path dir;
  const fs::path& Get() {
    if (dir.empty()) {
      dir = fs::temp_directory_path() / ("maploc_bench_graph_" + std::to_string(getpid()));
      fs::create_directories(dir);
    }
    return dir;
  }
  ~TempDir() {
    std::error_code ec;
    if (!dir.empty()) fs::remove_all(dir, ec);
  }
};

std::vector<Case> MakeCases(const BenchGraphArgs& args, TempDir* tmp) {
  const bool explicit_files = !args.files.empty();
  const std::vector<std::string> files = explicit_files ? args.files : DefaultFiles(DefaultGraphDir());
  std::vector<Case> cases;
  for (const std::string& path : files) {
    Case c;
    c.name = c.source = fs::path(path).filename().string();
    c.path = path;
    try {
      c.graph = ReadGraphFile(path);
    } catch (const Error& e) {
      // A named file must be readable; a default-directory file in an unsupported dialect
      // (w100.graph's TORO EQUIV lines) is reported and skipped.
      if (explicit_files) throw;
      std::printf("%-30s skipped: %s\n", c.name.c_str(), e.what());
      continue;
    }
    const bool perturbable = !args.perturb_deg.empty() && IsPurePoseGraph(c.graph);
    cases.push_back(c);
    if (!perturbable) continue;
    for (double deg : args.perturb_deg) {
      Case p = c;
      p.perturb_deg = deg;
      PerturbOdometryChain(p.graph, deg * M_PI / 180.0, args.perturb_seed);
      const std::string suffix = "+h" + LevelName(deg) + "s" + std::to_string(args.perturb_seed);
      p.name = fs::path(path).stem().string() + suffix;
      p.path = (tmp->Get() / (p.name + ".g2o")).string();
      WriteG2o(p.graph, p.path);
      cases.push_back(std::move(p));
    }
  }
  return cases;
}

/// GTSAM's LM on the same case, started like ours: one row of the anchor table and its keys in
/// the case's RESULT entry.
void AddAnchor(const GtsamAnchor& anchor, const Case& c, int repeats, const Summary& s, const Graph& solved,
               double ours_ms, double ours_cpu_ms, TempDir* tmp, JsonObject* o, std::vector<std::string>* rows) {
  const std::string ours = (tmp->Get() / (c.name + ".ours.g2o")).string();
  WriteG2o(solved, ours);
  const GtsamRun g = anchor.Run(c.path, repeats, s.linear_init, ours);
  char row[400];
  if (!g.skipped.empty()) {
    std::snprintf(row, sizeof(row), "%-30s skipped: %s", c.name.c_str(), g.skipped.c_str());
    o->Add("gtsam_skipped", g.skipped);
  } else {
    const double ratio = ours_ms / g.time_ms, cpu_ratio = ours_cpu_ms / g.cpu_ms;
    const double rel = std::abs(s.chi2_final - g.chi2) / std::max(std::abs(g.chi2), 1e-300);
    // The same comparison in GTSAM's cost (Logmap residuals): which solver is lower in each.
    const double rel_local = (g.ours_chi2_gtsam_local - g.chi2_gtsam_local) / std::max(std::abs(g.chi2_gtsam_local), 1e-300);
    std::snprintf(row, sizeof(row),
                  "%-30s %-5s %-22s %9.3f %9.3f %7.3f %8.3f %8.3f %7.3f %5d %5d %14.6f %14.6f %9.2e %10.2e",
                  c.name.c_str(), s.linear_init ? "lago" : "file", g.init.c_str(), ours_ms, g.time_ms, ratio,
                  ours_cpu_ms, g.cpu_ms, cpu_ratio, s.iterations, g.iterations, s.chi2_final, g.chi2, rel, rel_local);
    o->Add("gtsam_init", g.init)
        .Add("gtsam_ms", g.time_ms)
        .Add("gtsam_cpu_ms", g.cpu_ms)
        .Add("cpu_ratio_vs_gtsam", cpu_ratio)
        .Add("gtsam_init_ms", g.init_ms)
        .Add("gtsam_iterations", g.iterations)
        .AddRaw("gtsam_chi2_start", Num10(g.chi2_start))
        .AddRaw("gtsam_chi2", Num10(g.chi2))
        .Add("chi2_rel_diff_vs_gtsam", rel)
        .AddRaw("gtsam_local_chi2", Num10(g.chi2_gtsam_local))
        .AddRaw("ours_gtsam_local_chi2", Num10(g.ours_chi2_gtsam_local))
        .Add("gtsam_local_rel_diff", rel_local)
        .Add("time_ratio_vs_gtsam", ratio);
  }
  rows->push_back(row);
}

void PrintAnchorTable(const GtsamAnchor& anchor, int repeats, const std::vector<std::string>& rows) {
  std::printf("anchor: GTSAM %s Levenberg-Marquardt (default parameters, prior on the first pose), started like ours "
              "(our linear init used: gtsam.lago.initialize, timed; else the file's values), median of %d, in %s\n",
              anchor.version().c_str(), repeats, anchor.python().c_str());
  std::printf("chi2_rel: |ours - GTSAM's| / GTSAM's in the project's chi2 (g2o's (x, y, theta) edge error); "
              "gtsam_rel: (ours - GTSAM's) / GTSAM's in GTSAM's own cost (Logmap residuals), > 0 where GTSAM is lower\n");
  std::printf("%-30s %-5s %-22s %9s %9s %7s %8s %8s %7s %5s %5s %14s %14s %9s %10s\n", "file", "ours", "gtsam_start",
              "ours_ms", "gtsam_ms", "ratio", "ours_cpu", "g_cpu", "cpu_rat", "iter", "g_it", "chi2_ours", "chi2_gtsam",
              "chi2_rel", "gtsam_rel");
  for (const std::string& r : rows) std::printf("%s\n", r.c_str());
}

JsonObject CaseJson(const Case& c, const Summary& s, const std::vector<double>& totals, const std::vector<double>& cpus,
                    double per_iter, uint64_t seed) {
  JsonObject o;
  o.Add("file", c.name);
  if (c.perturb_deg >= 0.0) {
    o.Add("source_file", c.source).Add("perturb_heading_deg", c.perturb_deg).Add("perturb_seed",
                                                                                  static_cast<long long>(seed));
  }
  o.Add("poses", s.num_poses)
      .Add("points", s.num_points)
      .Add("edges", s.num_edges)
      .Add("unknowns", s.num_unknowns)
      .Add("nnz_h", static_cast<long long>(s.nnz_h))
      .Add("nnz_l", static_cast<long long>(s.nnz_l))
      .Add("iterations", s.iterations)
      .Add("factorizations", s.factorizations)
      .AddBool("linear_init", s.linear_init)
      .AddRaw("chi2_initial", Num10(s.chi2_initial))
      .AddRaw("chi2_final", Num10(s.chi2_final))
      .Add("ms_per_iteration", per_iter)
      .Add("init_ms", s.init_ms)
      .Add("analyze_ms", s.analyze_ms)
      .Add("total_ms", Percentile(totals, 50))
      .Add("total_cpu_ms", Percentile(cpus, 50))
      .Add("total_ms_min", *std::min_element(totals.begin(), totals.end()))
      .Add("total_ms_max", *std::max_element(totals.begin(), totals.end()))
      .Add("cholmod_peak_mb", s.peak_memory_bytes / 1e6)
      .Add("rss_peak_mb", PeakRssMb())
      .Add("factorization_used", s.factorization_used)
      .Add("termination", TerminationName(s.termination));
  return o;
}

void PrintTrace(const Summary& s) {
  std::printf("%s", s.FullReport().c_str());
  for (const auto& it : s.trace) {
    std::printf("    iter %3d  cost %.9g  lambda %.3g  |dx| %.3g  rho %.3f  %s  %.2f ms\n", it.iteration, it.cost,
                it.lambda, it.step_norm, it.gain_ratio, it.accepted ? "accepted" : "rejected", it.iteration_ms);
  }
}

}  // namespace

int RunBenchGraph(const BenchGraphArgs& args) {
  const SolverOptions options = MakeOptions(args);
  // Checked before any output, so a missing Python or module is the command's only line.
  std::unique_ptr<GtsamAnchor> anchor;
  if (args.anchor_gtsam) {
    anchor = std::make_unique<GtsamAnchor>(args.anchor_python.empty() ? DefaultAnchorPython() : args.anchor_python);
  }
  TempDir tmp;  // before the cases: destroyed after them
  const std::vector<Case> cases = MakeCases(args, &tmp);
  std::printf("bench graph: %s, CHOLMOD %s, damping %s, %d repeat(s) per file (median total; a fresh solver "
              "each time, so analysis is included)\n",
              MethodName(options.method), FactorizationName(options.factorization), args.damping.c_str(), args.repeats);
  if (!args.perturb_deg.empty()) {
    std::printf("perturbed copies NAME+h<deg>s<seed>: the odometry chain recomposed with N(0, deg^2) heading noise "
                "per step (seed %llu), edges unchanged\n",
                static_cast<unsigned long long>(args.perturb_seed));
  }
  std::printf("%-30s %6s %5s %6s %6s %5s %14s %14s %8s %8s %8s %8s %9s %9s %-12s\n", "file", "poses", "pts",
              "edges", "unk", "iter", "chi2_initial", "chi2_final", "ms/iter", "analyze", "total", "cpu", "cholmodMB",
              "rssMB", "termination");
  std::vector<std::string> items, anchor_rows;
  for (const Case& c : cases) {
    std::vector<double> totals, cpus;
    Summary s;
    Graph solved;
    for (int r = 0; r < args.repeats; ++r) {
      solved = c.graph;
      Solver solver(options);
      s = solver.Solve(solved);
      totals.push_back(s.total_ms);
      cpus.push_back(s.total_cpu_ms);
    }
    const double total_ms = Percentile(totals, 50);
    const double per_iter =
        s.iterations > 0 ? (s.linearize_ms + s.factorize_ms + s.solve_ms + s.evaluate_ms) / s.iterations : 0.0;
    std::printf("%-30s %6d %5d %6d %6d %5d %14.6f %14.6f %8.3f %8.3f %8.3f %8.3f %9.2f %9.1f %-12s\n", c.name.c_str(),
                s.num_poses, s.num_points, s.num_edges, s.num_unknowns, s.iterations, s.chi2_initial, s.chi2_final,
                per_iter, s.analyze_ms, total_ms, Percentile(cpus, 50), s.peak_memory_bytes / 1e6, PeakRssMb(),
                TerminationName(s.termination));
    if (args.verbose) PrintTrace(s);
    JsonObject o = CaseJson(c, s, totals, cpus, per_iter, args.perturb_seed);
    if (anchor) AddAnchor(*anchor, c, args.repeats, s, solved, total_ms, Percentile(cpus, 50), &tmp, &o, &anchor_rows);
    items.push_back(o.Str());
  }
  if (anchor) PrintAnchorTable(*anchor, args.repeats, anchor_rows);
  JsonObject result;
  result.Add("method", MethodName(options.method))
      .Add("factorization", FactorizationName(options.factorization))
      .Add("repeats", args.repeats)
      .AddBool("linear_init", options.linear_init);
  if (!args.perturb_deg.empty()) result.Add("perturb_seed", static_cast<long long>(args.perturb_seed));
  result.AddRaw("files", JsonList(items));
  if (anchor) result.Add("gtsam_version", anchor->version());
  PrintResult(result);
  return 0;
}

int RunGraphPerturb(const PerturbArgs& a) {
  if (!std::isfinite(a.heading_sigma_deg) || a.heading_sigma_deg < 0.0) {
    throw Error("--heading-sigma " + LevelName(a.heading_sigma_deg) + ": expected a heading sigma >= 0 [deg]");
  }
  if (fs::path(a.out).extension() != ".g2o") throw Error(a.out + ": OUT must be a .g2o file");
  Graph g = ReadGraphFile(a.in);
  const double chi2_in = g.Chi2();
  const PerturbStats st = PerturbOdometryChain(g, a.heading_sigma_deg * M_PI / 180.0, a.seed);
  WriteG2o(g, a.out);
  std::printf("%s -> %s: heading sigma %g deg per step, seed %llu, %d chain steps, %d kept from the file; chi2 of "
              "the values %.6g -> %.6g\n",
              a.in.c_str(), a.out.c_str(), a.heading_sigma_deg, static_cast<unsigned long long>(a.seed),
              st.chain_steps, st.kept_steps, chi2_in, g.Chi2());
  return 0;
}

}  // namespace maploc::graph
