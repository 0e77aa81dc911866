// The landmarks node in lockstep on a simulated log (VO_DELTA + LANDMARK_OBS): it must publish
// exactly what the core (OdometryBuffer + Tracker) computes on the same samples, whatever the
// message order, and count bad messages instead of failing.
#include <cmath>
#include <limits>
#include <map>

#include <catch2/catch.hpp>

#include "landmarks_node.hpp"
#include "obs_convert.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/runtime.hpp"
#include "test_util.hpp"
#include "maploc/common/build_paths.hpp"

using namespace maploc;
using namespace maploc::landmarks;

namespace {

template <class T>
void WriteMsg(runtime::LogWriter* w, const std::string& channel, const T& m) {
  std::vector<uint8_t> b(static_cast<size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  w->Write(m.utime, channel, b.data(), b.size());
}

vo_delta_t ToVo(const SimScan& s, int64_t prev_utime, int seq) {
  vo_delta_t v{};
  v.utime = s.obs.utime;
  v.prev_utime = prev_utime;
  v.seq = seq;
  v.status = vo_delta_t::STATUS_OK;
  v.kind = vo_delta_t::KIND_STEREO;
  v.simulated = true;
  v.q_prev_cur[0] = 1.0;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) v.cov_planar[3 * r + c] = s.motion.cov_rel(r, c);
  }
  v.odom_x = s.motion.T_odom_body.x;
  v.odom_y = s.motion.T_odom_body.y;
  v.odom_heading = s.motion.T_odom_body.theta;
  return v;
}

landmark_obs_t ToObs(const ObservationSet& o, int seq) {
  landmark_obs_t m{};
  m.utime = o.utime;
  m.seq = seq;
  m.simulated = true;
  m.num = static_cast<int32_t>(o.detections.size());
  for (const Detection& d : o.detections) {
    m.x.push_back(static_cast<float>(d.x_body_m));
    m.y.push_back(static_cast<float>(d.y_body_m));
    m.cov.push_back({static_cast<float>(d.cov_body(0, 0)), static_cast<float>(d.cov_body(0, 1)),
                     static_cast<float>(d.cov_body(1, 1))});
    m.class_id.push_back(static_cast<int8_t>(d.class_id));
    m.width.push_back(static_cast<float>(d.width_m));
    m.height.push_back(static_cast<float>(d.height_m));
  }
  return m;
}

/// What the node sees after the float round trip through landmark_obs_t.
ObservationSet FromObs(const landmark_obs_t& m) {
  ObservationSet o;
  o.utime = m.utime;
  for (int i = 0; i < m.num; ++i) o.detections.push_back(DetectionFromObs(m, i));
  return o;
}

}  // namespace

TEST_CASE("landmarks node publishes the core's tracks from a replayed log", "[landmarks][node]") {
  RegisterLandmarksModule();
  SimParams sp;
  sp.seed = 9;
  sp.odo_sigma_xy_m = 0.02;
  sp.odo_sigma_heading_rad = 0.002;
  Simulator sim(sp);
  const std::string in = std::string(MAPLOC_BINARY_DIR) + "/tests/landmarks_node_in.lcm";
  const std::string out = std::string(MAPLOC_BINARY_DIR) + "/tests/landmarks_node_out.lcm";
  const int scans = 250;
  std::vector<landmark_obs_t> obs_msgs;
  std::vector<OdometryIncrement> vo_samples;
  {
    runtime::LogWriter w(in);
    int64_t prev = 0;
    for (int s = 0; s < scans; ++s) {
      const SimScan& scan = sim.Next();
      const vo_delta_t vo = ToVo(scan, s == 0 ? scan.obs.utime - 100000 : prev, s);
      prev = vo.utime;
      landmark_obs_t obs = ToObs(scan.obs, s);
      if (s == 50) obs.x[0] = std::numeric_limits<float>::quiet_NaN();  // garbage detection
      // Odd scans: the observation arrives before its VO (the node must wait for it).
      if (s % 2) WriteMsg(&w, "LANDMARK_OBS", obs);
      WriteMsg(&w, "VO_DELTA", vo);
      if (s % 2 == 0) WriteMsg(&w, "LANDMARK_OBS", obs);
      if (s == 80) {  // a VO message with a NaN pose between two frames: rejected
        vo_delta_t bad = vo;
        bad.utime += 50000;
        bad.odom_x = std::numeric_limits<double>::quiet_NaN();
        WriteMsg(&w, "VO_DELTA", bad);
      }
      obs_msgs.push_back(obs);
      OdometryIncrement v;
      v.utime = vo.utime;
      v.prev_utime = vo.prev_utime;
      v.T_odom_body = SE2(vo.odom_x, vo.odom_y, vo.odom_heading);
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) v.cov(r, c) = vo.cov_planar[3 * r + c];
      }
      vo_samples.push_back(v);
    }
  }
  runtime::Runtime rt(runtime::ConfigNode::FromString(
                          "modules:\n  landmarks:\n    tracker: {detection_prob: 0.9, clutter_density: 0.002, "
                          "max_range_m: 30}\n",
                          "landmarks_test.yaml"),
                      true);
  runtime::RunOptions opt;
  opt.mode = runtime::RunOptions::Mode::kLockstep;
  opt.replay_log = in;
  opt.record_path = out;
  opt.progress = false;
  opt.quiet = true;
  std::atomic<bool> stop{false};
  REQUIRE(rt.Run(opt, stop) == 0);

  // The same samples through the core.
  TrackerParams tp;
  tp.detection_prob = 0.9;
  tp.clutter_density = 0.002;
  tp.max_range_m = 30;
  Tracker core(tp);
  OdometryBuffer odo{OdometryParams{}};
  std::vector<std::map<int32_t, Eigen::Vector2d>> expected;
  for (int s = 0; s < scans; ++s) {
    odo.Add(vo_samples[s]);
    MotionInput m;
    REQUIRE(odo.MotionAt(obs_msgs[s].utime, &m));
    core.Step(FromObs(obs_msgs[s]), m);
    std::map<int32_t, Eigen::Vector2d> conf;
    for (const Track& t : core.tracks()) {
      if (t.confirmed) conf[t.id] = t.p_odom;
    }
    expected.push_back(conf);
  }
  REQUIRE(core.counters().invalid_detections == 1);

  int n = 0;
  runtime::LogEvent ev;
  for (runtime::LogReader r(out); r.Next(&ev);) {
    if (ev.channel != "LANDMARK_TRACKS") continue;
    landmark_tracks_t m;
    REQUIRE(m.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) > 0);
    REQUIRE(n < scans);
    CHECK(m.seq == n);
    REQUIRE(m.utime == obs_msgs[n].utime);
    REQUIRE(m.num == static_cast<int>(expected[n].size()));
    for (int i = 0; i < m.num; ++i) {
      REQUIRE(expected[n].count(m.track_id[i]) == 1);
      REQUIRE(m.x[i] == expected[n][m.track_id[i]].x());
      REQUIRE(m.y[i] == expected[n][m.track_id[i]].y());
      REQUIRE(m.cov[i][0] > 0.0f);
      REQUIRE(m.existence[i] > 0.0f);
      REQUIRE(m.existence[i] <= 1.0f);
      REQUIRE(std::isnan(m.x_body[i]) == std::isnan(m.y_body[i]));
    }
    ++n;
  }
  REQUIRE(n == scans);
  REQUIRE(expected.back().size() >= 10);
}

TEST_CASE("landmarks node rejects bad configuration naming the key", "[landmarks][node]") {
  RegisterLandmarksModule();
  auto make = [](const std::string& yaml) { runtime::Runtime rt(runtime::ConfigNode::FromString(yaml, "bad.yaml"), true); };
  REQUIRE_THROWS_WITH(make("modules:\n  landmarks:\n    tracker: {confirm_m: 9}\n"),
                      Catch::Contains("tracker.confirm_m"));
  REQUIRE_THROWS_WITH(make("modules:\n  landmarks:\n    tracker: {association: nearest}\n"),
                      Catch::Contains("association"));
  REQUIRE_THROWS_WITH(make("modules:\n  landmarks:\n    tracker: {gate_chi: 9}\n"), Catch::Contains("gate_chi2"));
}

TEST_CASE("landmarks section reaches every struct, range errors name file:line", "[landmarks][node][params]") {
  const NodeParams p = ReadNodeParams(runtime::ConfigNode::FromString(
      "obs_queue: 4\ntracker: {association: greedy, half_fov_rad: 1.5, max_tracks: 64}\nodometry: {capacity: 32}\n",
      "lm.yaml"));
  CHECK(p.obs_queue == 4);
  CHECK(p.tracker.association == Association::kGreedy);
  CHECK(p.tracker.half_fov_rad == 1.5);
  CHECK(p.tracker.max_tracks == 64);
  CHECK(p.odometry.capacity == 32);
  REQUIRE_THROWS_WITH(ReadNodeParams(runtime::ConfigNode::FromString("odometry:\n  capacity: 1\n", "bad.yaml")),
                      Catch::Contains("bad.yaml:2") && Catch::Contains("capacity"));
}
