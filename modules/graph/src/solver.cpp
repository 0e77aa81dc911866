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
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (!(step_tolerance >= 0.0)) return fail("step_tolerance must be >= 0");
  if (!(cost_tolerance >= 0.0)) return fail("cost_tolerance must be >= 0");
  if (!(gradient_tolerance >= 0.0)) return fail("gradient_tolerance must be >= 0");
  if (!(initial_lambda_tau > 0.0)) return fail("initial_lambda_tau must be > 0");
  if (!(min_diagonal > 0.0)) return fail("min_diagonal must be > 0");
  if (max_consecutive_rejections < 1) return fail("max_consecutive_rejections must be >= 1");
  if (!std::isfinite(max_solve_ms)) return fail("max_solve_ms must be finite");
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

Summary Solver::Solve(Graph& graph) {
  Stopwatch total;
  const ThreadCpuStopwatch cpu;
  Impl& m = *impl_;
  const SolverOptions& opt = options_;
  Summary s;
  s.method_requested = s.method_used = opt.method;
  s.factorization_requested = opt.factorization;
  s.num_poses = graph.num_poses();
  s.num_points = graph.num_points();
  s.num_edges = static_cast<int>(graph.edges().size());
  for (const auto& v : graph.variables()) s.num_fixed += v.fixed ? 1 : 0;

  m.EnsurePattern(graph, opt, &s);
  s.gauge_fixed_id = m.gauge_var >= 0 ? graph.variables()[m.gauge_var].id : -1;
  s.num_unknowns = m.n;
  s.nnz_h = m.n > 0 ? static_cast<int*>(m.H->p)[m.n] : 0;
  s.nnz_l = static_cast<int64_t>(m.c.lnz);
  s.factor_flops = m.c.fl;
  if (m.L != nullptr) {
    s.ordering_used = m.block_amd ? std::string("block AMD (CHOLMOD ") + OrderingName(m.L->ordering) + ")"
                                  : OrderingName(m.L->ordering);
  }
  bool costs_known = false;
  if (opt.linear_init && m.n > 0 && m.CanInitializeLinearly(graph)) {
    Stopwatch isw;
    graph.Costs(&s.chi2_initial, &s.cost_initial);  // of the given values
    costs_known = true;
    m.Save(graph, &m.backup);
    double chi2_lin = 0.0, cost_lin = 0.0;
    if (m.InitializeLinearly(graph)) graph.Costs(&chi2_lin, &cost_lin);
    s.linear_init = std::isfinite(cost_lin) && cost_lin > 0.0 && cost_lin < s.cost_initial;
    if (!s.linear_init) m.Restore(graph, m.backup);
    s.init_ms = isw.ElapsedMs();
  }
  Stopwatch sw;
  double cost = m.n > 0 ? m.Linearize(graph) : graph.RobustCost();
  s.linearize_ms += sw.ElapsedMs();
  if (!costs_known) graph.Costs(&s.chi2_initial, &s.cost_initial);
  // Tolerances stay relative to the whole cost, of which the skipped edges are a constant part
  // (none after a linear initialisation: every edge is active then).
  const double constant_cost = s.linear_init ? 0.0 : std::max(0.0, s.cost_initial - cost);
  double lambda = 0.0;
  auto finish = [&](Termination t, const std::string& msg) {
    s.termination = t;
    s.message = msg;
    if (opt.method == Method::kGaussNewton && s.factorization_failures > 0) {
      s.message += "; H was singular, GN ran with damping " + std::to_string(lambda);
    }
    graph.Costs(&s.chi2_final, &s.cost_final);
    if (m.L != nullptr) {
      s.factorization_used = m.L->is_super ? "supernodal LL'" : (m.L->is_ll ? "simplicial LL'" : "simplicial LDL'");
    }
    s.peak_memory_bytes = static_cast<double>(m.c.memory_usage);
    s.total_ms = total.ElapsedMs();
    s.total_cpu_ms = cpu.ElapsedMs();
    return s;
  };
  if (m.n == 0) return finish(Termination::kNoVariables, "no free variables");

  const bool lm = opt.method == Method::kLevenbergMarquardt;
  double max_diag = 0.0;
  for (double d : m.hdiag) max_diag = std::max(max_diag, d);
  lambda = lm ? (opt.damping == Damping::kIdentity ? opt.initial_lambda_tau * std::max(max_diag, 1e-12)
                                                          : opt.initial_lambda_tau)
                     : 0.0;
  double nu = 2.0;
  int rejections = 0;
  double best_cost = cost;
  if (!lm) m.Save(graph, &m.best);
  std::vector<double> dx;
  double last_iteration_ms = 0.0;
  Termination term = Termination::kMaxIterations;
  std::string msg = "max_iterations reached";

  auto grad_max = [&]() {
    double gm = 0.0;
    for (double v : m.g) gm = std::max(gm, std::abs(v));
    return gm;
  };
  if (grad_max() <= opt.gradient_tolerance) return finish(Termination::kConverged, "gradient tolerance at the start");

  while (s.iterations < opt.max_iterations) {
    if (opt.max_solve_ms > 0.0 && total.ElapsedMs() + last_iteration_ms > opt.max_solve_ms) {
      term = Termination::kTimeBudget;
      msg = "time budget reached before iteration " + std::to_string(s.iterations + 1);
      break;
    }
    Stopwatch it_sw;
    ++s.iterations;
    IterationInfo info;
    info.iteration = s.iterations;
    info.lambda = lambda;

    sw.Restart();
    m.SetDamping(lambda, opt.damping, opt.min_diagonal);
    bool ok = m.Factorize();
    ++s.factorizations;
    s.factorize_ms += sw.ElapsedMs();
    if (!ok) {
      ++s.factorization_failures;
      // Not positive definite (gauge freedom, unobservable landmark): raise the damping.
      if (lambda == 0.0) {
        lambda = 1e-9 * std::max(max_diag, 1e-12);
      } else {
        lambda *= nu;
        nu *= 2.0;
      }
      info.accepted = false;
      info.cost = cost;
      info.iteration_ms = it_sw.ElapsedMs();
      s.trace.push_back(info);
      if (++rejections > opt.max_consecutive_rejections) {
        term = Termination::kFailed;
        msg = "H not positive definite even with damping " + std::to_string(lambda);
        break;
      }
      continue;
    }
    sw.Restart();
    ok = m.SolveStep(&dx);
    s.solve_ms += sw.ElapsedMs();
    if (!ok) {
      term = Termination::kFailed;
      msg = "cholmod_solve failed or produced a non-finite step";
      break;
    }
    double dx_norm = 0.0, pred = 0.0;
    for (int cc = 0; cc < m.n; ++cc) {
      dx_norm += dx[cc] * dx[cc];
      const double d = opt.damping == Damping::kIdentity ? 1.0 : std::max(m.hdiag[cc], opt.min_diagonal);
      pred += dx[cc] * (lambda * d * dx[cc] - m.g[cc]);
    }
    dx_norm = std::sqrt(dx_norm);
    info.step_norm = dx_norm;
    const double x_norm = m.StateNorm(graph);
    const bool small_step = dx_norm <= opt.step_tolerance * (x_norm + opt.step_tolerance);
    m.Save(graph, &m.backup);
    m.Apply(graph, dx);
    sw.Restart();
    const double new_cost = m.ActiveCost(graph);
    s.evaluate_ms += sw.ElapsedMs();
    if (small_step) {
      // Converged: keep the last (tiny) step only if it did not raise the cost.
      if (!(new_cost <= cost)) m.Restore(graph, m.backup);
      info.cost = std::min(cost, new_cost);
      info.iteration_ms = it_sw.ElapsedMs();
      s.trace.push_back(info);
      ++s.successful_iterations;
      term = Termination::kConverged;
      msg = "step tolerance";
      break;
    }
    const double rho = pred > 0.0 ? (cost - new_cost) / pred : -1.0;
    info.gain_ratio = rho;
    const bool accept = lm ? (rho > 0.0 && std::isfinite(new_cost)) : std::isfinite(new_cost);
    if (!accept) {
      m.Restore(graph, m.backup);
      lambda *= nu;
      nu *= 2.0;
      info.accepted = false;
      info.cost = cost;
      info.iteration_ms = it_sw.ElapsedMs();
      s.trace.push_back(info);
      last_iteration_ms = info.iteration_ms;
      if (++rejections > opt.max_consecutive_rejections) {
        // The cost cannot be decreased along any damped GN direction: a (numerical) minimum.
        term = s.successful_iterations > 0 ? Termination::kConverged : Termination::kFailed;
        msg = "cost cannot be decreased further";
        break;
      }
      continue;
    }
    rejections = 0;
    ++s.successful_iterations;
    if (lm) {
      const double t = 2.0 * rho - 1.0;
      lambda *= std::max(1.0 / 3.0, 1.0 - t * t * t);
      nu = 2.0;
    }
    const double old_cost = cost;
    cost = new_cost;
    if (!lm && cost < best_cost) {
      best_cost = cost;
      m.Save(graph, &m.best);
    }
    info.cost = cost;
    const bool small_change = std::abs(old_cost - cost) <= opt.cost_tolerance * (old_cost + constant_cost);
    if (small_change) {
      info.iteration_ms = it_sw.ElapsedMs();
      s.trace.push_back(info);
      term = Termination::kConverged;
      msg = "cost tolerance";
      break;
    }
    sw.Restart();
    m.Linearize(graph);
    s.linearize_ms += sw.ElapsedMs();
    info.iteration_ms = it_sw.ElapsedMs();
    s.trace.push_back(info);
    last_iteration_ms = info.iteration_ms;
    if (grad_max() <= opt.gradient_tolerance) {
      term = Termination::kConverged;
      msg = "gradient tolerance";
      break;
    }
    // Convergence test with the factor of the previous iteration (a chord step): near the
    // optimum H changes little, so -g^T H_old^-1 g predicts the decrease the next Gauss-Newton
    // step can bring (model F + 2 g^T dx + dx^T H dx, no 1/2). Below the cost tolerance there
    // is no point in another factorisation; the chord step is kept if it lowers the cost.
    if (opt.use_chord_test) {
      sw.Restart();
      const bool solved = m.SolveStep(&dx);
      s.solve_ms += sw.ElapsedMs();
      double predicted = 0.0;
      for (int cc = 0; solved && cc < m.n; ++cc) predicted -= m.g[cc] * dx[cc];
      if (solved && predicted >= 0.0 && predicted < opt.cost_tolerance * (cost + constant_cost)) {
        m.Save(graph, &m.backup);
        m.Apply(graph, dx);
        sw.Restart();
        const double chord_cost = m.ActiveCost(graph);
        s.evaluate_ms += sw.ElapsedMs();
        if (!(chord_cost <= cost)) m.Restore(graph, m.backup);
        else cost = chord_cost;
        if (!lm && cost < best_cost) {
          best_cost = cost;
          m.Save(graph, &m.best);
        }
        term = Termination::kConverged;
        msg = "predicted decrease below the cost tolerance (chord test)";
        break;
      }
    }
  }
  if (!lm && m.ActiveCost(graph) > best_cost) {
    m.Restore(graph, m.best);  // GN is not monotone: hand back the best iterate
    msg += " (best iterate restored)";
  }
  return finish(term, msg);
}

}  // namespace maploc::graph
