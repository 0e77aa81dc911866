// Gauss-Newton / Levenberg-Marquardt on CHOLMOD (algorithms.md §5.2, §5.4b).
//
// H is stored as the upper triangle in CSC with a pattern computed once per graph structure:
// every edge knows where its blocks live in H->x, so each iteration writes values in place
// (no triplet sort) and only cholmod_factorize runs; cholmod_analyze runs again only when
// the graph's structure_version() changed.
#include "maploc/graph/solver.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

#include <time.h>

#include <amd.h>
#include <cholmod.h>

#include "maploc/common/error.hpp"
#include "maploc/common/stopwatch.hpp"
#include "maploc/common/time.hpp"
#include "maploc/graph/edges.hpp"
#include "solver_impl.hpp"

namespace maploc::graph {

const char* MethodName(Method m) {
  return m == Method::kGaussNewton ? "gauss-newton" : "levenberg-marquardt";
}
const char* FactorizationName(Factorization f) {
  switch (f) {
    case Factorization::kAuto: return "auto";
    case Factorization::kSimplicial: return "simplicial";
    case Factorization::kSupernodal: return "supernodal";
  }
  return "?";
}
const char* TerminationName(Termination t) {
  switch (t) {
    case Termination::kConverged: return "converged";
    case Termination::kMaxIterations: return "max_iterations";
    case Termination::kTimeBudget: return "time_budget";
    case Termination::kFailed: return "failed";
    case Termination::kNoVariables: return "no_variables";
  }
  return "?";
}

bool SolverOptions::Validate(std::string* why) const {
  const std::string range = params::Check(*this);
  if (!range.empty()) {
    if (why) *why = range;
    return false;
  }
  if (!std::isfinite(max_solve_ms)) {
    if (why) *why = "max_solve_ms must be finite (<= 0: unlimited) [ms]";
    return false;
  }
  return true;
}

namespace {

const char* OrderingName(int ordering) {
  switch (ordering) {
    case CHOLMOD_NATURAL: return "natural";
    case CHOLMOD_GIVEN: return "given";
    case CHOLMOD_AMD: return "AMD";
    case CHOLMOD_METIS: return "METIS";
    case CHOLMOD_NESDIS: return "NESDIS";
    case CHOLMOD_COLAMD: return "COLAMD";
    case CHOLMOD_POSTORDERED: return "postordered";
  }
  return "?";
}

}  // namespace


Solver::Solver(const SolverOptions& options) : impl_(std::make_unique<Impl>()) { set_options(options); }
Solver::~Solver() = default;

void Solver::set_options(const SolverOptions& options) {
  std::string why;
  if (!options.Validate(&why)) throw Error("graph solver options: " + why);
  if (options.factorization != options_.factorization || options.ordering != options_.ordering) impl_->version = std::numeric_limits<uint64_t>::max();
  options_ = options;
  impl_->c.print = 0;  // statuses are checked and reported in the Summary
  impl_->c.quick_return_if_not_posdef = 1;
}

/// One Solve(): the start (pattern, linear initialisation, first linearisation), the
/// iterations (Step: one damped Gauss-Newton step, accepted or rejected) and the convergence
/// tests after an accepted step (Converged), and the summary (Finish).
class Solver::SolveRun {
 public:
  SolveRun(Impl& m, const SolverOptions& opt, Graph& graph)
      : m_(m), opt_(opt), graph_(graph), lm_(opt.method == Method::kLevenbergMarquardt) {}

  Summary Run() {
    Start();
    if (m_.n == 0) return Finish(Termination::kNoVariables, "no free variables");
    InitDamping();
    if (GradMax() <= opt_.gradient_tolerance) return Finish(Termination::kConverged, "gradient tolerance at the start");
    Termination term = Termination::kMaxIterations;
    std::string msg = "max_iterations reached";
    while (s_.iterations < opt_.max_iterations) {
      if (opt_.max_solve_ms > 0.0 && total_.ElapsedMs() + last_iteration_ms_ > opt_.max_solve_ms) {
        term = Termination::kTimeBudget;
        msg = "time budget reached before iteration " + std::to_string(s_.iterations + 1);
        break;
      }
      if (Step(&term, &msg)) break;
    }
    if (!lm_ && m_.ActiveCost(graph_) > best_cost_) {
      m_.Restore(graph_, m_.best);  // GN is not monotone: hand back the best iterate
      msg += " (best iterate restored)";
    }
    return Finish(term, msg);
  }

 private:
  /// The summary's problem description, the pattern, the linear initialisation and the first
  /// linearisation.
  void Start() {
    s_.method_requested = s_.method_used = opt_.method;
    s_.factorization_requested = opt_.factorization;
    s_.num_poses = graph_.num_poses();
    s_.num_points = graph_.num_points();
    s_.num_edges = static_cast<int>(graph_.edges().size());
    for (const auto& v : graph_.variables()) s_.num_fixed += v.fixed ? 1 : 0;

    m_.EnsurePattern(graph_, opt_, &s_);
    s_.gauge_fixed_id = m_.gauge_var >= 0 ? graph_.variables()[m_.gauge_var].id : -1;
    s_.num_unknowns = m_.n;
    s_.nnz_h = m_.n > 0 ? static_cast<int*>(m_.H->p)[m_.n] : 0;
    s_.nnz_l = m_.use_block ? m_.block.nnz_l() : static_cast<int64_t>(m_.c.lnz);
    s_.factor_flops = m_.use_block ? m_.block.flops() : m_.c.fl;
    if (m_.use_block) {
      s_.ordering_used = "block AMD";
    } else if (m_.L != nullptr) {
      s_.ordering_used = m_.block_amd ? std::string("block AMD (CHOLMOD ") + OrderingName(m_.L->ordering) + ")"
                                      : OrderingName(m_.L->ordering);
    }
    bool costs_known = false;
    if (opt_.linear_init && m_.n > 0 && m_.CanInitializeLinearly(graph_)) {
      Stopwatch isw;
      graph_.Costs(&s_.chi2_initial, &s_.cost_initial);  // of the given values
      costs_known = true;
      m_.Save(graph_, &m_.backup);
      double chi2_lin = 0.0, cost_lin = 0.0;
      if (m_.InitializeLinearly(graph_)) graph_.Costs(&chi2_lin, &cost_lin);
      s_.linear_init = std::isfinite(cost_lin) && cost_lin > 0.0 && cost_lin < s_.cost_initial;
      if (!s_.linear_init) m_.Restore(graph_, m_.backup);
      s_.init_ms = isw.ElapsedMs();
    }
    Stopwatch sw;
    cost_ = m_.n > 0 ? m_.Linearize(graph_) : graph_.RobustCost();
    s_.linearize_ms += sw.ElapsedMs();
    if (!costs_known) graph_.Costs(&s_.chi2_initial, &s_.cost_initial);
    // Tolerances stay relative to the whole cost, of which the skipped edges are a constant part
    // (none after a linear initialisation: every edge is active then).
    constant_cost_ = s_.linear_init ? 0.0 : std::max(0.0, s_.cost_initial - cost_);
  }

  void InitDamping() {
    for (double d : m_.hdiag) max_diag_ = std::max(max_diag_, d);
    lambda_ = lm_ ? (opt_.damping == Damping::kIdentity ? opt_.initial_lambda_tau * std::max(max_diag_, 1e-12)
                                                        : opt_.initial_lambda_tau)
                  : 0.0;
    best_cost_ = cost_;
    if (!lm_) m_.Save(graph_, &m_.best);
  }

  double GradMax() const {
    double gm = 0.0;
    for (double v : m_.g) gm = std::max(gm, std::abs(v));
    return gm;
  }

  /// Records a rejected iteration and raises the damping; true when it was one rejection too many.
  bool Reject(IterationInfo* info, const Stopwatch& it_sw) {
    info->accepted = false;
    info->cost = cost_;
    info->iteration_ms = it_sw.ElapsedMs();
    s_.trace.push_back(*info);
    return ++rejections_ > opt_.max_consecutive_rejections;
  }

  /// One outer iteration; true when the solve stops (*term, *msg say why).
  bool Step(Termination* term, std::string* msg) {
    Stopwatch it_sw;
    ++s_.iterations;
    IterationInfo info;
    info.iteration = s_.iterations;
    info.lambda = lambda_;

    Stopwatch sw;
    m_.SetDamping(lambda_, opt_.damping, opt_.min_diagonal);
    bool ok = m_.Factorize();
    ++s_.factorizations;
    s_.factorize_ms += sw.ElapsedMs();
    if (!ok) {
      ++s_.factorization_failures;
      // Not positive definite (gauge freedom, unobservable landmark): raise the damping.
      if (lambda_ == 0.0) {
        lambda_ = 1e-9 * std::max(max_diag_, 1e-12);
      } else {
        lambda_ *= nu_;
        nu_ *= 2.0;
      }
      if (!Reject(&info, it_sw)) return false;
      *term = Termination::kFailed;
      *msg = "H not positive definite even with damping " + std::to_string(lambda_);
      return true;
    }
    sw.Restart();
    ok = m_.SolveStep(&dx_);
    s_.solve_ms += sw.ElapsedMs();
    if (!ok) {
      *term = Termination::kFailed;
      *msg = "cholmod_solve failed or produced a non-finite step";
      return true;
    }
    double dx_norm = 0.0, pred = 0.0;
    for (int cc = 0; cc < m_.n; ++cc) {
      dx_norm += dx_[cc] * dx_[cc];
      const double d = opt_.damping == Damping::kIdentity ? 1.0 : std::max(m_.hdiag[cc], opt_.min_diagonal);
      pred += dx_[cc] * (lambda_ * d * dx_[cc] - m_.g[cc]);
    }
    dx_norm = std::sqrt(dx_norm);
    info.step_norm = dx_norm;
    const double x_norm = m_.StateNorm(graph_);
    const bool small_step = dx_norm <= opt_.step_tolerance * (x_norm + opt_.step_tolerance);
    m_.Save(graph_, &m_.backup);
    m_.Apply(graph_, dx_);
    sw.Restart();
    const double new_cost = m_.ActiveCost(graph_);
    s_.evaluate_ms += sw.ElapsedMs();
    if (small_step) {
      // Converged: keep the last (tiny) step only if it did not raise the cost.
      if (!(new_cost <= cost_)) m_.Restore(graph_, m_.backup);
      info.cost = std::min(cost_, new_cost);
      info.iteration_ms = it_sw.ElapsedMs();
      s_.trace.push_back(info);
      ++s_.successful_iterations;
      *term = Termination::kConverged;
      *msg = "step tolerance";
      return true;
    }
    const double rho = pred > 0.0 ? (cost_ - new_cost) / pred : -1.0;
    info.gain_ratio = rho;
    const bool accept = lm_ ? (rho > 0.0 && std::isfinite(new_cost)) : std::isfinite(new_cost);
    if (!accept) {
      m_.Restore(graph_, m_.backup);
      lambda_ *= nu_;
      nu_ *= 2.0;
      const bool too_many = Reject(&info, it_sw);
      last_iteration_ms_ = info.iteration_ms;
      if (!too_many) return false;
      // The cost cannot be decreased along any damped GN direction: a (numerical) minimum.
      *term = s_.successful_iterations > 0 ? Termination::kConverged : Termination::kFailed;
      *msg = "cost cannot be decreased further";
      return true;
    }
    Accept(rho, new_cost);
    info.cost = cost_;
    return Converged(&info, it_sw, term, msg);
  }

  void Accept(double rho, double new_cost) {
    rejections_ = 0;
    ++s_.successful_iterations;
    if (lm_) {
      const double t = 2.0 * rho - 1.0;
      lambda_ *= std::max(1.0 / 3.0, 1.0 - t * t * t);
      nu_ = 2.0;
    }
    old_cost_ = cost_;
    cost_ = new_cost;
    KeepBest();
  }

  void KeepBest() {
    if (!lm_ && cost_ < best_cost_) {
      best_cost_ = cost_;
      m_.Save(graph_, &m_.best);
    }
  }

  /// The convergence tests after an accepted step: cost change, then (after relinearising)
  /// gradient, then the chord test. True when converged (*term, *msg say which).
  bool Converged(IterationInfo* info, const Stopwatch& it_sw, Termination* term, std::string* msg) {
    const bool small_change = std::abs(old_cost_ - cost_) <= opt_.cost_tolerance * (old_cost_ + constant_cost_);
    if (small_change) {
      info->iteration_ms = it_sw.ElapsedMs();
      s_.trace.push_back(*info);
      *term = Termination::kConverged;
      *msg = "cost tolerance";
      return true;
    }
    Stopwatch sw;
    m_.Linearize(graph_);
    s_.linearize_ms += sw.ElapsedMs();
    info->iteration_ms = it_sw.ElapsedMs();
    s_.trace.push_back(*info);
    last_iteration_ms_ = info->iteration_ms;
    if (GradMax() <= opt_.gradient_tolerance) {
      *term = Termination::kConverged;
      *msg = "gradient tolerance";
      return true;
    }
    if (opt_.use_chord_test && ChordConverged()) {
      *term = Termination::kConverged;
      *msg = "predicted decrease below the cost tolerance (chord test)";
      return true;
    }
    return false;
  }

  /// Convergence test with the factor of the previous iteration (a chord step): near the
  /// optimum H changes little, so -g^T H_old^-1 g predicts the decrease the next Gauss-Newton
  /// step can bring (model F + 2 g^T dx + dx^T H dx, no 1/2). Below the cost tolerance there
  /// is no point in another factorisation; the chord step is kept if it lowers the cost.
  bool ChordConverged() {
    Stopwatch sw;
    const bool solved = m_.SolveStep(&dx_);
    s_.solve_ms += sw.ElapsedMs();
    double predicted = 0.0;
    for (int cc = 0; solved && cc < m_.n; ++cc) predicted -= m_.g[cc] * dx_[cc];
    if (!(solved && predicted >= 0.0 && predicted < opt_.cost_tolerance * (cost_ + constant_cost_))) return false;
    m_.Save(graph_, &m_.backup);
    m_.Apply(graph_, dx_);
    sw.Restart();
    const double chord_cost = m_.ActiveCost(graph_);
    s_.evaluate_ms += sw.ElapsedMs();
    if (!(chord_cost <= cost_)) m_.Restore(graph_, m_.backup);
    else cost_ = chord_cost;
    KeepBest();
    return true;
  }

  Summary Finish(Termination t, const std::string& msg) {
    s_.termination = t;
    s_.message = msg;
    if (opt_.method == Method::kGaussNewton && s_.factorization_failures > 0) {
      s_.message += "; H was singular, GN ran with damping " + std::to_string(lambda_);
    }
    graph_.Costs(&s_.chi2_final, &s_.cost_final);
    if (m_.use_block) {
      s_.factorization_used = "block LL' (3x3)";
    } else if (m_.L != nullptr) {
      s_.factorization_used = m_.L->is_super ? "supernodal LL'" : (m_.L->is_ll ? "simplicial LL'" : "simplicial LDL'");
    }
    s_.peak_memory_bytes = static_cast<double>(m_.c.memory_usage);
    s_.total_ms = total_.ElapsedMs();
    s_.total_cpu_ms = cpu_.ElapsedMs();
    return s_;
  }

  Stopwatch total_;
  const ThreadCpuStopwatch cpu_;
  Impl& m_;
  const SolverOptions& opt_;
  Graph& graph_;
  const bool lm_;
  Summary s_;
  double cost_ = 0.0, old_cost_ = 0.0, best_cost_ = 0.0, constant_cost_ = 0.0;
  double lambda_ = 0.0, nu_ = 2.0, max_diag_ = 0.0, last_iteration_ms_ = 0.0;
  int rejections_ = 0;
  std::vector<double> dx_;
};

Summary Solver::Solve(Graph& graph) { return SolveRun(*impl_, options_, graph).Run(); }

}  // namespace maploc::graph
