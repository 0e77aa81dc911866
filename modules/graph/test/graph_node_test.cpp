// The graph node in the lockstep runtime on a generated log (VO_DELTA + POSE_MCL).
#include <atomic>
#include <fstream>
#include <random>

#include <catch2/catch.hpp>

#include "graph_node.hpp"
#include "maploc/common/error.hpp"
#include "maploc/pose_mcl_t.hpp"
#include "maploc/pose_smoothed_t.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/runtime.hpp"
#include "maploc/vo_delta_t.hpp"

using namespace maploc;
using namespace maploc::runtime;

namespace {
template <class T>
void WriteMsg(LogWriter& w, const std::string& channel, const T& m) {
  std::vector<uint8_t> b(static_cast<size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  w.Write(m.utime, channel, b.data(), b.size());
}
}  // namespace

TEST_CASE("graph node smooths POSE_MCL at 2 Hz in lockstep", "[graph][node]") {
  graph::RegisterGraphNode();
  const std::string log = std::string(MAPLOC_BINARY_DIR) + "/tests/graph_node_in.lcm";
  std::vector<SE2> truth;
  std::vector<SE2> mcl;
  {
    LogWriter w(log);
    std::mt19937 rng(3);
    std::normal_distribution<double> n(0.0, 1.0);
    SE2 T(100, 200, 0.5), T_odom;
    for (int i = 0; i < 300; ++i) {  // 30 s at 10 Hz, 1 m/s with a gentle curve
      const int64_t utime = 1'500'000'000'000'000 + int64_t{i} * 100'000;
      const SE2 d = i == 0 ? SE2() : SE2(0.1, 0.0, 0.01);
      T = T * d;
      const SE2 dn = i == 0 ? SE2() : SE2(d.x + 0.002 * n(rng), d.y + 0.002 * n(rng), d.theta + 0.001 * n(rng));
      T_odom = T_odom * dn;
      vo_delta_t v{};
      v.utime = utime;
      v.prev_utime = utime - 100'000;
      v.status = vo_delta_t::STATUS_OK;
      v.dx = dn.x;
      v.dy = dn.y;
      v.dheading = dn.theta;
      v.cov_planar[0] = v.cov_planar[4] = 0.002 * 0.002;
      v.cov_planar[8] = 0.001 * 0.001;
      v.odom_x = T_odom.x;
      v.odom_y = T_odom.y;
      v.odom_heading = T_odom.theta;
      v.q_prev_cur[0] = 1;
      WriteMsg(w, "VO_DELTA", v);
      pose_mcl_t p{};
      p.utime = utime;
      p.state = pose_mcl_t::STATE_OK;
      p.mode_weight = 1.0f;
      p.x = T.x + 0.8 * n(rng);
      p.y = T.y + 0.8 * n(rng);
      p.heading_rad = T.theta + 0.02 * n(rng);
      p.cov[0] = p.cov[4] = 0.64;
      p.cov[8] = 0.0004;
      WriteMsg(w, "POSE_MCL", p);
      truth.push_back(T);
      mcl.push_back(SE2(p.x, p.y, p.heading_rad));
    }
  }
  Runtime rt(ConfigNode::FromString("modules:\n  graph: {type: graph, optimize_hz: 2}\n", "graph.yaml"), true);
  RunOptions opt;
  opt.mode = RunOptions::Mode::kLockstep;
  opt.replay_log = log;
  opt.record_path = std::string(MAPLOC_BINARY_DIR) + "/tests/graph_node_out.lcm";
  opt.progress = false;
  opt.quiet = true;
  std::atomic<bool> stop{false};
  REQUIRE(rt.Run(opt, stop) == 0);
  int published = 0, last_poses = 0;
  double se_smoothed = 0, se_mcl = 0;
  int n_eval = 0;
  LogEvent ev;
  for (LogReader r(opt.record_path); r.Next(&ev);) {
    if (ev.channel != "POSE_SMOOTHED") continue;
    pose_smoothed_t m;
    REQUIRE(m.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) > 0);
    ++published;
    REQUIRE(m.num_poses >= last_poses);
    last_poses = m.num_poses;
    const int i = static_cast<int>((m.utime - 1'500'000'000'000'000) / 100'000);
    REQUIRE(i >= 0);
    REQUIRE(i < 300);
    if (i >= 50) {
      se_smoothed += std::pow(m.x - truth[i].x, 2) + std::pow(m.y - truth[i].y, 2);
      se_mcl += std::pow(mcl[i].x - truth[i].x, 2) + std::pow(mcl[i].y - truth[i].y, 2);
      ++n_eval;
    }
  }
  // 30 s at 2 Hz: ~60 outputs. Keyframes at >= 0.2 m of 0.1 m (+-0.002 m noise) steps: two
  // steps reach 0.2 m half of the time, else three, so 2.5 frames per keyframe: ~120 poses.
  REQUIRE(published >= 55);
  REQUIRE(published <= 61);
  REQUIRE(last_poses >= 110);
  REQUIRE(last_poses <= 130);
  const double rms_s = std::sqrt(se_smoothed / n_eval), rms_m = std::sqrt(se_mcl / n_eval);
  INFO("smoothed RMS " << rms_s << " m, MCL RMS " << rms_m << " m");
  REQUIRE(rms_s < 0.5 * rms_m);
}

TEST_CASE("graph node rejects a bad parameter naming the key", "[graph][node]") {
  graph::RegisterGraphNode();
  REQUIRE_THROWS_WITH(Runtime(ConfigNode::FromString("modules:\n  graph: {type: graph, keyframe_distance_m: -1}\n",
                                                     "bad.yaml"),
                              true),
                      Catch::Contains("keyframe_distance_m"));
}

TEST_CASE("map feature CSV errors name file and line", "[graph][node]") {
  const std::string path = std::string(MAPLOC_BINARY_DIR) + "/tests/graph_features.csv";
  {
    std::ofstream f(path);
    f << "id,x,y,cov_xx,cov_xy,cov_yy,cov_known\n1,10,20,0.01,0,0.01,1\n2,11,21,0.01,0.02,0.01,0\n";
  }
  REQUIRE_THROWS_WITH(graph::ReadFeatureCsv(path), Catch::Contains("graph_features.csv:3: feature covariance"));
  {
    std::ofstream f(path);
    f << "1,10,20,0.01,0,0.01,1\n2,11,21\n";
  }
  REQUIRE_THROWS_WITH(graph::ReadFeatureCsv(path), Catch::Contains("graph_features.csv:2: expected 7 columns"));
  {
    std::ofstream f(path);
    f << "# surveyed trees\n1,10,20,0.01,0,0.01,1\n2,11,21,0.04,0.01,0.09,0\n";
  }
  const auto features = graph::ReadFeatureCsv(path);
  REQUIRE(features.size() == 2);
  REQUIRE(features[0].cov_known);
  REQUIRE_FALSE(features[1].cov_known);
  REQUIRE(features[1].cov(0, 1) == 0.01);
}
