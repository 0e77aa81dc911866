// `maploc eval-run` on a synthetic run log whose errors are known by construction.
#include <cmath>
#include <fstream>
#include <iterator>
#include <random>
#include <vector>

#include <catch2/catch.hpp>

#include "eval_run.hpp"
#include "maploc/common/error.hpp"
#include "maploc/ground_truth_t.hpp"
#include "maploc/pose_mcl_t.hpp"
#include "maploc/pose_smoothed_t.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/common/build_paths.hpp"

using namespace maploc;

namespace {
template <class T>
void WriteMsg(runtime::LogWriter& w, const std::string& channel, const T& m) {
  std::vector<uint8_t> b(static_cast<size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  w.Write(m.utime, channel, b.data(), b.size());
}

// `maploc eval-run --log LOG --budget-ms 60`, which must succeed.
graph::EvalRunSummary EvalRun(const std::string& log) {
  graph::EvalRunArgs a;
  a.log = log;
  a.budget_ms = 60;
  graph::EvalRunSummary s;
  REQUIRE(graph::RunEvalRun(a, &s) == 0);
  return s;
}
}  // namespace

TEST_CASE("eval-run pairs filter and smoothed poses with ground truth by utime", "[graph][eval_run]") {
  const std::string log = std::string(MAPLOC_BINARY_DIR) + "/tests/eval_run_in.lcm";
  {
    runtime::LogWriter w(log);
    for (int i = 0; i < 100; ++i) {
      const int64_t utime = 1'000'000 + int64_t{i} * 100'000;
      ground_truth_t g{};
      g.utime = utime;
      g.x = i;
      g.y = 0;
      g.has_map_pose = true;
      WriteMsg(w, "GROUND_TRUTH", g);
      pose_mcl_t p{};
      p.utime = utime;
      p.state = i < 10 ? pose_mcl_t::STATE_INITIALIZING : pose_mcl_t::STATE_OK;
      // Before OK: 100 m off (must be ignored); then 3 m off on even frames, 1 m on odd ones.
      p.x = g.x;
      p.y = i < 10 ? 100.0 : (i % 2 == 0 ? 3.0 : 1.0);
      WriteMsg(w, "POSE_MCL", p);
      if (i >= 10 && i % 5 == 0) {  // the graph at 2 Hz: every 5th frame (all even), 3-4-5 triangle: 0.5 m
        pose_smoothed_t s{};
        s.utime = utime;
        s.x = g.x + 0.3;
        s.y = 0.4;
        s.num_poses = i;
        s.num_landmarks = 7;
        s.solve_ms = i == 95 ? 80.0f : 10.0f;
        s.termination = i == 95 ? pose_smoothed_t::TERMINATION_TIME_BUDGET : pose_smoothed_t::TERMINATION_CONVERGED;
        WriteMsg(w, "POSE_SMOOTHED", s);
      }
    }
  }
  const graph::EvalRunSummary s = EvalRun(log);
  // Graph outputs at i = 10, 20, ..., 90 (9) plus 15, 25, ..., 95 (9): 18 pairs.
  CHECK(s.paired == 18);
  CHECK(s.smoothed_mean_m == Approx(0.5).epsilon(1e-6));
  // Paired filter error: 3 m on even i, 1 m on odd i; half of the 18 utimes are odd.
  CHECK(s.filter_mean_m == Approx(2.0).epsilon(1e-6));
  // All filter outputs after the first OK: 90 frames, half 3 m, half 1 m.
  CHECK(s.filter_all_mean_m == Approx(2.0).epsilon(1e-6));
  CHECK(s.graph_budget_hits == 1);
  CHECK(s.graph_budget_ms == 60.0);
  CHECK(s.poses == 95);
  CHECK(s.landmarks == 7);
  // The filter error alternates 3 m / 1 m: around its mean the autocorrelation at one lag is -1,
  // below 1/e at the first lag, so the correlation time is one output interval.
  CHECK(s.filter_error_corr_s == Approx(0.1).epsilon(1e-9));
}

TEST_CASE("Error correlation time of an AR(1) sequence is its time constant", "[graph][eval_run]") {
  // rho = exp(-dt / tau) per sample: the autocorrelation exp(-lag dt / tau) reaches 1/e at tau.
  const double dt = 0.1, tau = 1.0, rho = std::exp(-dt / tau);
  std::mt19937 rng(2);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::vector<std::array<double, 2>> e(20000);
  double x = 0, y = 0;
  for (auto& v : e) {
    x = rho * x + std::sqrt(1 - rho * rho) * n01(rng);
    y = rho * y + std::sqrt(1 - rho * rho) * n01(rng);
    v = {x + 5.0, y};  // a constant bias does not change it
  }
  // The first lag below 1/e is tau / dt = 10 samples, or one more from the estimate's noise
  // (std of the autocorrelation estimate ~ sqrt((1 + rho^2) / (1 - rho^2) / N) = 0.023,
  // the slope of exp(-t / tau) at tau is 0.037 per sample).
  const double t = graph::ErrorCorrelationTime(e, dt);
  CHECK(t >= tau - 2 * dt);
  CHECK(t <= tau + 2 * dt);
  CHECK(std::isnan(graph::ErrorCorrelationTime({{1.0, 0.0}}, dt)));
}

TEST_CASE("eval-run names a missing log", "[graph][eval_run]") {
  graph::EvalRunArgs a;
  a.log = "/nonexistent/run.lcm";
  CHECK_THROWS_WITH(graph::RunEvalRun(a), Catch::Contains("/nonexistent/run.lcm"));
}

TEST_CASE("eval-run scores a damaged run log on the events it still holds", "[graph][eval_run]") {
  const std::string log = std::string(MAPLOC_BINARY_DIR) + "/tests/eval_run_damaged.lcm";
  auto utime_of = [](int i) { return 1'000'000 + int64_t{i} * 100'000; };
  {
    runtime::LogWriter w(log);
    for (int i = 0; i < 100; ++i) {
      ground_truth_t g{};
      g.utime = utime_of(i);
      g.x = i;
      g.has_map_pose = true;
      WriteMsg(w, "GROUND_TRUTH", g);
      pose_mcl_t p{};
      p.utime = g.utime;
      p.state = pose_mcl_t::STATE_OK;
      p.x = g.x;
      p.y = i % 2 == 0 ? 3.0 : 1.0;  // 3 m off on even frames, 1 m on odd ones
      if (i == 20) {
        const uint8_t garbage[16] = {0xde, 0xad, 0xbe, 0xef};
        w.Write(p.utime, "POSE_MCL", garbage, sizeof(garbage));  // does not decode
      } else {
        WriteMsg(w, "POSE_MCL", p);
      }
      if (i >= 10 && i % 10 == 0) {  // the graph every 10th frame, 0.5 m off
        pose_smoothed_t s{};
        s.utime = g.utime;
        s.x = g.x + 0.3;
        s.y = 0.4;
        s.num_poses = i;
        WriteMsg(w, "POSE_SMOOTHED", s);
      }
    }
  }
  // Break the sync word of GROUND_TRUTH at i = 50 (a damaged stretch up to the next event) and
  // cut the file inside the last event (POSE_MCL at i = 99).
  int64_t gt50 = -1;
  {
    runtime::LogReader r(log);
    runtime::LogEvent ev;
    while (r.Next(&ev))
      if (ev.channel == "GROUND_TRUTH" && ev.timestamp_us == utime_of(50)) gt50 = ev.file_offset;
  }
  REQUIRE(gt50 > 0);
  std::vector<char> bytes;
  {
    std::ifstream in(log, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  bytes[static_cast<size_t>(gt50)] = 0;
  bytes.resize(bytes.size() - 5);
  {
    std::ofstream out(log, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  const graph::EvalRunSummary s = EvalRun(log);
  // Graph outputs at 10, 20, ..., 90; 20 lost its filter pose, 50 its ground truth: 7 pairs,
  // all on even frames (3 m), the smoothed ones 0.5 m off.
  CHECK(s.paired == 7);
  CHECK(s.filter_mean_m == Approx(3.0).epsilon(1e-9));
  CHECK(s.smoothed_mean_m == Approx(0.5).epsilon(1e-9));
  // Filter outputs matched to ground truth: 100 minus 20 (undecodable), 50 (no truth), 99 (cut):
  // 48 even frames at 3 m, 49 odd ones at 1 m. The damage after the first problem still counts.
  CHECK(s.filter_all_mean_m == Approx((48 * 3.0 + 49 * 1.0) / 97).epsilon(1e-9));
}
