// Solver behaviour on graphs with known answers (algorithms.md §5.4b tests 3-6).
#include <random>

#include <Eigen/LU>
#include <catch2/catch.hpp>

#include "maploc/graph/edges.hpp"
#include "maploc/graph/io.hpp"
#include "maploc/graph/solver.hpp"
#include "maploc/common/build_paths.hpp"

using namespace maploc;
using namespace maploc::graph;

namespace {

const std::string kDataDir = std::string(MAPLOC_SOURCE_DIR) + "/tests/data/graph/";

// A square loop of 4 poses plus 2 landmarks with exact measurements, initialised with noise.
Graph ConsistentLoop(std::mt19937& rng, bool fix_first) {
  std::normal_distribution<double> n(0.0, 0.3);
  const std::vector<SE2> truth = {SE2(0, 0, 0), SE2(4, 0, M_PI / 2), SE2(4, 4, M_PI), SE2(0, 4, -M_PI / 2)};
  const std::vector<Eigen::Vector2d> lms = {{2, 2}, {5, 1}};
  Graph g;
  for (int i = 0; i < 4; ++i) {
    const SE2& t = truth[i];
    g.AddPose(i, i == 0 ? t : SE2(t.x + n(rng), t.y + n(rng), t.theta + 0.3 * n(rng)), fix_first && i == 0);
  }
  for (int j = 0; j < 2; ++j) g.AddPoint(10 + j, lms[j] + Eigen::Vector2d(n(rng), n(rng)));
  Eigen::Matrix3d info = Eigen::Vector3d(100, 100, 400).asDiagonal();
  for (int i = 0; i < 4; ++i) g.AddOdometryEdge(i, (i + 1) % 4, Between(truth[i], truth[(i + 1) % 4]), info);
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 2; ++j) {
      g.AddPoseLandmarkEdge(i, 10 + j, truth[i].Inverse() * lms[j], 50 * Eigen::Matrix2d::Identity());
    }
  }
  return g;
}

// RMS position difference between the poses of two graphs with the same variables.
double RmsPoseDifference(const Graph& a, const Graph& b) {
  double s = 0.0;
  int n = 0;
  for (size_t i = 0; i < a.variables().size(); ++i) {
    if (a.variables()[i].type != VariableType::kPose) continue;
    s += (a.variables()[i].value.head<2>() - b.variables()[i].value.head<2>()).squaredNorm();
    ++n;
  }
  return std::sqrt(s / n);
}

}  // namespace

TEST_CASE("A consistent loop with landmarks converges to chi2 zero", "[graph][solver]") {
  for (const Method method : {Method::kGaussNewton, Method::kLevenbergMarquardt}) {
    std::mt19937 rng(11);
    Graph g = ConsistentLoop(rng, true);
    const double chi2_0 = g.Chi2();
    SolverOptions o;
    o.method = method;
    Solver solver(o);
    const Summary s = solver.Solve(g);
    INFO(s.FullReport());
    REQUIRE(chi2_0 > 10.0);  // the noisy start is really off
    REQUIRE(s.termination == Termination::kConverged);
    REQUIRE(s.chi2_final < 1e-12);
    REQUIRE(s.successful_iterations <= 8);
    // Exact measurements: the solution is the ground truth (pose 0 is fixed at its true value).
    REQUIRE(g.variables()[g.VariableIndex(2)].value.head<2>().isApprox(Eigen::Vector2d(4, 4), 1e-6));
    REQUIRE(g.variables()[g.VariableIndex(11)].value.head<2>().isApprox(Eigen::Vector2d(5, 1), 1e-6));
  }
}

TEST_CASE("Fixed variables do not move and fix the gauge", "[graph][solver]") {
  std::mt19937 rng(12);
  Graph g = ConsistentLoop(rng, true);
  g.SetFixed(11, true);  // a landmark too, at its (noisy) initial value
  const Eigen::Vector3d p0 = g.variables()[g.VariableIndex(0)].value;
  const Eigen::Vector3d l1 = g.variables()[g.VariableIndex(11)].value;
  SolverOptions o;
  o.method = Method::kGaussNewton;  // undamped: a gauge freedom would make H singular
  o.fix_gauge = false;
  Solver solver(o);
  const Summary s = solver.Solve(g);
  INFO(s.FullReport());
  REQUIRE(s.factorization_failures == 0);
  REQUIRE(s.num_unknowns == 3 * 3 + 2);
  REQUIRE(g.variables()[g.VariableIndex(0)].value == p0);
  REQUIRE(g.variables()[g.VariableIndex(11)].value == l1);

  // The same graph with nothing fixed has a 3-dof gauge freedom: undamped GN cannot factorise.
  std::mt19937 rng2(12);
  Graph free_graph = ConsistentLoop(rng2, false);
  const Summary s2 = solver.Solve(free_graph);
  REQUIRE(s2.factorization_failures > 0);
  // ... unless the solver fixes the first pose itself.
  o.fix_gauge = true;
  solver.set_options(o);
  std::mt19937 rng3(12);
  Graph gauge_graph = ConsistentLoop(rng3, false);
  const Eigen::Vector3d q0 = gauge_graph.variables()[0].value;
  const Summary s3 = solver.Solve(gauge_graph);
  REQUIRE(s3.gauge_fixed_id == 0);
  REQUIRE(s3.factorization_failures == 0);
  REQUIRE(gauge_graph.variables()[0].value == q0);
  REQUIRE(s3.chi2_final < 1e-12);
}

TEST_CASE("The symbolic analysis is reused while the pattern is unchanged", "[graph][solver]") {
  std::mt19937 rng(13);
  Graph g = ConsistentLoop(rng, true);
  Solver solver;
  REQUIRE(solver.Solve(g).analyzed);
  REQUIRE_FALSE(solver.Solve(g).analyzed);
  g.AddPose(4, SE2(-1, 0, 0));
  g.AddOdometryEdge(0, 4, SE2(-1, 0, 0), Eigen::Matrix3d::Identity());
  const Summary s = solver.Solve(g);
  REQUIRE(s.analyzed);
  REQUIRE(s.num_unknowns == 4 * 3 + 2 * 2);
  REQUIRE(s.chi2_final < 1e-12);
}

TEST_CASE("A zero time budget returns the initial iterate and says so", "[graph][solver]") {
  std::mt19937 rng(14);
  Graph g = ConsistentLoop(rng, true);
  const double chi2_0 = g.Chi2();
  SolverOptions o;
  o.max_solve_ms = 1e-9;
  Solver solver(o);
  const Summary s = solver.Solve(g);
  REQUIRE(s.termination == Termination::kTimeBudget);
  REQUIRE(s.IsSolutionUsable());
  REQUIRE(s.chi2_final == Approx(chi2_0));
}

TEST_CASE("Marginal covariances match the dense linear-Gaussian propagation", "[graph][solver]") {
  // Pose 0 with a prior (covariance P0), pose 1 by odometry (covariance Q), landmark from pose 1.
  // Consistent measurements, so the linearisation point is the optimum and the marginals are
  // P1 = B^-1 A P0 A^T B^-T + B^-1 Q B^-T (A, B: odometry Jacobians), independently of CHOLMOD.
  const SE2 x0(1, 2, 0.3), z(2, 0.5, 0.4);
  const SE2 x1 = x0 * z;
  Eigen::Matrix3d P0;
  P0 << 0.5, 0.1, 0.02, 0.1, 0.3, 0.01, 0.02, 0.01, 0.05;
  const Eigen::Matrix3d Q = Eigen::Vector3d(0.04, 0.02, 0.01).asDiagonal();
  Graph g;
  g.AddPose(0, x0);
  g.AddPose(1, x1);
  g.AddPosePrior(0, x0, P0.inverse());
  g.AddOdometryEdge(0, 1, z, Q.inverse());
  Eigen::Matrix3d A, B;
  OdometryError(x0, x1, z, &A, &B);
  const Eigen::Matrix3d Bi = B.inverse();
  const Eigen::Matrix3d P1 = Bi * A * P0 * A.transpose() * Bi.transpose() + Bi * Q * Bi.transpose();
  Solver solver;
  std::vector<Eigen::MatrixXd> cov;
  REQUIRE(solver.ComputeMarginals(g, {0, 1}, &cov));
  REQUIRE(cov.size() == 2);
  INFO("cov0\n" << cov[0] << "\ncov1\n" << cov[1] << "\nexpected\n" << P1);
  REQUIRE((cov[0] - P0).cwiseAbs().maxCoeff() < 1e-9);
  REQUIRE((cov[1] - P1).cwiseAbs().maxCoeff() < 1e-9);
}

TEST_CASE("Intel and M3500 converge to the established chi2", "[graph][solver][data]") {
  // Targets: an established solver's results on the same files, 1e-3 relative.
  const std::vector<std::pair<std::string, double>> cases = {{"intel_g2o_edition.g2o", 546.46},
                                                             {"manhattan_olson_3500.g2o", 146.08}};
  for (const auto& [file, target] : cases) {
    for (const Method method : {Method::kGaussNewton, Method::kLevenbergMarquardt}) {
      Graph g = ReadG2o(kDataDir + file);
      SolverOptions o;
      o.method = method;
      Solver solver(o);
      const Summary s = solver.Solve(g);
      INFO(file << " " << s.FullReport());
      REQUIRE(s.termination == Termination::kConverged);
      REQUIRE(std::abs(s.chi2_final - target) < 1e-3 * target);
    }
  }
}

TEST_CASE("Robust kernels reject gross outlier loop closures on M3500", "[graph][solver][robust][data]") {
  const Graph original = ReadG2o(kDataDir + "manhattan_olson_3500.g2o");
  Graph clean = original;
  Solver solver;
  REQUIRE(solver.Solve(clean).termination == Termination::kConverged);

  // 20 false loop closures between random pose pairs far apart in time, with random relative
  // poses and the information of a typical M3500 loop edge (the first non-sequential one).
  Eigen::Matrix3d info = Eigen::Matrix3d::Identity();
  for (const Edge& e : original.edges()) {
    if (std::abs(original.variables()[e.var1].id - original.variables()[e.var0].id) > 1) {
      info = e.information;
      break;
    }
  }
  std::mt19937 rng(21);
  std::uniform_int_distribution<int> pick(0, 3499);
  std::uniform_real_distribution<double> off(-10, 10), ang(-M_PI, M_PI);
  Graph with_outliers = original;
  for (int k = 0; k < 20;) {
    const int i = pick(rng), j = pick(rng);
    if (std::abs(i - j) < 100) continue;
    with_outliers.AddOdometryEdge(i, j, SE2(off(rng), off(rng), ang(rng)), info);
    ++k;
  }
  Graph plain = with_outliers;
  solver.Solve(plain);
  const double plain_error = RmsPoseDifference(plain, clean);

  // Dynamic covariance scaling (Agarwal et al. ICRA 2013) with Phi = 1 leaves the M3500 inliers
  // (mean chi2 per edge 146 / 5598 = 0.03) at weight 1 and drives an outlier's weight to
  // 4 Phi^2 / s^2. Measured when this test was written: plain 40.6 m RMS from the clean optimum,
  // DCS 0.76 m (Cauchy delta 2.80 from the same odometry start: 19.6 m, a local minimum;
  // Huber 36.8 m). Asserted: the outliers really hurt the plain cost (> 10 m) and DCS is at
  // least 10x closer and within 2 m (M3500 spans ~100 m; 2 m is ~2.5x the measured value).
  Graph robust = with_outliers;
  for (size_t k = 0; k < robust.edges().size(); ++k) {
    const Edge& e = robust.edges()[k];
    robust.UpdateEdge(static_cast<int>(k), e.measurement, e.information, RobustKernel::Dcs(1.0));
  }
  const Summary s = solver.Solve(robust);
  const double robust_error = RmsPoseDifference(robust, clean);
  INFO("plain RMS " << plain_error << " m, DCS RMS " << robust_error << " m\n" << s.FullReport());
  REQUIRE(s.termination == Termination::kConverged);
  REQUIRE(plain_error > 10.0);
  REQUIRE(robust_error < 0.1 * plain_error);
  REQUIRE(robust_error < 2.0);
}

TEST_CASE("The linear initialisation solves a consistent pose graph exactly", "[graph][solver][init]") {
  // Three laps of a 24-pose circle (heading winds through +-pi three times) with a loop closure
  // from every pose to the same place one lap later; measurements exact, start all at zero.
  // With exact measurements the regularised orientation problem and then the position problem
  // have zero residual (LAGO, Carlone et al. 2014), so the start is already the optimum.
  const int per_lap = 24, laps = 3, n = per_lap * laps;
  std::vector<SE2> truth;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / per_lap;
    truth.emplace_back(10 * std::cos(a), 10 * std::sin(a), a + M_PI / 2);
  }
  const Eigen::Matrix3d info = Eigen::Vector3d(100, 100, 400).asDiagonal();
  auto make = [&]() {
    Graph g;
    g.AddPose(0, truth[0]);
    for (int i = 1; i < n; ++i) g.AddPose(i, SE2());
    for (int i = 1; i < n; ++i) g.AddOdometryEdge(i - 1, i, Between(truth[i - 1], truth[i]), info);
    for (int i = 0; i + per_lap < n; ++i) g.AddOdometryEdge(i, i + per_lap, Between(truth[i], truth[i + per_lap]), info);
    return g;
  };
  Graph g = make();
  Solver solver;
  const Summary s = solver.Solve(g);
  INFO(s.FullReport());
  REQUIRE(s.linear_init);
  CHECK(s.chi2_initial > 1e4);
  CHECK(s.chi2_final < 1e-12);
  CHECK(s.iterations <= 1);  // nothing left for the nonlinear solve
  for (int i = 0; i < n; ++i) {
    const SE2 x = g.variables()[g.VariableIndex(i)].pose();
    CHECK((x.translation() - truth[i].translation()).norm() < 1e-6);
    CHECK(std::abs(WrapAngle(x.theta - truth[i].theta)) < 1e-9);
  }
  // Without it the same graph needs nonlinear iterations (and may not reach the optimum).
  Graph g2 = make();
  SolverOptions o;
  o.linear_init = false;
  Solver plain(o);
  const Summary s2 = plain.Solve(g2);
  CHECK_FALSE(s2.linear_init);
  CHECK(s2.iterations > s.iterations);
}

TEST_CASE("The linear initialisation is not used on anchored graphs", "[graph][solver][init]") {
  Graph g;
  g.AddPose(0, SE2(), /*fixed=*/true);
  g.AddPose(1, SE2(0.5, 0, 0));
  g.AddOdometryEdge(0, 1, SE2(1, 0, 0), Eigen::Matrix3d::Identity());
  Solver solver;
  CHECK_FALSE(solver.Solve(g).linear_init);  // a fixed variable: the graph's own frame
}

TEST_CASE("The 3x3 block factorisation of pose graphs gives CHOLMOD's solution", "[graph][solver][data]") {
  // The same elimination order and arithmetic up to rounding: the iterations match, and the
  // final chi2 (stationary at the optimum, so step rounding of ~cond(H) eps ~ 1e-8 enters only at
  // second order) agrees to 1e-9 relative.
  for (const char* file : {"intel_g2o_edition.g2o", "manhattan_olson_3500.g2o"}) {
    Graph a = ReadG2o(kDataDir + file), b = a;
    SolverOptions o;
    o.linear_init = false;  // several nonlinear iterations through both factorisations
    Solver block_solver(o);
    o.factorization = Factorization::kSimplicial;
    Solver cholmod_solver(o);
    const Summary sa = block_solver.Solve(a), sb = cholmod_solver.Solve(b);
    INFO(file << "\n" << sa.FullReport() << sb.FullReport());
    CHECK(sa.factorization_used == "block LL' (3x3)");
    CHECK(sb.factorization_used == "simplicial LDL'");
    CHECK(sa.nnz_l == sb.nnz_l);  // same order, same fill
    CHECK(sa.iterations == sb.iterations);
    CHECK(std::abs(sa.chi2_final - sb.chi2_final) < 1e-9 * sb.chi2_final);
    CHECK(RmsPoseDifference(a, b) < 1e-6);
    // Marginals through either factor (the same H^-1 columns).
    std::vector<Eigen::MatrixXd> ca, cb;
    REQUIRE(block_solver.ComputeMarginals(a, {1, 100, 500}, &ca));
    REQUIRE(cholmod_solver.ComputeMarginals(a, {1, 100, 500}, &cb));
    for (size_t k = 0; k < ca.size(); ++k) {
      CHECK((ca[k] - cb[k]).cwiseAbs().maxCoeff() < 1e-9 * cb[k].cwiseAbs().maxCoeff());
    }
  }
}

TEST_CASE("The block factorisation reports a singular pose graph as a failure", "[graph][solver]") {
  // A consistent square loop of poses with nothing fixed: a 3-dof gauge freedom, H singular.
  const std::vector<SE2> truth = {SE2(0, 0, 0), SE2(4, 0, M_PI / 2), SE2(4, 4, M_PI), SE2(0, 4, -M_PI / 2)};
  auto make = [&]() {
    Graph g;
    for (int i = 0; i < 4; ++i) g.AddPose(i, SE2(truth[i].x + 0.1 * i, truth[i].y - 0.05 * i, truth[i].theta + 0.02 * i));
    const Eigen::Matrix3d info = Eigen::Vector3d(100, 100, 400).asDiagonal();
    for (int i = 0; i < 4; ++i) g.AddOdometryEdge(i, (i + 1) % 4, Between(truth[i], truth[(i + 1) % 4]), info);
    return g;
  };
  SolverOptions o;
  o.method = Method::kGaussNewton;  // undamped
  o.fix_gauge = false;
  o.linear_init = false;
  Graph g = make();
  const Summary s = Solver(o).Solve(g);
  INFO(s.FullReport());
  CHECK(s.factorization_used == "block LL' (3x3)");
  CHECK(s.factorization_failures > 0);
  o.fix_gauge = true;
  Graph g2 = make();
  const Summary s2 = Solver(o).Solve(g2);
  INFO(s2.FullReport());
  CHECK(s2.factorization_failures == 0);
  CHECK(s2.chi2_final < 1e-12);
}
