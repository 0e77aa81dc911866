// Poor initial guesses (PerturbOdometryChain): what is kept, what is drawn, and that the solver
// still reaches the clean file's optimum from them.
#include <cmath>

#include <catch2/catch.hpp>

#include "maploc/common/build_paths.hpp"
#include "maploc/common/error.hpp"
#include "maploc/graph/io.hpp"
#include "maploc/graph/perturb.hpp"
#include "maploc/graph/solver.hpp"

using namespace maploc;
using namespace maploc::graph;

namespace {

const std::string kDataDir = std::string(MAPLOC_SOURCE_DIR) + "/tests/data/graph/";

/// The heading noise each chain step received: the relative heading of consecutive poses
/// minus the measurement of the edge i -> i + 1 (the files' chains point forwards).
std::vector<double> DrawnNoise(const Graph& g) {
  std::vector<double> out;
  for (const Edge& e : g.edges()) {
    const Variable& a = g.variables()[e.var0];
    const Variable& b = g.variables()[e.var1];
    if (b.id != a.id + 1) continue;
    out.push_back(WrapAngle(b.value.z() - a.value.z() - e.measurement.z()));
  }
  return out;
}

Graph Line(bool reverse_middle_edge, bool gap) {
  Graph g;
  for (int i = 0; i < 4; ++i) g.AddPose(i, SE2(i, 0.1 * i, 0.05 * i));
  const Eigen::Matrix3d info = Eigen::Matrix3d::Identity();
  g.AddOdometryEdge(0, 1, SE2(1, 0, 0.5), info);
  if (reverse_middle_edge) {
    g.AddOdometryEdge(2, 1, SE2(1, 0, 0.5).Inverse(), info);
  } else {
    g.AddOdometryEdge(1, 2, SE2(1, 0, 0.5), info);
  }
  if (!gap) g.AddOdometryEdge(2, 3, SE2(1, 0, 0.5), info);
  g.AddOdometryEdge(0, 3, SE2(0, 3, 1.5), info);  // a loop closure: not part of the chain
  return g;
}

}  // namespace

TEST_CASE("Perturbing the chain keeps the edges and the first pose and is deterministic per seed",
          "[graph][perturb]") {
  const Graph clean = ReadG2o(kDataDir + "intel_g2o_edition.g2o");
  Graph a = clean, b = clean, c = clean;
  const PerturbStats st = PerturbOdometryChain(a, 2.0 * M_PI / 180.0, 42);
  PerturbOdometryChain(b, 2.0 * M_PI / 180.0, 42);
  PerturbOdometryChain(c, 2.0 * M_PI / 180.0, 43);
  CHECK(st.chain_steps == clean.num_poses() - 1);  // Intel: an edge i -> i + 1 for every pose
  CHECK(st.kept_steps == 0);
  REQUIRE(a.edges().size() == clean.edges().size());
  for (size_t k = 0; k < clean.edges().size(); ++k) {
    CHECK(a.edges()[k].measurement == clean.edges()[k].measurement);
    CHECK(a.edges()[k].information == clean.edges()[k].information);
  }
  CHECK(a.variables()[0].value == clean.variables()[0].value);
  int differ = 0;
  for (size_t v = 0; v < a.variables().size(); ++v) {
    CHECK(a.variables()[v].value == b.variables()[v].value);  // same seed: bit-identical
    differ += a.variables()[v].value != c.variables()[v].value;
  }
  CHECK(differ == clean.num_poses() - 1);  // another seed moves every pose but the first
  CHECK(a.Chi2() > 1e3 * clean.Chi2());    // far off: 2 deg per step over 942 steps
}

TEST_CASE("The drawn heading noise has the requested standard deviation", "[graph][perturb]") {
  const Graph clean = ReadG2o(kDataDir + "manhattan_olson_3500.g2o");
  const double sigma = 3.0 * M_PI / 180.0;
  Graph g = clean;
  PerturbOdometryChain(g, sigma, 7);
  const std::vector<double> noise = DrawnNoise(g);
  REQUIRE(noise.size() == 3499);
  double mean = 0.0, var = 0.0;
  for (double n : noise) mean += n;
  mean /= noise.size();
  for (double n : noise) var += (n - mean) * (n - mean);
  const double sd = std::sqrt(var / (noise.size() - 1));
  // Gaussian sample: mean has std sigma / sqrt(n), the sample std about sigma / sqrt(2 n); 5 of each.
  const double n = static_cast<double>(noise.size());
  CHECK(std::abs(mean) < 5.0 * sigma / std::sqrt(n));
  CHECK(std::abs(sd - sigma) < 5.0 * sigma / std::sqrt(2.0 * n));
  // Sigma 0: the plain odometry chain, every step exactly its measurement.
  Graph z = clean;
  PerturbOdometryChain(z, 0.0, 7);
  for (double e : DrawnNoise(z)) CHECK(std::abs(e) < 1e-12);
}

TEST_CASE("Backward chain edges are inverted and gaps keep the file's relative pose", "[graph][perturb]") {
  Graph fwd = Line(false, false), rev = Line(true, false), gap = Line(false, true);
  PerturbOdometryChain(fwd, 0.0, 1);
  PerturbOdometryChain(rev, 0.0, 1);
  const PerturbStats st = PerturbOdometryChain(gap, 0.0, 1);
  for (int v = 0; v < 4; ++v) CHECK((fwd.variables()[v].value - rev.variables()[v].value).norm() < 1e-12);
  CHECK(fwd.variables()[3].value.z() == Approx(1.5));
  CHECK(st.chain_steps == 2);
  CHECK(st.kept_steps == 1);
  // Pose 3 follows pose 2 by the file's relative pose (1, 0.1, 0.05) rotated into the new frame of 2.
  const Graph orig = Line(false, true);
  const SE2 rel = Between(orig.variables()[2].pose(), orig.variables()[3].pose());
  const SE2 want = gap.variables()[2].pose() * rel;
  CHECK((gap.variables()[3].value - want.vector()).norm() < 1e-12);
}

TEST_CASE("Bad perturbation arguments are clear errors", "[graph][perturb]") {
  Graph g = Line(false, false);
  CHECK_THROWS_WITH(PerturbOdometryChain(g, -0.1, 1), Catch::Contains("heading sigma -0.1 rad") &&
                                                          Catch::Contains("expected a finite value >= 0"));
  CHECK_THROWS_WITH(PerturbOdometryChain(g, std::nan(""), 1), Catch::Contains("expected a finite value >= 0"));
  Graph one;
  one.AddPose(0, SE2());
  CHECK_THROWS_WITH(PerturbOdometryChain(one, 0.1, 1), Catch::Contains("at least 2 poses"));
}

TEST_CASE("From perturbed starts the solver reaches the clean file's optimum", "[graph][perturb][solver][data]") {
  // The measurements are unchanged, so the optimum is the clean file's. The solver stops when the
  // relative cost decrease falls below cost_tolerance (1e-6) and Gauss-Newton's remaining decrease
  // after such a step is smaller still: the two chi2 agree to a few cost tolerances (10 allowed).
  for (const char* file : {"intel_g2o_edition.g2o", "manhattan_olson_3500.g2o"}) {
    const Graph clean = ReadG2o(kDataDir + file);
    Graph ref = clean;
    SolverOptions o;
    const double tol = 10.0 * o.cost_tolerance;
    Solver(o).Solve(ref);
    const double chi2_ref = ref.Chi2();
    for (double deg : {1.0, 3.0, 10.0}) {
      Graph g = clean;
      PerturbOdometryChain(g, deg * M_PI / 180.0, 1);
      const Summary s = Solver(o).Solve(g);
      INFO(file << " " << deg << " deg, linear init: " << s.FullReport());
      CHECK(s.linear_init);  // the linear start uses the measurements only, not the perturbed values
      CHECK(s.termination == Termination::kConverged);
      CHECK(std::abs(s.chi2_final - chi2_ref) < tol * chi2_ref);
    }
    // From the perturbed values themselves (no linear start), at a moderate level.
    SolverOptions plain = o;
    plain.linear_init = false;
    Graph g = clean;
    PerturbOdometryChain(g, 1.0 * M_PI / 180.0, 1);
    const Summary s = Solver(plain).Solve(g);
    INFO(file << " 1 deg, from the perturbed values: " << s.FullReport());
    CHECK_FALSE(s.linear_init);
    CHECK(s.termination == Termination::kConverged);
    CHECK(std::abs(s.chi2_final - chi2_ref) < tol * chi2_ref);
  }
}
