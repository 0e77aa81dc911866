// The graph node in the lockstep runtime on a generated log (VO_DELTA + POSE_MCL).
#include <atomic>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>

#include <unistd.h>

#include <catch2/catch.hpp>

#include "graph_node.hpp"
#include "maploc/map/features.hpp"
#include "maploc/common/error.hpp"
#include "maploc/landmark_tracks_t.hpp"
#include "maploc/map_update_t.hpp"
#include "maploc/pose_mcl_t.hpp"
#include "maploc/pose_smoothed_t.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/params.hpp"
#include "maploc/runtime/runtime.hpp"
#include "maploc/vo_delta_t.hpp"
#include "maploc/common/build_paths.hpp"

using namespace maploc;
using namespace maploc::runtime;

namespace {
template <class T>
void WriteMsg(LogWriter& w, const std::string& channel, const T& m) {
  std::vector<uint8_t> b(static_cast<size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  w.Write(m.utime, channel, b.data(), b.size());
}

// A VO_DELTA at 10 Hz: increment dn, integrated odometry T_odom, white covariance.
vo_delta_t VoDeltaMsg(int64_t utime, const SE2& dn, const SE2& T_odom, double sigma_xy_m, double sigma_h_rad) {
  vo_delta_t v{};
  v.utime = utime;
  v.prev_utime = utime - 100'000;
  v.status = vo_delta_t::STATUS_OK;
  v.dx = dn.x;
  v.dy = dn.y;
  v.dheading = dn.theta;
  v.cov_planar[0] = v.cov_planar[4] = sigma_xy_m * sigma_xy_m;
  v.cov_planar[8] = sigma_h_rad * sigma_h_rad;
  v.odom_x = T_odom.x;
  v.odom_y = T_odom.y;
  v.odom_heading = T_odom.theta;
  v.q_prev_cur[0] = 1;
  return v;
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
      WriteMsg(w, "VO_DELTA", VoDeltaMsg(utime, dn, T_odom, 0.002, 0.001));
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
  REQUIRE_THROWS_WITH(Runtime(ConfigNode::FromString("modules:\n  graph: {type: graph, builder: {keyframe_distance_m: -1}}\n",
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
  REQUIRE(features[1].cov_m2(0, 1) == 0.01);
}

namespace {

struct FeatureRun {
  double mean_error_m = 0;   // smoothed position error after the start-up
  int outputs = 0;
  int fixed_on_features = 0; // MAP_UPDATE landmarks with a feature id, at the feature position
  int landmarks = 0;
  map_update_t last_update;
};

// 60 s at 10 Hz and 1 m/s on a straight road with surveyed poles every 10 m, 5 m left and right;
// the filter is off by a constant (0.6, -0.5) m (a correlated error the priors cannot average
// away); the tracker reports every pole within 15 m at 0.1 m noise in the odometry frame.
// Its files carry the process id: ctest runs the test cases that call it as parallel processes.
FeatureRun RunWithFeatures(bool with_features, const std::string& extra_keys = "") {
  const std::string dir = std::string(MAPLOC_BINARY_DIR) + "/tests/graph_node_" + std::to_string(getpid()) + "_";
  const std::string log = dir + "features_in.lcm";
  const std::string csv = dir + "features.csv";
  const SE2 T0(300, -40, 0.3);
  std::vector<Eigen::Vector2d> poles;
  for (int k = 0; k < 7; ++k) {
    for (double side : {5.0, -5.0}) poles.push_back(T0 * Eigen::Vector2d(5.0 + 10.0 * k + (side > 0 ? 0 : 5), side));
  }
  {
    std::ofstream f(csv);
    f.precision(12);
    f << "id,x,y,cov_xx,cov_xy,cov_yy,cov_known\n";
    for (size_t j = 0; j < poles.size(); ++j) f << 500 + j << "," << poles[j].x() << "," << poles[j].y() << ",0.0025,0,0.0025,1\n";
  }
  std::vector<SE2> truth;
  {
    LogWriter w(log);
    std::mt19937 rng(8);
    std::normal_distribution<double> n(0.0, 1.0);
    SE2 T = T0, T_odom;
    for (int i = 0; i < 600; ++i) {
      const int64_t utime = 1'500'000'000'000'000 + int64_t{i} * 100'000;
      const SE2 d = i == 0 ? SE2() : SE2(0.1, 0.0, 0.0);
      T = T * d;
      const SE2 dn = i == 0 ? SE2() : SE2(d.x + 0.002 * n(rng), d.y + 0.002 * n(rng), d.theta + 0.0005 * n(rng));
      T_odom = T_odom * dn;
      WriteMsg(w, "VO_DELTA", VoDeltaMsg(utime, dn, T_odom, 0.002, 0.0005));
      pose_mcl_t p{};
      p.utime = utime;
      p.state = pose_mcl_t::STATE_OK;
      p.mode_weight = 1.0f;
      p.x = T.x + 0.6 + 0.05 * n(rng);
      p.y = T.y - 0.5 + 0.05 * n(rng);
      p.heading_rad = T.theta + 0.005 * n(rng);
      p.cov[0] = p.cov[4] = 1.0;  // what a filter with a lane-level error would claim
      p.cov[8] = 0.01;
      WriteMsg(w, "POSE_MCL", p);
      landmark_tracks_t t{};
      t.utime = utime;
      t.odom_x = T_odom.x;
      t.odom_y = T_odom.y;
      t.odom_heading = T_odom.theta;
      for (size_t j = 0; j < poles.size(); ++j) {
        const Eigen::Vector2d p_body = T.Inverse() * poles[j];
        if (p_body.norm() > 15.0) continue;
        const Eigen::Vector2d meas = p_body + Eigen::Vector2d(0.1 * n(rng), 0.1 * n(rng));
        const Eigen::Vector2d p_odom = T_odom * meas;
        t.track_id.push_back(static_cast<int32_t>(j));
        t.x.push_back(p_odom.x());
        t.y.push_back(p_odom.y());
        t.cov.push_back({0.01f, 0.0f, 0.01f});
        t.x_body.push_back(static_cast<float>(meas.x()));
        t.y_body.push_back(static_cast<float>(meas.y()));
        t.existence.push_back(1.0f);
        t.class_id.push_back(0);
        t.width.push_back(0.2f);
        t.hits.push_back(i);
      }
      t.num = static_cast<int32_t>(t.track_id.size());
      WriteMsg(w, "LANDMARK_TRACKS", t);
      truth.push_back(T);
    }
  }
  const std::string cfg = std::string("modules:\n  graph: {type: graph, optimize_hz: 2") +
                          (with_features ? ", features_csv: " + csv : std::string()) + extra_keys + "}\n";
  Runtime rt(ConfigNode::FromString(cfg, "graph.yaml"), true);
  RunOptions opt;
  opt.mode = RunOptions::Mode::kLockstep;
  opt.replay_log = log;
  opt.record_path = dir + "features_out.lcm";
  opt.progress = false;
  opt.quiet = true;
  std::atomic<bool> stop{false};
  REQUIRE(rt.Run(opt, stop) == 0);
  FeatureRun out;
  double sum = 0;
  int n_eval = 0;
  map_update_t last_update;
  LogEvent ev;
  for (LogReader r(opt.record_path); r.Next(&ev);) {
    if (ev.channel == "MAP_UPDATE") REQUIRE(last_update.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) > 0);
    if (ev.channel != "POSE_SMOOTHED") continue;
    pose_smoothed_t m;
    REQUIRE(m.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) > 0);
    ++out.outputs;
    const int i = static_cast<int>((m.utime - 1'500'000'000'000'000) / 100'000);
    if (i >= 200) {  // after 20 m: the first poles have been seen from 10 keyframes
      sum += std::hypot(m.x - truth[i].x, m.y - truth[i].y);
      ++n_eval;
    }
  }
  out.mean_error_m = n_eval > 0 ? sum / n_eval : NAN;
  out.landmarks = last_update.num;
  out.last_update = last_update;
  for (int k = 0; k < last_update.num; ++k) {
    const int fid = last_update.feature_id[k];
    if (fid < 0) continue;
    const Eigen::Vector2d& f = poles.at(static_cast<size_t>(fid - 500));
    REQUIRE(last_update.track_id[k] == fid - 500);  // matched to its own pole
    if (std::hypot(last_update.x[k] - f.x(), last_update.y[k] - f.y()) < 1e-6) ++out.fixed_on_features;
  }
  for (const std::string& f : {log, csv, opt.record_path}) std::remove(f.c_str());
  return out;
}

}  // namespace

TEST_CASE("graph node removes a filter bias with landmarks fixed on surveyed map features", "[graph][node][features]") {
  graph::RegisterGraphNode();
  const double bias_m = std::hypot(0.6, 0.5);
  const FeatureRun without = RunWithFeatures(false);
  const FeatureRun with = RunWithFeatures(true);
  INFO("mean error without features " << without.mean_error_m << " m, with " << with.mean_error_m << " m; "
       << with.fixed_on_features << " of " << with.landmarks << " landmarks fixed");
  // Without map features, odometry, landmarks and priors all agree with the biased frame: the
  // smoothed pose keeps the filter's constant error (at least half of it, whatever the noise).
  REQUIRE(without.mean_error_m > 0.5 * bias_m);
  REQUIRE(without.fixed_on_features == 0);
  // Eq. 12 with known feature covariance: matched landmarks become fixed nodes at the surveyed
  // positions (error 0.05 m), each observed at 0.1 m from several keyframes; the priors (1 m,
  // x3) carry ~1/300 of one landmark's information per keyframe, so the bias leaks in far below
  // a quarter of it. Poles passed 10 m before the end are seen from >= 10 keyframes: all of
  // the first 12 (of 14) should be matched.
  REQUIRE(with.fixed_on_features >= 10);
  REQUIRE(with.mean_error_m < 0.25 * bias_m);
  REQUIRE(with.outputs == without.outputs);
}

TEST_CASE("graph node map_out saves the drive's landmarks as a feature CSV that reads back", "[graph][node][enrich]") {
  graph::RegisterGraphNode();
  const std::string osm = std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06/kitti_06.osm";
  const std::string out = std::string(MAPLOC_BINARY_DIR) + "/tests/graph_node_map_out.csv";
  const map::Projection proj = map::Map::Compile(osm, map::MapParams()).projection();
  // 9 decimals of a degree: <= 0.5e-9 deg * pi / 180 * 6399594 m per axis (map_out_test.cpp).
  const double printed_m = 2 * 0.5e-9 * M_PI / 180.0 * 6399594.0 + 2e-6;
  std::remove(out.c_str());
  SECTION("without map features every landmark is new, at its last MAP_UPDATE estimate") {
    const FeatureRun run = RunWithFeatures(false, ", osm: " + osm + ", map_out: " + out);
    const std::vector<MapFeature> saved = map::ReadFeatureCsv(out, proj, 9.0);
    // 14 poles 10 m apart, each known to centimetres: none is wide, none a duplicate.
    REQUIRE(run.landmarks == 14);
    REQUIRE(saved.size() == 14);
    const map_update_t& u = run.last_update;
    const double floor2 = graph::EnrichParams().min_sigma_m * graph::EnrichParams().min_sigma_m;
    for (int k = 0; k < u.num; ++k) {
      double best = 1e9;
      const MapFeature* f = nullptr;
      for (const MapFeature& s : saved) {
        const double d = std::abs(s.p_map.x() - u.x[k]) + std::abs(s.p_map.y() - u.y[k]);
        if (d < best) best = d, f = &s;
      }
      CHECK(best <= printed_m);
      // The marginal (float on the wire, double in the node) plus the floor.
      CHECK(f->cov_m2(0, 0) == Approx(u.cov[k][0] + floor2).epsilon(1e-5));
    }
  }
  SECTION("with surveyed features the matched ones stay on the survey, marked map+graph") {
    const FeatureRun run = RunWithFeatures(true, ", osm: " + osm + ", map_out: " + out);
    std::ifstream f(out);
    std::string line;
    int rows = 0, matched = 0;
    while (std::getline(f, line)) {
      if (line.empty() || line[0] == '#' || line.rfind("id,", 0) == 0) continue;
      ++rows;
      matched += line.find(",map+graph") != std::string::npos;
    }
    CHECK(rows == 14);  // the given features; the landmarks all matched one of them
    CHECK(matched == run.fixed_on_features);
  }
  SECTION("map_out needs the osm key") {
    REQUIRE_THROWS_WITH(Runtime(ConfigNode::FromString("modules:\n  graph: {type: graph, map_out: " + out + "}\n", "g.yaml"), true),
                        Catch::Contains("g.yaml:2") && Catch::Contains("map_out") && Catch::Contains("osm"));
  }
}

TEST_CASE("features_csv in the map module's format is projected with the osm key's map", "[graph][node][features]") {
  const std::string path = std::string(MAPLOC_BINARY_DIR) + "/tests/graph_features_map_format.csv";
  {
    std::ofstream f(path);
    f << "id,kind,x_m,y_m,sxx_m2,sxy_m2,syy_m2\n# simulated\n7,natural=tree,12.5,-3.25,0.09,0,0.04\n";
  }
  const std::string osm = std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06/kitti_06.osm";
  const auto features = graph::LoadFeatures(path, osm, true);
  REQUIRE(features.size() == 1);
  CHECK(features[0].id == 7);
  CHECK(features[0].p_map.x() == 12.5);   // x_m,y_m are already map coordinates
  CHECK(features[0].p_map.y() == -3.25);
  CHECK(features[0].cov_m2(0, 0) == Approx(0.09));
  CHECK(features[0].cov_m2(1, 1) == Approx(0.04));
  CHECK(features[0].cov_known);
  CHECK_FALSE(graph::LoadFeatures(path, osm, false)[0].cov_known);
  REQUIRE_THROWS_WITH(graph::LoadFeatures(path, "", true), Catch::Contains("osm key"));
}

TEST_CASE("graph section reaches the builder and its solver, range errors name file:line", "[graph][node][params]") {
  graph::GraphNodeParams p;
  ReadParams(ConfigNode::FromString("optimize_hz: 1\nbuilder:\n  min_odom_sigma_xy_m: 0.01\n  odom_history: 64\n"
                                    "  solver: {method: gauss-newton, ordering: amd, max_iterations: 3}\n",
                                    "graph.yaml"),
             &p);
  CHECK(p.optimize_hz == 1.0);
  CHECK(p.builder.min_odom_sigma_xy_m == 0.01);
  CHECK(p.builder.odom_history == 64);
  CHECK(p.builder.solver.method == graph::Method::kGaussNewton);
  CHECK(p.builder.solver.ordering == graph::Ordering::kAmd);
  CHECK(p.builder.solver.max_iterations == 3);
  CHECK(p.builder.solver.max_solve_ms == graph::OnlineSolverOptions().max_solve_ms);  // default kept
  std::string why;
  CHECK(p.builder.Validate(&why));
  graph::GraphNodeParams q;
  REQUIRE_THROWS_WITH(ReadParams(ConfigNode::FromString("builder:\n  solver: {max_iterations: 0}\n", "bad.yaml"), &q),
                      Catch::Contains("bad.yaml:2") && Catch::Contains("max_iterations"));
  graph::BuilderParams unlimited;
  unlimited.solver.max_solve_ms = 0;  // a valid SolverOptions (no budget), not a valid builder budget
  REQUIRE_FALSE(unlimited.Validate(&why));
  CHECK(why.find("solver.max_solve_ms") != std::string::npos);
}
