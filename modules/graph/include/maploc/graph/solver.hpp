#pragma once
// Sparse nonlinear least squares on a Graph with CHOLMOD (algorithms.md §5.2-5.4):
// Gauss-Newton or Levenberg-Marquardt (Nielsen's damping schedule), robust kernels by IRLS,
// fixed variables without columns, the symbolic analysis reused while the graph's sparsity
// pattern is unchanged, and a time budget that returns the best iterate.
// Options / Summary follow ceres::Solver (requested vs used, time per phase, why it stopped).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "maploc/common/params.hpp"
#include "maploc/graph/graph.hpp"

namespace maploc::graph {

enum class Method : int8_t { kGaussNewton = 0, kLevenbergMarquardt = 1 };
/// kAuto: a pure pose graph (every free variable an SE(2) pose) in block AMD order is factorised
/// on its 3x3 blocks (the solver's own block LL', no CHOLMOD factor), anything else by CHOLMOD,
/// which picks simplicial or supernodal. kSimplicial / kSupernodal: CHOLMOD's, always.
enum class Factorization : int8_t { kAuto = 0, kSimplicial = 1, kSupernodal = 2 };
/// Fill-reducing ordering. kBlockAmd: AMD on the variable (block) graph, H assembled directly in
/// that order and factorised by CHOLMOD with its natural ordering, so cholmod_factorize needs no
/// permuted transposes of H each iteration (they were ~8% of an M3500 solve) and the analysis
/// orders 3x fewer nodes. The others are CHOLMOD's strategies on the scalar matrix (kDefault:
/// AMD, METIS when AMD fills poorly).
enum class Ordering : int8_t { kBlockAmd = 0, kDefault = 1, kAmd = 2, kMetis = 3, kNesdis = 4, kNatural = 5 };
/// LM damping matrix D in (H + lambda D): identity (Levenberg) or diag(H) (Marquardt).
enum class Damping : int8_t { kIdentity = 0, kDiagonal = 1 };

const char* MethodName(Method m);
const char* FactorizationName(Factorization f);

/// The names of the options' values in a config file (and of `maploc bench graph`'s flags).
inline params::Choices<Method> MethodChoices() {
  return {{"levenberg-marquardt", Method::kLevenbergMarquardt}, {"gauss-newton", Method::kGaussNewton}};
}
inline params::Choices<Factorization> FactorizationChoices() {
  return {{"auto", Factorization::kAuto}, {"simplicial", Factorization::kSimplicial},
          {"supernodal", Factorization::kSupernodal}};
}
inline params::Choices<Ordering> OrderingChoices() {
  return {{"block-amd", Ordering::kBlockAmd}, {"default", Ordering::kDefault}, {"amd", Ordering::kAmd},
          {"metis", Ordering::kMetis},        {"nesdis", Ordering::kNesdis},   {"natural", Ordering::kNatural}};
}
inline params::Choices<Damping> DampingChoices() {
  return {{"diagonal", Damping::kDiagonal}, {"identity", Damping::kIdentity}};
}

struct SolverOptions {
  Method method = Method::kLevenbergMarquardt;  // GN was non-monotone on DLR (algorithms.md §5.2)
  Factorization factorization = Factorization::kAuto;  // 3x3 blocks on pose graphs, else CHOLMOD picks
  /// Marquardt's diag(H) scaling: M3500 is so ill-conditioned that identity damping of
  /// 1e-5 max(diag H) (algorithms.md §5.2) truncated the weak directions and needed 28
  /// iterations where Gauss-Newton needs 5; scale-invariant diag(H) damping with a small tau
  /// needs 5-6 and still protects DLR and Victoria Park from divergence.
  Damping damping = Damping::kDiagonal;
  Ordering ordering = Ordering::kBlockAmd;
  int max_iterations = 50;          // outer iterations (accepted or rejected steps) [-]
  double max_solve_ms = 0.0;        // wall-time budget of Solve() [ms]; <= 0: unlimited
  double step_tolerance = 1e-6;     // stop when ||dx|| < tol (||x|| + tol) [-]
  double cost_tolerance = 1e-6;     // stop when |F_old - F_new| < tol F_old [-]
  double gradient_tolerance = 1e-10;  // stop when max |g| < tol [-]
  /// Initial lambda: tau * max(diag H) for kIdentity, tau for kDiagonal (Madsen-Nielsen) [-].
  double initial_lambda_tau = 1e-8;
  double min_diagonal = 1e-6;       // clamp of diag(H) entries used by kDiagonal damping [-]
  int max_consecutive_rejections = 20;  // LM gives up after this many rejected steps [-]
  /// After an accepted step, solve with the previous factor to predict the next decrease and
  /// stop when it is below cost_tolerance: saves the last factorisation (M3500: 4 instead of 5).
  bool use_chord_test = true;
  /// Start pure pose graphs (poses and odometry edges only, gauge fixed by fix_gauge) from the
  /// linear orientation-then-position estimate of LAGO (Carlone et al., IJRR 2014), kept only
  /// when it lowers the cost: fewer nonlinear iterations from a poor odometry start.
  bool linear_init = true;
  /// Fix the first pose when no variable is fixed and no unary edge anchors the graph, so the
  /// gauge is unique (g2o does the same for its files).
  bool fix_gauge = true;

  template <typename A>
  void Serialize(A* a) {
    using namespace params;
    a->VisitEnum("method", &method, MethodChoices(), "Gauss-Newton or Levenberg-Marquardt");
    a->VisitEnum("factorization", &factorization, FactorizationChoices(), "CHOLMOD factorisation");
    a->VisitEnum("damping", &damping, DampingChoices(), "LM damping matrix D in (H + lambda D)");
    a->VisitEnum("ordering", &ordering, OrderingChoices(), "fill-reducing ordering");
    a->Visit("max_iterations", &max_iterations, "-", "outer iterations (accepted or rejected steps)", AtLeast(1));
    a->Visit("max_solve_ms", &max_solve_ms, "ms", "wall-time budget of a solve (<= 0: unlimited)");
    a->Visit("step_tolerance", &step_tolerance, "-", "stop when ||dx|| < tol (||x|| + tol)", NonNegative());
    a->Visit("cost_tolerance", &cost_tolerance, "-", "stop when the relative cost decrease is below this",
             NonNegative());
    a->Visit("gradient_tolerance", &gradient_tolerance, "-", "stop when max |g| is below this", NonNegative());
    a->Visit("initial_lambda_tau", &initial_lambda_tau, "-", "initial LM damping (x max(diag H) for identity damping)",
             Positive());
    a->Visit("min_diagonal", &min_diagonal, "-", "clamp of diag(H) entries in diagonal damping", Positive());
    a->Visit("max_consecutive_rejections", &max_consecutive_rejections, "-", "LM gives up after this many rejected steps",
             AtLeast(1));
    a->Visit("use_chord_test", &use_chord_test, "-", "predict the next decrease with the previous factor");
    a->Visit("linear_init", &linear_init, "-", "start pure pose graphs from the linear (LAGO) estimate");
    a->Visit("fix_gauge", &fix_gauge, "-", "fix the first pose when nothing anchors the graph");
  }

  /// Ranges (Serialize) and the cross-field conditions; on failure a one-line reason naming the field.
  bool Validate(std::string* why) const;
};

enum class Termination : int8_t {
  kConverged = 0,      // step, cost or gradient tolerance reached
  kMaxIterations = 1,
  kTimeBudget = 2,     // max_solve_ms hit: the graph holds the best iterate found
  kFailed = 3,         // no descent possible (factorization failures or too many rejections)
  kNoVariables = 4,    // nothing to optimise (all fixed or empty)
};
const char* TerminationName(Termination t);

struct IterationInfo {
  int iteration = 0;
  double cost = 0.0;        // robust cost after the iteration (of the accepted iterate)
  double lambda = 0.0;      // damping used [-]
  double step_norm = 0.0;   // ||dx||
  double gain_ratio = 0.0;  // actual / predicted reduction (LM)
  bool accepted = true;
  double iteration_ms = 0.0;
};

struct Summary {
  Method method_requested = Method::kLevenbergMarquardt;
  Method method_used = Method::kLevenbergMarquardt;
  Factorization factorization_requested = Factorization::kAuto;
  std::string factorization_used;  // "block LL' (3x3)", "simplicial LDL'", "supernodal LL'"
  std::string ordering_used;       // CHOLMOD's chosen fill-reducing ordering ("AMD", "METIS", ...)
  Termination termination = Termination::kFailed;
  std::string message;             // human-readable reason

  int num_poses = 0, num_points = 0, num_edges = 0;
  int num_fixed = 0;
  int64_t gauge_fixed_id = -1;     // id of the pose fixed by fix_gauge, -1 when none was needed
  int num_unknowns = 0;
  int64_t nnz_h = 0;               // nonzeros of the upper triangle of H
  int64_t nnz_l = 0;               // nonzeros of the factor
  double factor_flops = 0.0;       // flops of one numeric factorisation (CHOLMOD's estimate)
  bool analyzed = false;           // true when this Solve ran the symbolic analysis
  bool linear_init = false;        // the nonlinear solve started from the linear estimate

  int iterations = 0;              // outer iterations run (accepted + rejected)
  int successful_iterations = 0;
  int factorization_failures = 0;  // CHOLMOD_NOT_POSDEF, answered by raising lambda
  int factorizations = 0;          // numeric factorisations run
  double chi2_initial = 0.0, chi2_final = 0.0;  // sum e^T Omega e
  double cost_initial = 0.0, cost_final = 0.0;  // sum rho(e^T Omega e)

  double init_ms = 0.0;      // linear initialisation (tried or used)
  double pattern_ms = 0.0;   // building the CSC pattern of H
  double analyze_ms = 0.0;   // cholmod_analyze
  double linearize_ms = 0.0; // errors, Jacobians, H and g
  double factorize_ms = 0.0; // cholmod_factorize
  double solve_ms = 0.0;     // cholmod_solve
  double evaluate_ms = 0.0;  // cost of trial points
  double total_ms = 0.0;     // wall time
  double total_cpu_ms = 0.0; // CPU time of the calling thread (less sensitive to a loaded machine)
  double peak_memory_bytes = 0.0;  // CHOLMOD's peak (cholmod_common::memory_usage)

  std::vector<IterationInfo> trace;

  bool IsSolutionUsable() const {
    return termination == Termination::kConverged || termination == Termination::kMaxIterations ||
           termination == Termination::kTimeBudget;
  }
  std::string BriefReport() const;
  std::string FullReport() const;
};

class Solver {
 public:
  /// Throws maploc::Error when the options are invalid.
  explicit Solver(const SolverOptions& options = {});
  ~Solver();
  Solver(const Solver&) = delete;
  Solver& operator=(const Solver&) = delete;

  const SolverOptions& options() const { return options_; }
  void set_options(const SolverOptions& options);

  /// Optimises the graph's values in place. Never throws for numerical trouble: the summary says.
  Summary Solve(Graph& graph);

  /// Marginal covariances of the given (free) variables at the graph's current values:
  /// factorises the undamped H and solves for the needed columns. Blocks are Dim x Dim; a fixed
  /// variable gets a zero block. Returns false when H is not positive definite.
  bool ComputeMarginals(const Graph& graph, const std::vector<int>& variable_indices,
                        std::vector<Eigen::MatrixXd>* covariances);

 private:
  struct Impl;
  class SolveRun;  // one Solve() (solver.cpp)
  SolverOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace maploc::graph
