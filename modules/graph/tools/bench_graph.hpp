#pragma once
// `maploc bench graph FILE...` (the solver on the 2-D benchmark graphs, optionally against GTSAM
// and on poor initial guesses made from them) and `maploc graph-perturb IN OUT`.
#include <cstdint>
#include <string>
#include <vector>

namespace maploc::graph {

struct BenchGraphArgs {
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
  std::string anchor_python;          // empty: DefaultAnchorPython()
  std::vector<double> perturb_deg;    // heading sigmas [deg] of the perturbed copies of each pose graph
  uint64_t perturb_seed = 1;
};

/// Prints the table(s) and the last line RESULT {json}; throws maploc::Error on bad arguments.
int RunBenchGraph(const BenchGraphArgs& args);

struct PerturbArgs {
  std::string in, out;
  double heading_sigma_deg = -1.0;  // required
  uint64_t seed = 1;
};

/// Reads IN, recomposes its odometry chain with heading noise (PerturbOdometryChain), writes OUT
/// (g2o); prints one line with the chi2 of both. Throws maploc::Error naming the file or argument.
int RunGraphPerturb(const PerturbArgs& args);

}  // namespace maploc::graph
