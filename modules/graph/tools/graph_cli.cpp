// `maploc bench graph FILE...`: the pose-graph solver on the standard 2-D benchmark graphs.
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "maploc/common/data_dir.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/result.hpp"
#include "maploc/graph/io.hpp"
#include "maploc/graph/solver.hpp"
#include "maploc/runtime/cli.hpp"
#include "bench_online.hpp"
#include "eval_run.hpp"
#include "graph_map.hpp"
#include "graph_node.hpp"
#include "gtsam_anchor.hpp"
#include "maploc/common/build_paths.hpp"

namespace maploc {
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

/// JsonObject prints 6 significant digits; chi2 is compared at 1e-3 relative, so give it 10.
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

struct BenchArgs {
  std::vector<std::string> files;
  std::string method = "lm";
  std::string factorization = "auto";
  std::string damping = "diagonal";
  std::string ordering = "block-amd";
  int repeats = 5;
  double tau = -1.0;
  int max_iterations = 100;  // Victoria Park (chained-odometry start) needs ~90
  bool verbose = false;
  bool no_linear_init = false;
  bool anchor_gtsam = false;
  std::string anchor_python;  // empty: DefaultAnchorPython()
};

graph::SolverOptions MakeOptions(const BenchArgs& a) {
  graph::SolverOptions o;
  if (a.method == "lm") {
    o.method = graph::Method::kLevenbergMarquardt;
  } else if (a.method == "gn") {
    o.method = graph::Method::kGaussNewton;
  } else {
    throw Error("--method '" + a.method + "': expected lm or gn");
  }
  if (a.factorization == "auto") {
    o.factorization = graph::Factorization::kAuto;
  } else if (a.factorization == "simplicial") {
    o.factorization = graph::Factorization::kSimplicial;
  } else if (a.factorization == "supernodal") {
    o.factorization = graph::Factorization::kSupernodal;
  } else {
    throw Error("--factorization '" + a.factorization + "': expected auto, simplicial or supernodal");
  }
  if (a.damping == "identity") {
    o.damping = graph::Damping::kIdentity;
  } else if (a.damping == "diagonal") {
    o.damping = graph::Damping::kDiagonal;
  } else {
    throw Error("--damping '" + a.damping + "': expected identity or diagonal");
  }
  if (a.ordering == "block-amd") {
    o.ordering = graph::Ordering::kBlockAmd;
  } else if (a.ordering == "default") {
    o.ordering = graph::Ordering::kDefault;
  } else if (a.ordering == "amd") {
    o.ordering = graph::Ordering::kAmd;
  } else if (a.ordering == "metis") {
    o.ordering = graph::Ordering::kMetis;
  } else if (a.ordering == "nesdis") {
    o.ordering = graph::Ordering::kNesdis;
  } else if (a.ordering == "natural") {
    o.ordering = graph::Ordering::kNatural;
  } else {
    throw Error("--ordering '" + a.ordering + "': expected block-amd, default, amd, metis, nesdis or natural");
  }
  if (a.repeats < 1) throw Error("--repeats must be >= 1");
  o.max_iterations = a.max_iterations;
  if (a.tau > 0.0) o.initial_lambda_tau = a.tau;
  o.linear_init = !a.no_linear_init;
  return o;
}

/// GTSAM's LM on the same file: one row of the anchor table and its keys in the file's RESULT entry.
void AddAnchor(const graph::GtsamAnchor& anchor, const std::string& path, int repeats, double ours_ms,
               double ours_chi2, JsonObject* o, std::vector<std::string>* rows) {
  const std::string name = fs::path(path).filename().string();
  const graph::GtsamRun g = anchor.Run(path, repeats);
  char row[256];
  if (!g.skipped.empty()) {
    std::snprintf(row, sizeof(row), "%-30s skipped: %s", name.c_str(), g.skipped.c_str());
    o->Add("gtsam_skipped", g.skipped);
  } else {
    const double ratio = ours_ms / g.time_ms;
    const double rel = std::abs(ours_chi2 - g.chi2) / std::max(std::abs(g.chi2), 1e-300);
    std::snprintf(row, sizeof(row), "%-30s %9.3f %9.3f %7.3f %5d %14.6f %14.6f %9.2e", name.c_str(), ours_ms,
                  g.time_ms, ratio, g.iterations, ours_chi2, g.chi2, rel);
    o->Add("gtsam_ms", g.time_ms)
        .Add("gtsam_iterations", g.iterations)
        .AddRaw("gtsam_chi2", Num10(g.chi2))
        .Add("time_ratio_vs_gtsam", ratio);
  }
  rows->push_back(row);
}

void PrintAnchorTable(const graph::GtsamAnchor& anchor, int repeats, const std::vector<std::string>& rows) {
  std::printf("anchor: GTSAM %s Levenberg-Marquardt (default parameters, from the file's values, prior on the first "
              "pose), median of %d, in %s\n",
              anchor.version().c_str(), repeats, anchor.python().c_str());
  std::printf("%-30s %9s %9s %7s %5s %14s %14s %9s\n", "file", "ours_ms", "gtsam_ms", "ratio", "iter", "chi2_ours",
              "chi2_gtsam", "chi2_rel");
  for (const std::string& r : rows) std::printf("%s\n", r.c_str());
}

int RunBenchGraph(const BenchArgs& args) {
  const graph::SolverOptions options = MakeOptions(args);
  // Checked before any output, so a missing Python or module is the command's only line.
  std::unique_ptr<graph::GtsamAnchor> anchor;
  if (args.anchor_gtsam) {
    anchor = std::make_unique<graph::GtsamAnchor>(args.anchor_python.empty() ? graph::DefaultAnchorPython()
                                                                             : args.anchor_python);
  }
  std::vector<std::string> anchor_rows;
  const std::vector<std::string> files = args.files.empty() ? DefaultFiles(DefaultGraphDir()) : args.files;
  std::printf("bench graph: %s, CHOLMOD %s, damping %s, %d repeat(s) per file (median total; a fresh solver "
              "each time, so analysis is included)\n",
              graph::MethodName(options.method), graph::FactorizationName(options.factorization),
              args.damping.c_str(), args.repeats);
  std::printf("%-30s %6s %5s %6s %6s %5s %14s %14s %8s %8s %8s %8s %9s %9s %-12s\n", "file", "poses", "pts",
              "edges", "unk", "iter", "chi2_initial", "chi2_final", "ms/iter", "analyze", "total", "cpu", "cholmodMB",
              "rssMB", "termination");
  std::vector<std::string> items;
  const bool explicit_files = !args.files.empty();
  for (const std::string& path : files) {
    graph::Graph original;
    try {
      original = graph::ReadGraphFile(path);
    } catch (const Error& e) {
      // A named file must be readable; a default-directory file in an unsupported dialect
      // (w100.graph's TORO EQUIV lines) is reported and skipped.
      if (explicit_files) throw;
      std::printf("%-30s skipped: %s\n", fs::path(path).filename().string().c_str(), e.what());
      continue;
    }
    std::vector<double> totals, cpus;
    graph::Summary s;
    for (int r = 0; r < args.repeats; ++r) {
      graph::Graph g = original;
      graph::Solver solver(options);
      s = solver.Solve(g);
      totals.push_back(s.total_ms);
      cpus.push_back(s.total_cpu_ms);
    }
    const double total_ms = Percentile(totals, 50);
    const double per_iter = s.iterations > 0 ? (s.linearize_ms + s.factorize_ms + s.solve_ms + s.evaluate_ms) / s.iterations : 0.0;
    const std::string name = fs::path(path).filename().string();
    std::printf("%-30s %6d %5d %6d %6d %5d %14.6f %14.6f %8.3f %8.3f %8.3f %8.3f %9.2f %9.1f %-12s\n", name.c_str(),
                s.num_poses, s.num_points, s.num_edges, s.num_unknowns, s.iterations, s.chi2_initial, s.chi2_final,
                per_iter, s.analyze_ms, total_ms, Percentile(cpus, 50), s.peak_memory_bytes / 1e6, PeakRssMb(),
                graph::TerminationName(s.termination));
    if (args.verbose) {
      std::printf("%s", s.FullReport().c_str());
      for (const auto& it : s.trace) {
        std::printf("    iter %3d  cost %.9g  lambda %.3g  |dx| %.3g  rho %.3f  %s  %.2f ms\n", it.iteration, it.cost,
                    it.lambda, it.step_norm, it.gain_ratio, it.accepted ? "accepted" : "rejected", it.iteration_ms);
      }
    }
    JsonObject o;
    o.Add("file", name)
        .Add("poses", s.num_poses)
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
        .Add("analyze_ms", s.analyze_ms)
        .Add("total_ms", total_ms)
        .Add("total_cpu_ms", Percentile(cpus, 50))
        .Add("total_ms_min", *std::min_element(totals.begin(), totals.end()))
        .Add("total_ms_max", *std::max_element(totals.begin(), totals.end()))
        .Add("cholmod_peak_mb", s.peak_memory_bytes / 1e6)
        .Add("rss_peak_mb", PeakRssMb())
        .Add("factorization_used", s.factorization_used)
        .Add("termination", graph::TerminationName(s.termination));
    if (anchor) AddAnchor(*anchor, path, args.repeats, total_ms, s.chi2_final, &o, &anchor_rows);
    items.push_back(o.Str());
  }
  if (anchor) PrintAnchorTable(*anchor, args.repeats, anchor_rows);
  JsonObject result;
  result.Add("method", graph::MethodName(options.method))
      .Add("factorization", graph::FactorizationName(options.factorization))
      .Add("repeats", args.repeats)
      .AddRaw("files", JsonList(items));
  if (anchor) result.Add("gtsam_version", anchor->version());
  PrintResult(result);
  return 0;
}

}  // namespace

void RegisterGraphCli(cli::Cli& cli) {
  graph::RegisterGraphNode();
  auto args = std::make_shared<BenchArgs>();
  CLI::App* bench = cli.bench->add_subcommand(
      "graph",
      "Pose-graph solver (GN/LM on CHOLMOD) on 2-D benchmark graphs: per file size, iterations, chi2 initial -> "
      "final, time per iteration and total, peak memory; last line RESULT {json}.\n"
      "Files default to <project>/../shared/data/posegraph_2d/*.{g2o,txt,graph}.\n"
      "Example: taskset -c 1 maploc bench graph ../shared/data/posegraph_2d/manhattan_olson_3500.g2o --repeats 10");
  bench->add_option("files", args->files, "g2o / Victoria Park text files");
  bench->add_option("--method", args->method, "lm | gn")->capture_default_str();
  bench->add_option("--factorization", args->factorization, "auto | simplicial | supernodal")->capture_default_str();
  bench->add_option("--damping", args->damping, "LM damping: identity | diagonal")->capture_default_str();
  bench->add_option("--ordering", args->ordering, "block-amd | default (CHOLMOD's) | amd | metis | nesdis | natural")->capture_default_str();
  bench->add_option("--repeats", args->repeats, "solves per file; the median total is reported")->capture_default_str();
  bench->add_option("--max-iterations", args->max_iterations, "iteration limit")->capture_default_str();
  bench->add_option("--tau", args->tau, "LM initial damping factor tau (default: the solver's)");
  bench->add_flag("--verbose", args->verbose, "print the full solver summary per file");
  bench->add_flag("--no-linear-init", args->no_linear_init, "start pose graphs from the file's values, not the linear (LAGO) estimate");
  bench
      ->add_option("--anchor-gtsam", args->anchor_python,
                   "also run GTSAM's Levenberg-Marquardt on each g2o pose graph (tools/gtsam_anchor.py) in PYTHON "
                   "(default ${MAPLOC_VENV:-<project>/.venv}/bin/python, which needs `pip install gtsam==4.3.0`); "
                   "adds gtsam_ms, gtsam_chi2, gtsam_iterations, time_ratio_vs_gtsam per file. Put it after the "
                   "files, or write --anchor-gtsam=PYTHON")
      ->expected(0, 1);
  bench->callback([&cli, args, bench]() {
    args->anchor_gtsam = bench->count("--anchor-gtsam") > 0;
    cli.exit_code = RunBenchGraph(*args);
  });

  auto on = std::make_shared<graph::OnlineBenchArgs>();
  on->data_dir = DefaultDataDir(MAPLOC_SOURCE_DIR);
  CLI::App* online = cli.bench->add_subcommand(
      "graph-online",
      "The online graph builder over a whole KITTI drive at a fixed rate: step time p50/p99/max against the budget, "
      "graph size, smoothed vs (simulated, AR(1)) filter position error; last line RESULT {json}.\n"
      "Example: taskset -c 1 maploc bench graph-online --seq 00 --odometry "
      "../shared/data/kitti_odometry_ground_truth/reference_results/KITTI_00_SPTAM.txt");
  online->add_option("--data", on->data_dir, "data folder with the layout of ../shared/data")->capture_default_str();
  online->add_option("--seq", on->seq, "KITTI sequence with ground truth")->capture_default_str();
  online->add_option("--odometry", on->odometry, "VO trajectory (KITTI pose format) of the same drive");
  online->add_option("--max-frames", on->max_frames, "use the first N frames (0 = all)")->capture_default_str();
  online->add_option("--rate", on->rate_hz, "optimisation rate [Hz]")->capture_default_str();
  online->add_option("--budget-ms", on->budget_ms, "solver time budget per step [ms]")->capture_default_str();
  online->add_option("--window", on->window, "keyframes kept free (older ones fixed)")->capture_default_str();
  online->add_option("--mcl-sigma", on->mcl_sigma_m, "simulated filter error std per axis [m]")->capture_default_str();
  online->add_option("--mcl-sigma-deg", on->mcl_sigma_deg, "simulated filter heading error std [deg]")->capture_default_str();
  online->add_option("--mcl-tau", on->mcl_tau_s, "correlation time of the filter error [s]")->capture_default_str();
  online->add_option("--seed", on->seed, "random seed")->capture_default_str();
  online->callback([&cli, on]() { cli.exit_code = graph::RunBenchGraphOnline(*on); });

  auto ev = std::make_shared<graph::EvalRunArgs>();
  CLI::App* eval_run = cli.root->add_subcommand(
      "eval-run",
      "Filter (POSE_MCL) vs smoothed (POSE_SMOOTHED) position error against GROUND_TRUTH on a recorded run, "
      "graph step p99 against its budget and the graph size at the end; last line RESULT {json}.\n"
      "Example: maploc scenario --seq 07 --out /tmp/s07.lcm && maploc run --config config/pathmap.yaml "
      "--replay /tmp/s07.lcm --lockstep --record /tmp/run07.lcm && maploc eval-run --log /tmp/run07.lcm");
  eval_run->add_option("--log", ev->log, "run log written by maploc run --record")->required();
  eval_run->add_option("--mcl-channel", ev->mcl_channel, "filter pose channel")->capture_default_str();
  eval_run->add_option("--smoothed-channel", ev->smoothed_channel, "graph pose channel")->capture_default_str();
  eval_run->add_option("--series", ev->series_csv, "also write utime_s,filter_m,smoothed_m,poses per graph output (CSV)");
  eval_run->add_option("--budget-ms", ev->budget_ms, "graph solve budget [ms] (default: max_solve_ms of the recorded CONFIG, else 60)");
  eval_run->callback([&cli, ev]() { cli.exit_code = graph::RunEvalRun(*ev); });

  auto gm = std::make_shared<graph::GraphMapArgs>();
  CLI::App* gmap = cli.root->add_subcommand(
      "graph-map",
      "The map a recorded drive leaves behind: its MAP_UPDATE landmarks (the newest estimate per track) merged with "
      "the features the graph was given, written as a feature CSV (the graph node's map_out; source column map / "
      "map+graph / graph); last line RESULT {json}.\n"
      "Example: maploc graph-map --log /tmp/run07.lcm --osm ../shared/data/kitti_gps_osm_karlsruhe/osm/kitti_07.osm "
      "--out /tmp/map07.csv");
  gmap->add_option("--log", gm->log, "run log written by maploc run --record")->required();
  gmap->add_option("--out", gm->out, "feature CSV to write (map::ReadFeatureCsv format)")->required();
  gmap->add_option("--osm", gm->osm, "OSM extract of the run (its projection is the MAP_UPDATE frame)")->required();
  gmap->add_option("--features", gm->features, "feature CSV the graph was given (merged: matched updated, others kept)");
  gmap->add_option("--compare", gm->compare, "reference feature CSV: print the saved landmarks' error against it");
  gmap->add_option("--channel", gm->channel, "map update channel")->capture_default_str();
  gmap->add_option("--note", gm->note, "an extra comment line for the file");
  gmap->add_option("--min-sigma", gm->enrich.min_sigma_m, "floor added to each saved covariance [m]")->capture_default_str();
  gmap->add_option("--max-new-sigma", gm->enrich.max_new_sigma_m, "new landmarks with a wider marginal are not saved [m]")
      ->capture_default_str();
  gmap->callback([&cli, gm]() { cli.exit_code = graph::RunGraphMap(*gm); });
}

}  // namespace maploc
