// Scenario generator and replay on the bundled KITTI 06 micro data set (data/kitti_06, frames
// 0-39), plus the evaluator's statistics on hand-made inputs.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include <unistd.h>

#include <lcm/lcm-cpp.hpp>

#include "maploc/common/error.hpp"
#include "maploc/config_t.hpp"
#include "maploc/gnss_fix_t.hpp"
#include "maploc/ground_truth_t.hpp"
#include "maploc/landmark_obs_t.hpp"
#include "maploc/map/map.hpp"
#include "maploc/mcl/road_mcl.hpp"
#include "maploc/place_match_t.hpp"
#include "maploc/vo_delta_t.hpp"
#include "mcl_tools.hpp"
#include "maploc/runtime/config.hpp"
#include "maploc/runtime/params.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/registry.hpp"
#include "bundled_drive.hpp"
#include "replay.hpp"
#include "maploc/sim/scenario.hpp"
#include "maploc/common/build_paths.hpp"

using namespace maploc;
using namespace maploc::mcl;
namespace fs = std::filesystem;

namespace {

std::string BundledDataDir() { return test::BundledDriveDir("mcl_test_data"); }

const map::Map& BundledMap() {
  static const map::Map m = map::Map::Compile(BundledDataDir() + "/kitti_gps_osm_karlsruhe/osm/kitti_06.osm", map::MapParams{});
  return m;
}

}  // namespace

TEST_CASE("scenario log from the bundled KITTI 06 frames", "[mcl][scenario]") {
  const std::string dir = BundledDataDir();
  const Drive drive = LoadDrive(dir, "06", BundledMap());
  REQUIRE(drive.T_map_body.size() == 40);
  // GT -> GPS fit: the data README reports 1.13 m RMS / 1.85 m max over the whole drive for a
  // rigid fit (mostly the GPS-camera lever arm, which this fit includes); 40 frames must not be
  // worse than that max plus 0.5 m.
  REQUIRE(drive.align_rms_m < 2.35);
  ScenarioParams p;
  p.lm_clutter = 1.0;
  const std::string log_path = std::string(MAPLOC_BINARY_DIR) + "/mcl_test_data/s06.lcmlog";
  const ScenarioSummary s = GenerateScenario(drive, BundledMap(), p, log_path);
  REQUIRE(s.frames == 40);
  REQUIRE(s.vo_msgs == 39);
  REQUIRE(s.gt_msgs == 40);
  // 1 Hz from t = 0.5 s over ~4 s of driving.
  REQUIRE(s.place_msgs >= 3);
  REQUIRE(s.place_msgs <= 4);
  lcm::LogFile log(log_path, "r");
  REQUIRE(log.good());
  std::map<std::string, int> count;
  int not_simulated = 0;
  double vo_len = 0;
  while (const lcm::LogEvent* ev = log.readNextEvent()) {
    ++count[ev->channel];
    if (ev->channel == "VO_DELTA") {
      vo_delta_t v;
      REQUIRE(v.decode(ev->data, 0, ev->datalen) == ev->datalen);
      not_simulated += !v.simulated;
      REQUIRE(v.kind == vo_delta_t::KIND_STEREO);
      vo_len += std::hypot(v.dx, v.dy);
    } else if (ev->channel == "PLACE_MATCH") {
      place_match_t m;
      REQUIRE(m.decode(ev->data, 0, ev->datalen) == ev->datalen);
      not_simulated += !m.simulated;
    } else if (ev->channel == "GROUND_TRUTH") {
      ground_truth_t g;
      REQUIRE(g.decode(ev->data, 0, ev->datalen) == ev->datalen);
      not_simulated += !g.simulated;
      REQUIRE(g.has_map_pose);
    } else if (ev->channel == "LANDMARK_OBS") {
      landmark_obs_t o;
      REQUIRE(o.decode(ev->data, 0, ev->datalen) == ev->datalen);
      not_simulated += !o.simulated;
    }
  }
  REQUIRE(not_simulated == 0);
  REQUIRE(count["CONFIG"] == 1);
  REQUIRE(count["LANDMARK_OBS"] == 40);
  // Stereo VO length vs the true length: scale error std 2 % (x 0.8) -> 5 sigma = 10 %.
  const double gt_len = drive.distance_m.back();
  REQUIRE(std::abs(vo_len - gt_len) < 0.1 * gt_len);
}

TEST_CASE("mono scenario divides the increments by the true scale", "[mcl][scenario]") {
  const Drive drive = LoadDrive(BundledDataDir(), "06", BundledMap());
  ScenarioParams p;
  p.mono = true;
  p.mono_scale = 0.5;
  const std::string log_path = std::string(MAPLOC_BINARY_DIR) + "/mcl_test_data/s06m.lcmlog";
  GenerateScenario(drive, BundledMap(), p, log_path);
  lcm::LogFile log(log_path, "r");
  double raw = 0;
  while (const lcm::LogEvent* ev = log.readNextEvent())
    if (ev->channel == "VO_DELTA") {
      vo_delta_t v;
      v.decode(ev->data, 0, ev->datalen);
      REQUIRE(v.kind == vo_delta_t::KIND_MONO);
      REQUIRE(v.ground_scale > 0);
      raw += std::hypot(v.dx, v.dy);
    }
  // raw units = metres / 0.5: 10 % as above plus the 0.2 %/sqrt(m) scale drift over ~40 m.
  REQUIRE(std::abs(raw * 0.5 - drive.distance_m.back()) < 0.12 * drive.distance_m.back());

  // The evaluator's true-scale references: undefined before 5 m of VO; the window one (100 m,
  // longer than this ~35 m drive) is then GT length / raw length over everything replayed so
  // far: at the end the whole drive less its first increment (1 of 39, < 5 %).
  RoadMclParams rp;
  rp.num_particles = 100;
  RoadMcl filter(rp, FieldFromMap(BundledMap()));
  const ReplayResult r = ReplayLog(log_path, {&filter}, {"road"}, 100.0);
  REQUIRE_FALSE(std::isfinite(r.steps.front().true_scale_window));
  REQUIRE(std::isfinite(r.steps.back().true_scale));
  const double whole = drive.distance_m.back() / raw;
  REQUIRE(std::abs(r.steps.back().true_scale_window - whole) < 0.05 * whole);
  REQUIRE(std::abs(r.steps.back().true_scale - 0.5) < 0.12 * 0.5);
}

TEST_CASE("replaying the bundled scenario initialises the road filter near the truth", "[mcl][scenario]") {
  const Drive drive = LoadDrive(BundledDataDir(), "06", BundledMap());
  const std::string log_path = std::string(MAPLOC_BINARY_DIR) + "/mcl_test_data/s06r.lcmlog";
  ScenarioParams p;
  p.pr_alias = 0.0;  // every place match correct: the init must then land near the truth
  GenerateScenario(drive, BundledMap(), p, log_path);
  RoadMclParams rp;
  rp.num_particles = 500;
  RoadMcl filter(rp, FieldFromMap(BundledMap()));
  const ReplayResult r = ReplayLog(log_path, {&filter}, {"road"});
  REQUIRE(r.steps.size() == 39);
  REQUIRE(r.decode_errors == 0);
  const FilterOutput& last = r.steps.back().out[0];
  REQUIRE(last.state != FilterState::kNotInitialized);
  // Init within 3 init sigmas of a place <= 1 m (DGPS noise) + 2.5 m (node spacing / 2) off the
  // truth, then ~35 m of VO at 2.5 %: bound 3 * 7 + 3.5 + 1 m.
  const double err = std::hypot(last.x - r.steps.back().gt.x, last.y - r.steps.back().gt.y);
  REQUIRE(err < 25.5);
}

TEST_CASE("missing data files give an error naming the file", "[mcl][scenario]") {
  REQUIRE_THROWS_WITH(LoadDrive("/nonexistent/data", "00", BundledMap()), Catch::Contains("/nonexistent/data"));
  const std::string dir = BundledDataDir();
  REQUIRE_THROWS_WITH(LoadDrive(dir, "99", BundledMap()), Catch::Contains("99.txt"));
}

TEST_CASE("the GT -> GPS fit finds the KITTI car's GPS lever arm on the bundled 07 drive", "[mcl][scenario]") {
  // The real RTK GPS of the whole drive against its ground truth. Fitted freely, the lever arm must
  // come out where KITTI's own calibration puts the OXTS unit (kKittiGpsLeverArm: 1.08 m behind,
  // 0.32 m left of camera 0): 0.15 m allows for the GPS noise and the ground truth's drift over a
  // 700 m drive, against a lever arm of 1.1 m. With it the residual must fall well below the
  // rigid fit's (the README of the GPS data: 0.87 m RMS on 07, "mostly the lever arm").
  const map::Map m = map::Map::Compile(test::kKitti07Osm, map::MapParams{});
  const Drive drive = LoadDrive(test::kKitti07Drive, "07", m);
  const std::vector<kitti::GpsRow> gps =
      kitti::ReadGpsCsv(test::kKitti07Drive + "/kitti_gps_osm_karlsruhe/gps_per_odometry_frame/07.csv");
  std::vector<Eigen::Vector2d> p, q;
  std::vector<double> phi;
  for (const auto& g : gps) {
    const SE2 s = PlanarFromKitti(drive.poses[g.frame]);
    p.push_back(s.translation());
    phi.push_back(s.theta);
    q.push_back(m.projection().Forward({g.lat_deg, g.lon_deg}));
  }
  const GpsFit free = FitGtToGps(p, phi, q);
  CAPTURE(free.lever_arm.x(), free.lever_arm.y(), free.rms_m, free.rigid_rms_m);
  CHECK((free.lever_arm - kKittiGpsLeverArm).norm() < 0.15);
  CHECK(free.rigid_rms_m > 0.7);
  CHECK(free.rms_m < 0.5 * free.rigid_rms_m);
  // LoadDrive uses the calibrated arm: its residual is within a few cm of the free fit's.
  CHECK(drive.gps_lever_arm == kKittiGpsLeverArm);
  CHECK(drive.align_rms_m < free.rms_m + 0.05);
  // A straight stretch cannot observe the arm: it stays 0 and the fit is the rigid one.
  std::vector<Eigen::Vector2d> ps, qs;
  std::vector<double> phis;
  for (int i = 0; i < 50; ++i) {
    ps.emplace_back(i, 0.0);
    phis.push_back(0.0);
    qs.emplace_back(10.0 + i, 5.0 + 0.01 * (i % 3));
  }
  const GpsFit straight = FitGtToGps(ps, phis, qs);
  CHECK(straight.lever_arm.norm() == 0.0);
  CHECK(straight.rms_m == Approx(straight.rigid_rms_m));
}

TEST_CASE("out-of-range scenario settings are refused, naming the field, before a log is written",
          "[mcl][scenario]") {
  const Drive drive = LoadDrive(BundledDataDir(), "06", BundledMap());
  const std::string log_path = std::string(MAPLOC_BINARY_DIR) + "/mcl_test_data/s06_refused.lcmlog";
  std::filesystem::remove(log_path);
  ScenarioParams p;
  p.pr_alias = 1.5;  // a probability
  REQUIRE_THROWS_WITH(GenerateScenario(drive, BundledMap(), p, log_path), Catch::Contains("pr_alias"));
  p = ScenarioParams();
  p.pr_db_spacing_m = 0.0;  // a spacing is > 0
  REQUIRE_THROWS_WITH(GenerateScenario(drive, BundledMap(), p, log_path), Catch::Contains("pr_db_spacing_m"));
  p = ScenarioParams();
  p.pr_rate_hz = -1.0;
  REQUIRE_THROWS_WITH(GenerateScenario(drive, BundledMap(), p, log_path), Catch::Contains("pr_rate_hz"));
  REQUIRE_FALSE(std::filesystem::exists(log_path));
  p = ScenarioParams();
  p.max_frames = 5;
  REQUIRE(GenerateScenario(drive, BundledMap(), p, log_path).frames == 5);
}

TEST_CASE("time to localize and error statistics on hand-made series", "[mcl][eval]") {
  std::vector<double> t, e;
  for (int i = 0; i <= 100; ++i) {
    t.push_back(i);
    e.push_back(i < 20 ? 50.0 : (i == 30 ? 12.0 : 2.0));  // one spike at t = 30
  }
  // Good from 20, broken at 30, good again from 31 to the end (70 s >= 30 s hold).
  REQUIRE(TimeToLocalize(t, e, 10.0, 30.0) == Approx(31.0));
  e[30] = 2.0;
  REQUIRE(TimeToLocalize(t, e, 10.0, 30.0) == Approx(20.0));
  std::vector<double> never(t.size(), 20.0);
  REQUIRE(std::isnan(TimeToLocalize(t, never, 10.0, 30.0)));
  const ErrorStats s = ComputeStats({1.0, 2.0, 3.0, NAN, 10.0}, {1.0, 3.0});
  REQUIRE(s.n == 4);
  REQUIRE(s.mean_m == Approx(4.0));
  REQUIRE(s.max_m == Approx(10.0));
  REQUIRE(s.heading_mean_deg == Approx(2.0));
}

TEST_CASE("scenario LANDMARK_OBS come from a feature CSV instead of the OSM features", "[mcl][scenario][features]") {
  const Drive drive = LoadDrive(BundledDataDir(), "06", BundledMap());
  // Two features in map coordinates: A 10 m left of frame 20 (in range on part of the drive,
  // checked per frame below), B 500 m away (never in range).
  const SE2& T20 = drive.T_map_body[20];
  const Eigen::Vector2d a = T20 * Eigen::Vector2d(0.0, 10.0);
  const Eigen::Vector2d b = T20 * Eigen::Vector2d(500.0, 0.0);
  const std::string csv = std::string(MAPLOC_BINARY_DIR) + "/mcl_test_data/features06.csv";
  {
    std::ofstream o(csv);
    o << "id,kind,x_m,y_m\n# simulated test features\n";
    o << "1,natural=tree," << a.x() << "," << a.y() << "\n2,highway=street_lamp," << b.x() << "," << b.y() << "\n";
  }
  ScenarioParams p;
  p.features_csv = csv;
  p.feature_map_error_scale = 0.0;  // the CSV positions are the truth (checked to 5 sigma below)
  p.lm_miss = 0.0;
  p.lm_clutter = 0.0;
  p.lm_noise_m = 0.01;
  p.lm_range_m = 30.0;
  const std::string log_path = std::string(MAPLOC_BINARY_DIR) + "/mcl_test_data/s06f.lcmlog";
  GenerateScenario(drive, BundledMap(), p, log_path);
  lcm::LogFile log(log_path, "r");
  REQUIRE(log.good());
  int frame = 0, checked = 0;
  bool config_ok = false;
  while (const lcm::LogEvent* ev = log.readNextEvent()) {
    if (ev->channel == "CONFIG") {
      config_t c;
      REQUIRE(c.decode(ev->data, 0, ev->datalen) == ev->datalen);
      config_ok = c.yaml.find("features_simulated: true") != std::string::npos &&
                  c.yaml.find(csv) != std::string::npos;
    } else if (ev->channel == "LANDMARK_OBS") {
      landmark_obs_t o;
      REQUIRE(o.decode(ev->data, 0, ev->datalen) == ev->datalen);
      const SE2& T = drive.T_map_body[frame++];
      const Eigen::Vector2d pb = T.Inverse() * a;
      // No miss, no clutter: exactly the CSV features in range (A or nothing), whatever the
      // OSM extract holds.
      const int expected = pb.norm() <= 30.0 ? 1 : 0;
      REQUIRE(o.num == expected);
      if (expected == 1) {
        // 0.01 m noise per axis (+ float storage): 5 sigma.
        REQUIRE(std::abs(o.x[0] - pb.x()) < 0.05);
        REQUIRE(std::abs(o.y[0] - pb.y()) < 0.05);
        REQUIRE(o.class_id[0] == landmark_obs_t::CLASS_TREE);
        ++checked;
      }
    }
  }
  REQUIRE(config_ok);
  REQUIRE(frame == 40);
  REQUIRE(checked > 0);
  // With the map error on, the world's landmark is the CSV position plus ONE draw from its
  // declared covariance (no columns: the map's default 2 m): the body-frame offset from the CSV
  // position is the same vector (rotated into each body frame) on every frame.
  p.feature_map_error_scale = 1.0;
  GenerateScenario(drive, BundledMap(), p, log_path);
  {
    lcm::LogFile log2(log_path, "r");
    int f2 = 0;
    std::vector<Eigen::Vector2d> offsets_map;
    while (const lcm::LogEvent* ev = log2.readNextEvent()) {
      if (ev->channel != "LANDMARK_OBS") continue;
      landmark_obs_t o;
      REQUIRE(o.decode(ev->data, 0, ev->datalen) == ev->datalen);
      const SE2& T = drive.T_map_body[f2++];
      if (o.num == 1) offsets_map.push_back(T * Eigen::Vector2d(o.x[0], o.y[0]) - a);
    }
    REQUIRE(offsets_map.size() > 2);
    REQUIRE(offsets_map[0].norm() > 0.1);  // a 2 m draw below 0.1 m has probability 0.1 %
    for (const auto& d : offsets_map) {
      REQUIRE((d - offsets_map[0]).norm() < 0.1);  // 0.01 m noise per axis, float storage
      REQUIRE(d.norm() < 5 * 2.0 * 1.5);           // well inside 5 sigma of a 2 m draw
    }
  }
  // A missing CSV names the file.
  p.features_csv = "/nonexistent/f.csv";
  REQUIRE_THROWS_WITH(GenerateScenario(drive, BundledMap(), p, log_path), Catch::Contains("/nonexistent/f.csv"));
}

TEST_CASE("eval param routing: config paths as given, road./pathmap. to the instances of that filter", "[mcl][eval]") {
  EvalInstances in;
  in.main = "mcl";
  in.ugd = "mcl_ugd";
  in.ugd_of = "mcl";
  in.names = {"mcl", "mcl_pathmap", "mcl_ugd"};
  in.filters = {"road", "pathmap", "road"};
  const auto out = RouteEvalParams({"modules.mcl.road.num_particles=500", "pathmap.route.lane_offset_m=1.75",
                                    "road.chamfer_sigma_m=2", "modules.mcl.pose_channel=X", "bus.stats_period_s=2"},
                                   in);
  REQUIRE(out == std::vector<std::string>{"modules.mcl.road.num_particles=500",
                                          "modules.mcl_ugd.road.num_particles=500",  // the baseline follows the main
                                          "modules.mcl_pathmap.pathmap.route.lane_offset_m=1.75",
                                          "modules.mcl.road.chamfer_sigma_m=2", "modules.mcl_ugd.road.chamfer_sigma_m=2",
                                          "modules.mcl.pose_channel=X",  // its own channels stay its own
                                          "bus.stats_period_s=2"});
  REQUIRE_THROWS_WITH(RouteEvalParams({"num_particles=5"}, in), Catch::Contains("expected a config path"));
  REQUIRE_THROWS_WITH(RouteEvalParams({"modules.mcl.road.seed"}, in), Catch::Contains("expected PATH=VALUE"));
  in.names = {"mcl"};
  in.filters = {"road"};
  in.ugd.clear();
  REQUIRE_THROWS_WITH(RouteEvalParams({"pathmap.engine=pose"}, in), Catch::Contains("no mcl instance"));
}

TEST_CASE("mcl node passes features_csv to the pathmap filter only", "[mcl][node][features]") {
  const std::string dir = BundledDataDir();
  const std::string osm = dir + "/kitti_gps_osm_karlsruhe/osm/kitti_06.osm";
  const std::string csv = std::string(MAPLOC_BINARY_DIR) + "/mcl_test_data/node_features06.csv";
  {
    std::ofstream o(csv);
    o << "id,kind,x_m,y_m\n# simulated\n1,natural=tree,0,0\n";
  }
  RegisterMclModule();
  auto cfg = [&](const std::string& filter, const std::string& f) {
    return runtime::ConfigNode::FromString("osm: " + osm + "\nfilter: " + filter + "\npathmap:\n  features_csv: " + f + "\n",
                                           "test");
  };
  REQUIRE_THROWS_WITH(runtime::CreateModule("mcl")->Configure(cfg("road", csv)), Catch::Contains("pathmap"));
  REQUIRE_THROWS_WITH(runtime::CreateModule("mcl")->Configure(cfg("pathmap", "/nonexistent/f.csv")),
                      Catch::Contains("/nonexistent/f.csv"));
  REQUIRE_NOTHROW(runtime::CreateModule("mcl")->Configure(cfg("pathmap", csv)));
}

TEST_CASE("replaying a damaged scenario log goes on past the damage and reports it", "[mcl][scenario]") {
  const Drive drive = LoadDrive(BundledDataDir(), "06", BundledMap());
  const std::string log_path = std::string(MAPLOC_BINARY_DIR) + "/mcl_test_data/s06d.lcmlog";
  GenerateScenario(drive, BundledMap(), ScenarioParams{}, log_path);
  // Break the sync word of the 20th VO_DELTA: the reader skips to the next event.
  int64_t vo20 = -1;
  int n_vo = 0;
  {
    runtime::LogReader r(log_path);
    runtime::LogEvent ev;
    while (r.Next(&ev))
      if (ev.channel == "VO_DELTA" && ++n_vo == 20) vo20 = ev.file_offset;
  }
  REQUIRE(n_vo == 39);  // 40 frames, a VO_DELTA between each pair
  REQUIRE(vo20 > 0);
  {
    std::fstream f(log_path, std::ios::binary | std::ios::in | std::ios::out);
    f.seekp(vo20);
    f.put('\0');
  }
  RoadMcl filter(RoadMclParams{}, FieldFromMap(BundledMap()));
  const ReplayResult r = ReplayLog(log_path, {&filter}, {"road"});
  CHECK(r.steps.size() == 38);  // every VO_DELTA but the damaged one, the later ones included
  CHECK(r.log.corrupted == 1);
  CHECK_FALSE(r.log.truncated);
  CHECK(r.decode_errors == 0);
  CHECK_THAT(r.log.first_problem, Catch::Contains(log_path) && Catch::Contains("byte " + std::to_string(vo20)));
}

namespace {

struct PlaceRun {
  int node = -1;
  int64_t first_utime = 0, last_utime = 0;
  bool aliased = false;
};

// The PLACE_MATCH messages of a scenario log as runs of consecutive matches to the same node,
// each flagged aliased when its node is at least `far_m` from the ground truth of the frame.
std::vector<PlaceRun> PlaceRuns(const std::string& log_path, double far_m, int* matches, int* aliased) {
  lcm::LogFile log(log_path, "r");
  REQUIRE(log.good());
  std::vector<PlaceRun> runs;
  ground_truth_t gt{};
  while (const lcm::LogEvent* ev = log.readNextEvent()) {
    if (ev->channel == "GROUND_TRUTH") {
      REQUIRE(gt.decode(ev->data, 0, ev->datalen) == ev->datalen);
    } else if (ev->channel == "PLACE_MATCH") {
      place_match_t m;
      REQUIRE(m.decode(ev->data, 0, ev->datalen) == ev->datalen);
      const bool wrong = std::hypot(m.x - gt.x, m.y - gt.y) >= far_m;
      ++*matches;
      *aliased += wrong;
      if (runs.empty() || runs.back().node != m.node_id || runs.back().aliased != wrong)
        runs.push_back({m.node_id, m.utime, m.utime, wrong});
      runs.back().last_utime = m.utime;
    }
  }
  return runs;
}

}  // namespace

TEST_CASE("aliasing bursts repeat one wrong place for the burst length at the aliased fraction", "[mcl][scenario]") {
  const Drive drive = LoadDrive(BundledDataDir(), "06", BundledMap());
  const std::string log_path = std::string(MAPLOC_BINARY_DIR) + "/mcl_test_data/s06_burst.lcmlog";
  // The bundled drive is ~40 m long: database nodes every metre, aliased ones >= 15 m off, 10
  // matches per second, bursts of 1 s (10 matches each), 30 % of the matches aliased.
  ScenarioParams p;
  p.pr_rate_hz = 10;
  p.pr_db_spacing_m = 1.0;
  p.pr_db_noise_m = 0.0;
  p.pr_alias_min_m = 15.0;
  p.pr_alias = 0.3;
  p.pr_alias_burst_s = 1.0;
  int matches = 0, aliased = 0, bursts = 0;
  for (uint64_t seed = 1; seed <= 40; ++seed) {
    p.seed = seed;
    GenerateScenario(drive, BundledMap(), p, log_path);
    // A correct match is the node nearest the truth (<= 0.5 m spacing error + the truth's 0.1 s
    // of motion); anything >= 15 m away is an alias.
    for (const PlaceRun& r : PlaceRuns(log_path, p.pr_alias_min_m, &matches, &aliased)) {
      if (!r.aliased) continue;
      ++bursts;
      // One node for the whole burst, never longer than the burst (the last match of a burst
      // is < 1 s after its first; a run cut by the end of the drive is shorter).
      CHECK(r.last_utime - r.first_utime < 1000000);
    }
  }
  REQUIRE(matches > 1000);
  REQUIRE(bursts > 0);
  // Runs are whole bursts: on average close to 10 matches (fewer only when the drive ends or a
  // burst abuts the next; a run of one match per burst would mean independent aliasing).
  CHECK(static_cast<double>(aliased) / bursts > 5.0);
  // Bursts start so that the aliased fraction is pr_alias. With ~10-match bursts the ~1400
  // matches hold ~40 independent bursts: the binomial sd of the fraction is about
  // sqrt(0.3 * 0.7 / 40) = 0.072 on the burst count; 2 sd = 0.15 (the end-of-drive cut lowers it).
  const double fraction = static_cast<double>(aliased) / matches;
  CHECK(fraction > 0.3 - 0.15);
  CHECK(fraction < 0.3 + 0.15);
}

namespace {

// The raw events of one channel of a log, in order.
std::vector<std::string> ChannelEvents(const std::string& log_path, const std::string& channel) {
  lcm::LogFile log(log_path, "r");
  REQUIRE(log.good());
  std::vector<std::string> out;
  while (const lcm::LogEvent* ev = log.readNextEvent())
    if (ev->channel == channel) out.emplace_back(static_cast<const char*>(ev->data), ev->datalen);
  return out;
}

}  // namespace

TEST_CASE("scenario GNSS: fixes at the rate, biased by the drawn offset, outages, other messages unchanged",
          "[mcl][scenario][gnss]") {
  const Drive drive = LoadDrive(BundledDataDir(), "06", BundledMap());
  const std::string off = std::string(MAPLOC_BINARY_DIR) + "/mcl_test_data/s06_nognss.lcmlog";
  const std::string on = std::string(MAPLOC_BINARY_DIR) + "/mcl_test_data/s06_gnss.lcmlog";
  ScenarioParams p;
  GenerateScenario(drive, BundledMap(), p, off);
  p.gnss_rate_hz = 5;
  p.gnss_sigma_m = 0;  // noise-free: every fix is the truth plus the bias
  p.gnss_bias_m = 4;
  p.gnss_outages = {1.0, 1.0};  // none in [1 s, 2 s)
  const ScenarioSummary s = GenerateScenario(drive, BundledMap(), p, on);
  // Its own random stream: VO, place matches and landmarks are the same bytes with GNSS on.
  for (const char* ch : {"VO_DELTA", "PLACE_MATCH", "LANDMARK_OBS", "GROUND_TRUTH"})
    CHECK(ChannelEvents(off, ch) == ChannelEvents(on, ch));
  lcm::LogFile log(on, "r");
  ground_truth_t gt{};
  int fixes = 0;
  int64_t t0 = -1;
  Eigen::Vector2d bias0(NAN, NAN);
  while (const lcm::LogEvent* ev = log.readNextEvent()) {
    if (t0 < 0 && ev->channel == "GROUND_TRUTH") t0 = ev->timestamp;
    if (ev->channel == "GROUND_TRUTH") REQUIRE(gt.decode(ev->data, 0, ev->datalen) == ev->datalen);
    if (ev->channel != "GNSS") continue;
    gnss_fix_t f;
    REQUIRE(f.decode(ev->data, 0, ev->datalen) == ev->datalen);
    ++fixes;
    CHECK(f.simulated);
    const double t = (f.utime - t0) * 1e-6;
    CHECK(!(t >= 1.0 && t < 2.0));
    const Eigen::Vector2d d = BundledMap().projection().Forward({f.latitude_deg, f.longitude_deg}) - Eigen::Vector2d(gt.x, gt.y);
    // The projection round trip is exact to < 1e-6 m; the bias is one vector for the drive.
    CHECK(std::abs(d.norm() - 4.0) < 1e-4);
    if (std::isnan(bias0.x())) bias0 = d;
    CHECK((d - bias0).norm() < 1e-4);
  }
  // ~3.9 s of driving at 5 Hz minus the 1 s outage: 15 +- 2 fixes.
  CHECK(fixes == s.gnss_msgs);
  CHECK(fixes >= 13);
  CHECK(fixes <= 17);
}

TEST_CASE("road filter initialises from a GNSS fix or a start pose without a place match", "[mcl][gnss]") {
  const Drive drive = LoadDrive(BundledDataDir(), "06", BundledMap());
  const SE2& T = drive.T_map_body[0];
  RoadMclParams rp;
  rp.num_particles = 500;
  OdometryIncrement still;
  still.utime = 1;
  SECTION("fix") {
    RoadMcl f(rp, FieldFromMap(BundledMap()));
    FilterInput in;
    in.utime = 1;
    in.has_vo = true;
    in.vo = still;
    in.has_fix = true;
    in.fix.x = T.x + 3.0;  // 3 m off, sigma 3 m: the truth is inside the init disc
    in.fix.y = T.y;
    in.fix.cov = Eigen::Matrix2d::Identity() * 9.0;
    const FilterOutput o = f.Update(in);
    REQUIRE(o.state != FilterState::kNotInitialized);
    CHECK(o.counters.fix_used == 1);
    // Particles on the roads within 3 sigma (init_sigma_m = 7 m > 3 m) of the fix: the mean is
    // within that disc.
    CHECK(std::hypot(o.x - in.fix.x, o.y - in.fix.y) < 3.0 * rp.init_sigma_m);
  }
  SECTION("start pose") {
    RoadMcl f(rp, FieldFromMap(BundledMap()));
    FilterInput in;
    in.utime = 1;
    in.has_vo = true;
    in.vo = still;
    in.has_pose_prior = true;
    in.pose_prior.x = T.x;
    in.pose_prior.y = T.y;
    in.pose_prior.heading_rad = T.theta;
    in.pose_prior.sigma_m = 0.5;
    in.pose_prior.heading_sigma_rad = 0.02;
    const FilterOutput o = f.Update(in);
    REQUIRE(o.state != FilterState::kNotInitialized);
    // 500 draws of N(0, 0.5^2): the mean is within 5 standard errors (5 * 0.5 / sqrt(500) =
    // 0.11 m) of the pose, the heading likewise (5 * 0.02 / sqrt(500)); the road measurement has
    // not run yet (no window).
    CHECK(std::hypot(o.x - T.x, o.y - T.y) < 0.12);
    CHECK(std::abs(WrapAngle(o.heading_rad - T.theta)) < 0.005);
    CHECK(o.counters.fix_used == 1);
  }
  SECTION("a non-finite fix is counted, not used") {
    RoadMcl f(rp, FieldFromMap(BundledMap()));
    FilterInput in;
    in.utime = 1;
    in.has_fix = true;
    in.fix.x = NAN;
    const FilterOutput o = f.Update(in);
    CHECK(o.state == FilterState::kNotInitialized);
    CHECK(o.counters.out_of_map == 1);
  }
}

namespace {

// The VO_DELTA increments (dx, dy) of a scenario log, in log order.
std::vector<std::pair<double, double>> VoSteps(const std::string& log_path) {
  std::vector<std::pair<double, double>> steps;
  lcm::LogFile log(log_path, "r");
  while (const lcm::LogEvent* ev = log.readNextEvent())
    if (ev->channel == "VO_DELTA") {
      vo_delta_t v;
      v.decode(ev->data, 0, ev->datalen);
      steps.emplace_back(v.dx, v.dy);
    }
  return steps;
}

}  // namespace

TEST_CASE("real odometry read with a frame offset: pose i of the file is frame i + N", "[mcl][scenario]") {
  const std::string dir = BundledDataDir();
  const Drive drive = LoadDrive(dir, "06", BundledMap());
  ScenarioParams p;
  p.pr_rate_hz = 0.0;
  p.odometry_path = dir + "/kitti_odometry_ground_truth/poses/06.txt";  // the truth as odometry
  const std::string folder = std::string(MAPLOC_BINARY_DIR) + "/mcl_test_data/odo_offset_" + std::to_string(getpid());
  GenerateScenario(drive, BundledMap(), p, folder + "/a.lcmlog");
  p.odometry_frame_offset = 1;
  GenerateScenario(drive, BundledMap(), p, folder + "/b.lcmlog");
  const auto a = VoSteps(folder + "/a.lcmlog");
  const auto b = VoSteps(folder + "/b.lcmlog");
  fs::remove_all(folder);
  REQUIRE(a.size() == 39);
  REQUIRE(b.size() == a.size());
  // Frame 0 and frame 1 both hold the file's first pose: no motion in the first step; every
  // later step is the file's step one frame earlier (the vehicle moves ~1 m per frame, so a
  // step that was not shifted differs by far more than the rounding of the log's floats).
  REQUIRE(std::hypot(b[0].first, b[0].second) < 1e-6);
  REQUIRE(std::hypot(a[0].first, a[0].second) > 0.3);
  for (size_t k = 1; k < a.size(); ++k) {
    REQUIRE(b[k].first == Approx(a[k - 1].first).margin(1e-4));
    REQUIRE(b[k].second == Approx(a[k - 1].second).margin(1e-4));
  }
}
