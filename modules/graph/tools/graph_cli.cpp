// The graph module's commands: `maploc bench graph`, `graph-perturb`, `bench graph-online`,
// `eval-run`, `graph-map`.
#include <memory>
#include <string>

#include "maploc/common/data_dir.hpp"
#include "maploc/common/build_paths.hpp"
#include "maploc/runtime/cli.hpp"
#include "bench_graph.hpp"
#include "bench_online.hpp"
#include "eval_run.hpp"
#include "graph_map.hpp"
#include "graph_node.hpp"

namespace maploc {

void RegisterGraphCli(cli::Cli& cli) {
  graph::RegisterGraphNode();
  auto args = std::make_shared<graph::BenchGraphArgs>();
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
  bench->add_option("--perturb", args->perturb_deg,
                    "also run each pure pose graph from poor initial guesses: its odometry chain recomposed with "
                    "N(0, DEG^2) heading noise per step, one copy per DEG (e.g. --perturb 0,1,3; 0 = plain odometry)")
      ->delimiter(',');
  bench->add_option("--perturb-seed", args->perturb_seed, "seed of the heading noise")->capture_default_str();
  bench->callback([&cli, args, bench]() {
    args->anchor_gtsam = bench->count("--anchor-gtsam") > 0;
    cli.exit_code = graph::RunBenchGraph(*args);
  });

  auto pa = std::make_shared<graph::PerturbArgs>();
  CLI::App* perturb = cli.root->add_subcommand(
      "graph-perturb",
      "A poor initial guess for a pose graph: the odometry chain (edges between consecutive pose ids) recomposed "
      "with N(0, DEG^2) heading noise added to each step, written as g2o; the edges are unchanged, so the optimum is "
      "the input's. Deterministic for a seed.\n"
      "Example: maploc graph-perturb ../shared/data/posegraph_2d/intel_g2o_edition.g2o /tmp/intel_h3.g2o "
      "--heading-sigma 3 --seed 1");
  perturb->add_option("IN", pa->in, "g2o (or Victoria Park text) graph")->required();
  perturb->add_option("OUT", pa->out, "g2o file to write")->required();
  perturb->add_option("--heading-sigma", pa->heading_sigma_deg, "heading noise per chain step [deg], >= 0")->required();
  perturb->add_option("--seed", pa->seed, "random seed")->capture_default_str();
  perturb->callback([&cli, pa]() { cli.exit_code = graph::RunGraphPerturb(*pa); });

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
