// `maploc bench load` through the real executable on the bundled KITTI 06 frames: the data it
// replays has the rig's sizes and a calibration that matches the upscaling, the whole chain runs
// (a pose for stereo frames, a place match for panoramas), RESULT carries the fields the issue
// asks for, and bad options stop with a message. No timing is asserted: the machine is shared.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <map>
#include <regex>

#include "maploc/common/build_paths.hpp"
#include "maploc/common/kitti.hpp"
#include "maploc/pano_frame_t.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/subprocess.hpp"
#include "maploc/stereo_frame_t.hpp"

namespace fs = std::filesystem;
using namespace maploc;

namespace {
const std::string kBin = std::string(MAPLOC_BINARY_DIR) + "/bin/maploc";

runtime::ProcessResult Maploc(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {kBin};
  argv.insert(argv.end(), args.begin(), args.end());
  return runtime::RunCaptured(argv, 600);
}

/// The numeric fields of the `RESULT {json}` line.
std::map<std::string, double> ResultNumbers(const std::string& out) {
  std::map<std::string, double> r;
  const std::string line = runtime::LastLine(out);
  REQUIRE(line.rfind("RESULT {", 0) == 0);
  const std::regex kv("\"([a-z0-9_]+)\": (-?[0-9.eE+-]+|true|false)");
  for (auto it = std::sregex_iterator(line.begin(), line.end(), kv); it != std::sregex_iterator(); ++it) {
    const std::string v = (*it)[2];
    r[(*it)[1]] = v == "true" ? 1.0 : v == "false" ? 0.0 : std::stod(v);
  }
  return r;
}
}  // namespace

TEST_CASE("bench load replays the rig's sizes through the whole chain", "[integration][bench]") {
  const std::string work = (fs::temp_directory_path() / "maploc_bench_load_test").string();
  fs::remove_all(work);
  const runtime::ProcessResult r = Maploc({"bench", "load", "--seconds", "3", "--warmup", "2", "--work", work});
  INFO(r.out << r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(r.out.find("UPSCALED") != std::string::npos);  // the output says the frames are upscaled

  // The replayed frames: 1280 x 1024 stereo, 6 x 1024 x 768 panoramas, forward then backward.
  runtime::LogReader stereo(work + "/stereo_1280x1024.lcm");
  runtime::LogEvent ev;
  std::vector<int> order;
  stereo_frame_t f;
  while (stereo.Next(&ev)) {
    REQUIRE(f.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) >= 0);
    CHECK(f.left.width == 1280);
    CHECK(f.left.height == 1024);
    CHECK(f.right.size == 1280 * 1024);
    order.push_back(f.frame_index);
  }
  REQUIRE(order.size() == 80);  // the 40 bundled frames, there and back
  for (size_t k = 0; k < 40; ++k) {
    CHECK(order[k] == static_cast<int>(k));
    CHECK(order[79 - k] == static_cast<int>(k));
  }
  runtime::LogReader pano(work + "/pano_6x1024x768.lcm");
  pano_frame_t p;
  int panos = 0;
  while (pano.Next(&ev)) {
    REQUIRE(p.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) >= 0);
    REQUIRE(p.num_cameras == 6);
    for (const auto& im : p.cameras) CHECK((im.width == 1024 && im.height == 768));
    CHECK(p.frame_index == order[static_cast<size_t>(5 * panos)]);  // every 5th frame of the loop
    ++panos;
  }
  CHECK(panos == 16);

  // The calibration follows the resize: focal lengths scale with each axis, the baseline stays.
  const auto src = kitti::ReadCalibration(std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06/calib.txt");
  const auto up = kitti::ReadCalibration(work + "/calib_1280x1024.txt");
  CHECK(up.fx == Approx(src.fx * 1280.0 / 1226.0).epsilon(1e-9));
  CHECK(up.fy == Approx(src.fy * 1024.0 / 370.0).epsilon(1e-9));
  CHECK(up.cx == Approx((src.cx + 0.5) * 1280.0 / 1226.0 - 0.5).epsilon(1e-9));
  CHECK(up.baseline_m == Approx(src.baseline_m).epsilon(1e-9));

  // The chain ran: poses were timed, every module stepped, place recognition matched panoramas.
  const auto res = ResultNumbers(r.out);
  for (const char* k : {"p99_latency_ms", "deadline_misses", "drops", "rss_start_mb", "rss_end_mb"})
    CHECK(res.count(k) == 1);
  for (const char* m : {"camera", "pano", "vo", "placerec", "mcl", "graph"}) {
    CHECK(res.count(std::string("step_p99_ms_") + m) == 1);
    CHECK(res.at(std::string("steps_") + m) > 0);
  }
  CHECK(res.at("latency_samples") > 0);
  CHECK(res.at("p99_latency_ms") > 0);
  CHECK(res.at("place_matches") > 0);
  CHECK(res.at("rss_end_mb") > 0);

  // A second run reuses the prepared folder.
  const runtime::ProcessResult again = Maploc({"bench", "load", "--seconds", "1", "--warmup", "1", "--work", work});
  INFO(again.out << again.err);
  REQUIRE(again.exit_code == 0);
  CHECK(again.out.find("reused the data prepared in") != std::string::npos);
  fs::remove_all(work);
}

TEST_CASE("bench load rejects bad options with a message", "[integration][bench]") {
  const runtime::ProcessResult rate = Maploc({"bench", "load", "--rate", "3", "--seconds", "1"});
  CHECK(rate.exit_code != 0);
  CHECK(rate.err.find("--rate") != std::string::npos);
  const std::string no_gps = (fs::temp_directory_path() / "maploc_bench_load_no_gps").string();
  fs::create_directories(no_gps);
  const runtime::ProcessResult gps = Maploc({"bench", "load", "--kitti", no_gps, "--seconds", "1"});
  CHECK(gps.exit_code != 0);
  CHECK(gps.err.find("gps.csv") != std::string::npos);
  fs::remove_all(no_gps);
}
