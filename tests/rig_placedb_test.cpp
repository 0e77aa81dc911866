// The panoramic head in the chain, through the real `maploc` executable and the documented command
// sequence (modules/placerec/README.md, "A place database from a mapping drive"):
//   mapping drive:      `maploc run` with the pano_camera source on the six-camera stand-in of the
//                       bundled KITTI 06 frames, left eye, recorded;
//   database:           `maploc placedb build --log` of that recording (CAMERA_PANO + GROUND_TRUTH),
//                       `maploc placedb fit` of eq. (3) on the same recording;
//   localization drive: the right eye's rig (`maploc rig2lcm`, 0.537 m to the right: a real lateral
//                       offset, other pixels) replayed through placerec in lockstep.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include <opencv2/imgcodecs.hpp>

#include "maploc/camera/rig.hpp"
#include "maploc/camera/rig_standin.hpp"
#include "maploc/common/build_paths.hpp"
#include "maploc/ground_truth_t.hpp"
#include "maploc/module_stats_t.hpp"
#include "maploc/pano_frame_t.hpp"
#include "maploc/place_match_t.hpp"
#include "maploc/placerec/database.hpp"
#include "maploc/placerec/dird.hpp"
#include "maploc/placerec/l1.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/subprocess.hpp"

namespace fs = std::filesystem;
using namespace maploc;

namespace {
const std::string kBin = std::string(MAPLOC_BINARY_DIR) + "/bin/maploc";

std::string Maploc(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {kBin};
  argv.insert(argv.end(), args.begin(), args.end());
  const runtime::ProcessResult r = runtime::RunCaptured(argv, 300);
  INFO(r.out << r.err);
  REQUIRE(r.exit_code == 0);
  return r.out;
}

void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

struct Xy {
  double x = 0, y = 0;
};
// The map frame placedb uses for a ground_truth_t without a map pose: x = forward (KITTI z),
// y = left (-KITTI x) of the first camera.
Xy PlanarFromKitti(const double* t34) { return {t34[11], -t34[3]}; }
double Dist(const Xy& a, const Xy& b) { return std::hypot(a.x - b.x, a.y - b.y); }
}  // namespace

TEST_CASE("a place database from a recorded six-camera mapping drive matches a second pass", "[integration][rig]") {
  const fs::path dir = fs::path(MAPLOC_BINARY_DIR) / "tests" / "rig_placedb";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string kitti = std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06";
  const std::string rig1 = (dir / "rig_left").string(), rig2 = (dir / "rig_right").string();
  Maploc({"rig", "standin", "--kitti", kitti, "--out", rig1, "--eye", "left", "--width", "128", "--height", "96"});
  Maploc({"rig", "standin", "--kitti", kitti, "--out", rig2, "--eye", "right", "--width", "128", "--height", "96"});

  // 1. The mapping drive, live: the pano_camera source at 20 Hz, dataset stamps, recorded.
  const std::string map_cfg = (dir / "mapping.yaml").string(), map_log = (dir / "mapping.lcm").string();
  WriteFile(map_cfg, "bus: {url: \"memq://\"}\nmodules:\n  pano:\n    type: pano_camera\n    rig: \"" + rig1 +
                         "\"\n    rate_hz: 20\n    stamp: source\n");
  Maploc({"run", "--config", map_cfg, "--record", map_log});

  // 2. The database: every 2 m of the recorded drive.
  const std::string db_path = (dir / "map.pdb").string();
  const std::string info = Maploc({"placedb", "build", "--log", map_log, "--cameras", "6", "--spacing", "2", "--out", db_path});
  CHECK_THAT(info, Catch::Contains("6 camera(s)"));
  // Eq. (3)'s logistic per camera, fitted on the mapping drive itself (no query data): same place
  // within 3 m (a node gap and more), different beyond 10 m.
  Maploc({"placedb", "fit", "--db", db_path, "--log", map_log, "--same-radius", "3", "--different-radius", "10"});
  const placerec::PlaceDatabase db = placerec::PlaceDatabase::Load(db_path);
  REQUIRE(db.num_cameras() == 6);
  REQUIRE(db.size() >= 15);  // 46.6 m of drive at 2 m spacing (data/kitti_06/poses.txt)
  std::vector<Xy> nodes;
  double max_gap_m = 0;
  for (size_t k = 0; k < db.size(); ++k) {
    nodes.push_back({db.node(k).x, db.node(k).y});
    if (k > 0) max_gap_m = std::max(max_gap_m, Dist(nodes[k], nodes[k - 1]));
  }

  // 3. The localization drive: the right eye, through placerec in lockstep.
  const std::string pass2 = (dir / "pass2.lcm").string(), out_log = (dir / "pass2_out.lcm").string();
  Maploc({"rig2lcm", "--rig", rig2, "--out", pass2});
  const std::string loc_cfg = (dir / "localize.yaml").string();
  WriteFile(loc_cfg, "bus: {url: \"memq://\"}\nmodules:\n  placerec: {database: \"" + db_path + "\"}\n");
  Maploc({"run", "--config", loc_cfg, "--replay", pass2, "--lockstep", "--record", out_log});

  std::map<int64_t, Xy> truth;  // pass 2 ground truth by capture time
  std::map<int64_t, place_match_t> matches;
  std::map<int64_t, int> cameras_of_frame;
  runtime::LogEvent ev;
  for (runtime::LogReader r(out_log); r.Next(&ev);) {
    const int n = static_cast<int>(ev.data.size());
    if (ev.channel == "GROUND_TRUTH") {
      ground_truth_t g;
      REQUIRE(g.decode(ev.data.data(), 0, n) > 0);
      truth[g.utime] = PlanarFromKitti(g.t_world_cam);
    } else if (ev.channel == "CAMERA_PANO") {
      pano_frame_t f;
      REQUIRE(f.decode(ev.data.data(), 0, n) > 0);
      cameras_of_frame[f.utime] = f.num_cameras;
    } else if (ev.channel == "PLACE_MATCH") {
      place_match_t m;
      REQUIRE(m.decode(ev.data.data(), 0, n) > 0);
      matches[m.utime] = m;
    }
  }
  REQUIRE(cameras_of_frame.size() == 40);
  for (const auto& [utime, cams] : cameras_of_frame) CHECK(cams == 6);
  // Every six-camera frame got its PLACE_MATCH (a frame the database could not take would be
  // counted as bad and publish nothing).
  REQUIRE(matches.size() == cameras_of_frame.size());

  // Error bound from the data: a query is the same place as its nearest node, and one node
  // farther along is still within one node gap of it. The query's own distance to its nearest
  // node contains the eye's 0.537 m lateral offset.
  int within = 0, confident = 0;
  for (const auto& [utime, m] : matches) {
    REQUIRE(truth.count(utime) == 1);
    const Xy q = truth[utime];
    double nearest = 1e300;
    for (const auto& n : nodes) nearest = std::min(nearest, Dist(n, q));
    const double err = Dist({m.x, m.y}, q);
    if (err <= nearest + max_gap_m) ++within;
    if (m.confident) ++confident;
  }
  INFO("within bound " << within << " of " << matches.size() << ", confident " << confident << ", node gap "
                       << max_gap_m << " m");
  // Paper A's matcher on a 6-camera head: the large majority of queries at the right place.
  CHECK(within >= static_cast<int>(matches.size() * 9 / 10));
  // With eq. (3) fitted on the mapping drive, a repeat of the same route passes the confidence test.
  CHECK(confident >= static_cast<int>(matches.size() * 9 / 10));

  // Each of the six cameras carries place information on its own: camera c's descriptor alone
  // (L1 nearest node) is within the same bound for most frames of the second pass.
  const camera::Rig rig = camera::OpenRig(rig2);
  placerec::DirdExtractor dird(db.dird());
  std::vector<uint8_t> d(static_cast<size_t>(db.descriptor_bytes()));
  for (int c = 0; c < 6; ++c) {
    int near = 0;
    for (size_t i = 0; i < rig.size(); ++i) {
      dird.Compute(cv::imread(rig.images[static_cast<size_t>(c)][i], cv::IMREAD_GRAYSCALE), cv::Mat(), d.data());
      size_t best = 0;
      uint32_t best_d = UINT32_MAX;
      for (size_t k = 0; k < db.size(); ++k) {
        const uint32_t l1 = placerec::L1Distance(d.data(), db.Descriptor(k, c), static_cast<size_t>(db.descriptor_bytes()));
        if (l1 < best_d) best_d = l1, best = k;
      }
      const auto& p = rig.poses[i];
      const Xy q{p(2, 3), -p(0, 3)};
      double nearest = 1e300;
      for (const auto& n : nodes) nearest = std::min(nearest, Dist(n, q));
      if (Dist(nodes[best], q) <= nearest + max_gap_m) ++near;
    }
    INFO("camera " << c << ": " << near << " of " << rig.size() << " frames near on its own");
    CHECK(near >= static_cast<int>(rig.size()) / 2);
  }
}
