// `maploc eval` through the modules: the node path against the direct replay (the oracle), and
// the command on a short scenario of the bundled KITTI 06 frames (data/kitti_06, 39 VO frames).
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>

#include <unistd.h>

#include "maploc/common/build_paths.hpp"
#include "maploc/map/map.hpp"
#include "maploc/mcl/road_mcl.hpp"
#include "maploc/runtime/config.hpp"
#include "maploc/runtime/registry.hpp"
#include "maploc/runtime/runtime.hpp"
#include "maploc/runtime/subprocess.hpp"
#include "maploc/sim/scenario.hpp"
#include "mcl_tools.hpp"
#include "bundled_drive.hpp"
#include "replay.hpp"

using namespace maploc;
using namespace maploc::mcl;
namespace fs = std::filesystem;

namespace {

std::string DataDir() { return test::BundledDriveDir("mcl_eval_test_data"); }

std::string ReadAll(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

// The number after "key": in a RESULT line.
double ResultValue(const std::string& out, const std::string& key) {
  const size_t r = out.rfind("RESULT {");
  REQUIRE(r != std::string::npos);
  const size_t k = out.find("\"" + key + "\": ", r);
  REQUIRE(k != std::string::npos);
  return std::atof(out.c_str() + k + key.size() + 4);
}

}  // namespace

TEST_CASE("the mcl module in lockstep gives the direct replay's estimate on every frame", "[mcl][eval][oracle]") {
  const std::string dir = DataDir();
  const std::string osm = dir + "/kitti_gps_osm_karlsruhe/osm/kitti_06.osm";
  const map::Map m = map::Map::Compile(osm, map::MapParams{});
  const Drive drive = LoadDrive(dir, "06", m);
  const std::string log = std::string(MAPLOC_BINARY_DIR) + "/mcl_eval_test_data/oracle.lcmlog";
  const std::string rec = std::string(MAPLOC_BINARY_DIR) + "/mcl_eval_test_data/oracle_run.lcm";
  ScenarioParams sp;
  sp.pr_alias = 0.0;
  sp.pr_rate_hz = 3.0;  // several place matches in 4 s, so matches and VO frames interleave
  GenerateScenario(drive, m, sp, log);
  // The direct path: every VO frame into the filter with the place match of its frame.
  RoadMclParams rp;
  rp.seed = 7;
  RegisterRoadMclFactory();
  FilterContext ctx;
  ctx.params = rp;
  ctx.shared_map = std::make_shared<const map::Map>(m);
  const std::unique_ptr<LocalizationFilter> direct = MakeFilter("road", ctx);
  const ReplayResult d = ReplayLog(log, {direct.get()}, {"road"});
  // The module path: the same filter behind the runtime (periodic steps, VO fifo, place mailbox),
  // at its 10 Hz and at 4 Hz, where each step takes two or three VO frames and a place match
  // arrives with frames before its own.
  RegisterMclModule();
  for (const char* rate : {"10", "4"}) {
    INFO("mcl rate_hz " << rate);
    const runtime::ConfigNode cfg = runtime::ConfigNode::FromString(
        "bus: {url: 'memq://'}\nmodules:\n  mcl:\n    osm: " + osm + "\n    rate_hz: " + rate +
            "\n    road: {seed: 7}\n",
        "oracle");
    runtime::Runtime rt(cfg, true);
    runtime::RunOptions ro;
    ro.mode = runtime::RunOptions::Mode::kLockstep;
    ro.replay_log = log;
    ro.record_path = rec;
    ro.progress = false;
    std::atomic<bool> stop{false};
    REQUIRE(rt.Run(ro, stop) == 0);
    const ReplayResult n = ReadRecording(rec, {"POSE_MCL"}, {"road"});
    REQUIRE(n.steps.size() == d.steps.size());
    REQUIRE(n.steps.size() == 39);
    REQUIRE(n.poses_matched == static_cast<int64_t>(n.steps.size()));  // one POSE_MCL per VO frame
    // Both paths give the filter the same inputs in the same order with the same seed, and
    // pose_mcl_t carries x, y, heading as doubles: the estimates agree exactly, the scale (a
    // float in the message) to float rounding (2^-24 relative).
    int initialised = 0;
    for (size_t i = 0; i < d.steps.size(); ++i) {
      const FilterOutput& a = d.steps[i].out[0];
      const FilterOutput& b = n.steps[i].out[0];
      INFO("frame " << i);
      REQUIRE(a.state == b.state);
      REQUIRE(a.x == b.x);
      REQUIRE(a.y == b.y);
      REQUIRE(a.heading_rad == b.heading_rad);
      REQUIRE(std::abs(a.scale_mean - b.scale_mean) <= 1e-7 * std::abs(a.scale_mean));
      REQUIRE(a.measurement_applied == b.measurement_applied);
      initialised += a.state != FilterState::kNotInitialized;
    }
    REQUIRE(initialised > 0);
  }
}

TEST_CASE("maploc eval runs the setup's modules on a scenario and scores the recording", "[mcl][eval][modules]") {
  const std::string dir = DataDir();
  const std::string maploc_bin = std::string(MAPLOC_BINARY_DIR) + "/bin/maploc";
  const std::string calib = std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06/calib.txt";
  std::string outs[2];
  for (int i = 0; i < 2; ++i) {
    const std::string out = std::string(MAPLOC_BINARY_DIR) + "/mcl_eval_test_data/eval" + std::to_string(i);
    const runtime::ProcessResult r = runtime::RunCaptured(
        {maploc_bin, "eval", "--data", dir, "--seq", "06", "--pr-alias", "0", "--no-png", "--out", out,
         "--config", std::string(MAPLOC_SOURCE_DIR) + "/config/kitti_stereo.yaml", "--param",
         "modules.vo.calib=" + calib},
        300);
    INFO(r.out << r.err);
    REQUIRE(r.exit_code == 0);
    // vo gives way to the log's VO_DELTA; mcl and graph ran.
    CHECK(r.out.find(": mcl, graph in lockstep (not run, the log holds their outputs: vo)") != std::string::npos);
    REQUIRE(ResultValue(r.out, "steps") == 39);
    // The bound of the direct replay's test: init within 3 sigma of a place <= 1 m (DGPS) +
    // 2.5 m (node spacing / 2) off the truth, then <= 35 m of VO at 2.5 %: 3 * 7 + 3.5 + 1 m.
    CHECK(ResultValue(r.out, "all_after_init_max_m") < 25.5);
    CHECK(ResultValue(r.out, "realtime_factor") > 0);
    outs[i] = out;
  }
  // The recording holds the module's estimate for every frame; lockstep: the estimates are
  // bit-identical across runs (the recordings differ only in the measured step_ms / solve_ms).
  const ReplayResult n = ReadRecording(outs[0] + "/run_06_stereo.lcm", {"POSE_MCL"}, {"road"});
  CHECK(n.poses_matched == 39);
  for (const char* tum : {"/road.tum", "/gt.tum", "/vo.tum"}) {
    const std::string a = ReadAll(outs[0] + tum), b = ReadAll(outs[1] + tum);
    INFO(tum);
    REQUIRE(a.size() > 39 * 20);
    CHECK(a == b);
  }
}

TEST_CASE("the mcl module starts from a start pose or a GNSS fix without place recognition", "[mcl][eval][gnss]") {
  const std::string dir = DataDir();
  const std::string maploc_bin = std::string(MAPLOC_BINARY_DIR) + "/bin/maploc";
  const std::string calib = std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06/calib.txt";
  const auto eval = [&](const std::string& name, std::vector<std::string> extra) {
    std::vector<std::string> argv = {maploc_bin, "eval", "--data", dir, "--seq", "06", "--pr-rate", "0", "--no-png",
                                     "--out", std::string(MAPLOC_BINARY_DIR) + "/mcl_eval_test_data/" + name,
                                     "--config", std::string(MAPLOC_SOURCE_DIR) + "/config/kitti_stereo.yaml",
                                     "--param", "modules.vo.calib=" + calib};
    argv.insert(argv.end(), extra.begin(), extra.end());
    const runtime::ProcessResult r = runtime::RunCaptured(argv, 300);
    INFO(r.out << r.err);
    REQUIRE(r.exit_code == 0);
    return r.out;
  };
  SECTION("exact start pose") {
    const std::string out = eval("init_exact", {"--init-pose", "0"});
    // No place match at all: the pose is the only absolute input. Particles start exactly at the
    // truth; ~44 m of VO at 2.5 % (+ the road's pull, which only helps) stays within 5 sigma of
    // the VO drift: 5 * 0.025 * 44 = 5.5 m.
    CHECK(ResultValue(out, "all_after_init_max_m") < 5.5);
  }
  SECTION("GNSS fixes, biased") {
    // 1 Hz fixes, 3 m noise, 3 m bias: the filter initialises on the roads within 3 sigma
    // (init_sigma_m 7 m) of the first fix; afterwards the drift of <= 44 m of VO adds 5.5 m:
    // the bound is 3 * 7 + 5.5 m.
    const std::string out = eval("init_gnss", {"--gnss-rate", "1", "--gnss-sigma", "3", "--gnss-bias", "3"});
    CHECK(ResultValue(out, "all_after_init_max_m") < 26.5);
  }
  SECTION("nothing absolute and the map-wide search off: the filter stays not initialised") {
    const std::string out = eval("init_none", {"--param", "road.global_init=false"});
    CHECK(out.find("\"all_after_init_max_m\": null") != std::string::npos);
  }
}
