#include <filesystem>
#include <fstream>

#include <catch2/catch.hpp>

#include "maploc/common/error.hpp"
#include "maploc/common/kitti.hpp"
#include "maploc/common/build_paths.hpp"

namespace fs = std::filesystem;

namespace {
std::string WriteTemp(const std::string& name, const std::string& text) {
  const fs::path p = fs::temp_directory_path() / ("maploc_kitti_test_" + name);
  std::ofstream(p) << text;
  return p.string();
}
}  // namespace

TEST_CASE("bundled KITTI calibration gives the published baseline", "[kitti]") {
  const auto c = maploc::kitti::ReadCalibration(std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06/calib.txt");
  // KITTI's stereo baseline is 0.54 m (Geiger et al. 2012); P1(0,3) = -fx * b.
  REQUIRE(c.baseline_m == Approx(0.537).margin(0.01));
  REQUIRE(c.fx == Approx(707.0912));
}

TEST_CASE("bad KITTI files give errors naming file and line", "[kitti]") {
  const auto short_row = WriteTemp("calib_short.txt", "P0: 1 2 3\nP1: 1 0 0 -1 0 1 0 0 0 0 1 0\n");
  REQUIRE_THROWS_WITH(maploc::kitti::ReadCalibration(short_row), Catch::Contains("calib_short.txt:1") && Catch::Contains("expected 12"));
  REQUIRE_THROWS_WITH(maploc::kitti::ReadCalibration("/nonexistent/calib.txt"), Catch::Contains("cannot open"));
  const auto bad_time = WriteTemp("times_bad.txt", "0.0\n0.1\nabc\n");
  REQUIRE_THROWS_WITH(maploc::kitti::ReadTimes(bad_time), Catch::Contains("times_bad.txt:3") && Catch::Contains("not a number"));
  const auto back = WriteTemp("times_back.txt", "0.0\n0.2\n0.1\n");
  REQUIRE_THROWS_WITH(maploc::kitti::ReadTimes(back), Catch::Contains("back in time"));
  const auto gps = WriteTemp("gps_bad.csv", "frame,lat\n0,1\n");
  REQUIRE_THROWS_WITH(maploc::kitti::ReadGpsCsv(gps), Catch::Contains("no 'lat_deg' column"));
}
