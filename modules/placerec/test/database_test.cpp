#include <catch2/catch.hpp>

#include <cstdio>
#include <fstream>
#include <random>

#include "maploc/common/error.hpp"
#include "maploc/placerec/database.hpp"
#include "maploc/common/build_paths.hpp"

using namespace maploc::placerec;

namespace {

PlaceDatabase RandomDb(int cameras, int nodes, unsigned seed) {
  PlaceDatabase db(cameras, DirdParams());
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> u(0, 255);
  std::vector<uint8_t> d(static_cast<size_t>(cameras) * db.descriptor_bytes());
  for (int k = 0; k < nodes; ++k) {
    for (auto& v : d) v = uint8_t(u(rng));
    PlaceNode n;
    n.id = k;
    n.source_frame = 3 * k;
    n.x = 1.5 * k;
    n.y = -0.25 * k;
    n.heading_rad = 0.01 * k;
    n.on_road = k % 3 != 0;
    db.Add(n, d.data());
  }
  db.logistic()[0].d0 = 30000.5;
  db.logistic()[0].alpha = 1.0 / 3000;
  return db;
}

std::string ErrorOf(const std::string& bytes) {
  try {
    PlaceDatabase::Parse(bytes, "test.pdb");
  } catch (const maploc::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("Place database round trip through a file", "[placerec][database]") {
  for (int cameras : {1, 6}) {
    const PlaceDatabase db = RandomDb(cameras, 7, 1);
    const std::string path = std::string(MAPLOC_BINARY_DIR) + "/placerec_roundtrip_" + std::to_string(cameras) + ".pdb";
    db.Save(path);
    const PlaceDatabase back = PlaceDatabase::Load(path);
    std::remove(path.c_str());
    REQUIRE(back.size() == db.size());
    REQUIRE(back.num_cameras() == cameras);
    CHECK(back.descriptor_bytes() == 3456);
    CHECK(back.logistic()[0].d0 == 30000.5);
    CHECK(back.logistic()[0].alpha == 1.0 / 3000);
    for (size_t k = 0; k < db.size(); ++k) {
      CHECK(back.node(k).x == db.node(k).x);
      CHECK(back.node(k).y == db.node(k).y);
      CHECK(back.node(k).heading_rad == db.node(k).heading_rad);
      CHECK(back.node(k).on_road == db.node(k).on_road);
      CHECK(back.node(k).source_frame == db.node(k).source_frame);
      for (int c = 0; c < cameras; ++c)
        REQUIRE(std::equal(db.Descriptor(k, c), db.Descriptor(k, c) + 3456, back.Descriptor(k, c)));
    }
  }
}

TEST_CASE("Truncated database files are refused with a clear error", "[placerec][database]") {
  const std::string bytes = RandomDb(6, 3, 2).Serialise();
  for (size_t len : {size_t(0), size_t(5), size_t(30), size_t(100), bytes.size() / 2, bytes.size() - 1}) {
    INFO("length " << len);
    const std::string e = ErrorOf(bytes.substr(0, len));
    CHECK(e.find("test.pdb") != std::string::npos);
    CHECK(e.find("truncated") != std::string::npos);
  }
  CHECK(ErrorOf(bytes + "x").find("trailing") != std::string::npos);
}

TEST_CASE("Corrupted database files are refused with a clear error", "[placerec][database]") {
  const std::string good = RandomDb(1, 4, 3).Serialise();
  CHECK(ErrorOf(good).empty());
  std::string bad = good;
  bad[good.size() / 2] ^= 0x10;  // one bit in the descriptors
  CHECK(ErrorOf(bad).find("checksum") != std::string::npos);
  bad = good;
  bad[good.size() - 3] ^= 0x01;  // the checksum itself
  CHECK(ErrorOf(bad).find("checksum") != std::string::npos);
  bad = good;
  bad[0] = 'X';
  CHECK(ErrorOf(bad).find("magic") != std::string::npos);
  bad = good;
  bad[8] = 9;  // version
  CHECK(ErrorOf(bad).find("version") != std::string::npos);
  bad = good;
  bad[12] = 0;  // num_cameras = 0
  CHECK(ErrorOf(bad).find("num_cameras") != std::string::npos);
  CHECK_THROWS_WITH(PlaceDatabase::Load("/nonexistent/x.pdb"), Catch::Contains("/nonexistent/x.pdb"));
}
