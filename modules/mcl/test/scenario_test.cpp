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
#include "replay.hpp"
#include "maploc/sim/scenario.hpp"
#include "maploc/common/build_paths.hpp"

using namespace maploc;
using namespace maploc::mcl;
namespace fs = std::filesystem;

namespace {

// The bundled files arranged in the layout of ../shared/data (symlinks in the build tree).
std::string BundledDataDir() {
  const fs::path src = fs::path(MAPLOC_SOURCE_DIR) / "data" / "kitti_06";
  const fs::path dst = fs::path(MAPLOC_BINARY_DIR) / "mcl_test_data";
  const std::map<std::string, std::string> files = {
      {"kitti_odometry_ground_truth/poses/06.txt", "poses.txt"},
      {"kitti_odometry_ground_truth/times/06.txt", "times.txt"},
      {"kitti_gps_osm_karlsruhe/gps_per_odometry_frame/06.csv", "gps.csv"},
      {"kitti_gps_osm_karlsruhe/osm/kitti_06.osm", "kitti_06.osm"}};
  for (const auto& [rel, name] : files) {
    const fs::path to = dst / rel;
    fs::create_directories(to.parent_path());
    if (fs::exists(to)) continue;
    // ctest runs the cases of this file in parallel processes: copy, then rename atomically.
    const fs::path tmp = to.string() + ".tmp" + std::to_string(::getpid());
    fs::copy_file(src / name, tmp, fs::copy_options::overwrite_existing);
    fs::rename(tmp, to);
  }
  return dst.string();
}

const map::Map& BundledMap() {
  static const map::Map m = map::Map::Compile(BundledDataDir() + "/kitti_gps_osm_karlsruhe/osm/kitti_06.osm", map::MapParams{});
  return m;
}

}  // namespace

TEST_CASE("scenario log from the bundled KITTI 06 frames", "[mcl][scenario]") {
  const std::string dir = BundledDataDir();
  const Drive drive = LoadDrive(dir, "06", BundledMap());
  REQUIRE(drive.T_map_body.size() == 40);
  // GT -> GPS rigid fit: the data README reports 1.13 m RMS / 1.85 m max over the whole drive
  // (mostly the GPS-camera lever arm); 40 frames must not be worse than that max plus 0.5 m.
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
