#include <fstream>

#include <catch2/catch.hpp>
#include <osmium/io/any_input.hpp>
#include <osmium/io/any_output.hpp>

#include "maploc/common/error.hpp"
#include "maploc/map/map.hpp"
#include "maploc/common/build_paths.hpp"

using namespace maploc::map;

namespace {
const std::string kKitti06 = std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06/kitti_06.osm";

std::string TempFile(const std::string& name, const std::string& text) {
  const std::string path = std::string(MAPLOC_BINARY_DIR) + "/map_test_" + name;
  std::ofstream(path) << text;
  return path;
}

std::string Osm(const std::string& body) {
  return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<osm version=\"0.6\" generator=\"test\">\n" + body + "</osm>\n";
}

const char* kNodes =
    "  <node id=\"1\" lat=\"49.0\" lon=\"8.4\"/>\n"
    "  <node id=\"2\" lat=\"49.001\" lon=\"8.4\"/>\n"
    "  <node id=\"3\" lat=\"49.001\" lon=\"8.401\"/>\n"
    "  <node id=\"4\" lat=\"49.0005\" lon=\"8.4005\"><tag k=\"highway\" v=\"street_lamp\"/></node>\n"
    "  <node id=\"5\" lat=\"49.0006\" lon=\"8.4006\"><tag k=\"traffic_sign\" v=\"DE:205\"/></node>\n";
}  // namespace

TEST_CASE("kitti_06 extract: node, way and drivable-way counts of the data README", "[map][osm]") {
  // README table: kitti_06 has 801 nodes, 193 ways, 113 drivable ways; all refs resolve.
  const OsmExtract ex = LoadOsm(kKitti06, OsmParams{});
  CHECK(ex.num_nodes == 801);
  CHECK(ex.num_ways == 193);
  CHECK(ex.ways.size() == 113);
  CHECK(ex.num_missing_node_refs == 0);
  // README: traffic_signals in kitti_06: 8
  size_t signals = 0;
  for (const auto& f : ex.features) signals += f.kind == "highway=traffic_signals";
  CHECK(signals == 8);
}

TEST_CASE("PBF and XML of the same extract give the same network", "[map][osm]") {
  const std::string pbf = std::string(MAPLOC_BINARY_DIR) + "/map_test_kitti_06.osm.pbf";
  {
    osmium::io::Reader reader(kKitti06);
    osmium::io::Writer writer(pbf, osmium::io::overwrite::allow);
    while (osmium::memory::Buffer buffer = reader.read()) writer(std::move(buffer));
    writer.close();
    reader.close();
  }
  MapParams params;
  params.raster.resolution_m = 2.0;  // the raster is not what this test is about
  const Map a = Map::Compile(kKitti06, params);
  const Map b = Map::Compile(pbf, params);
  REQUIRE(a.roads().segments().size() == b.roads().segments().size());
  CHECK(a.roads().TotalLengthM() == Approx(b.roads().TotalLengthM()).epsilon(1e-9));  // PBF keeps 1e-7 deg
  CHECK(a.features().size() == b.features().size());
}

TEST_CASE("way tags: oneway, lanes, width and the half-width they imply", "[map][osm]") {
  const std::string path = TempFile("tags.osm", Osm(std::string(kNodes) +
      "  <way id=\"10\"><nd ref=\"1\"/><nd ref=\"2\"/><tag k=\"highway\" v=\"residential\"/><tag k=\"oneway\" v=\"yes\"/>"
      "<tag k=\"width\" v=\"7.5 m\"/></way>\n"
      "  <way id=\"11\"><nd ref=\"2\"/><nd ref=\"3\"/><tag k=\"highway\" v=\"primary\"/><tag k=\"oneway\" v=\"-1\"/>"
      "<tag k=\"lanes\" v=\"2\"/></way>\n"
      "  <way id=\"12\"><nd ref=\"3\"/><nd ref=\"1\"/><tag k=\"highway\" v=\"motorway\"/></way>\n"
      "  <way id=\"13\"><nd ref=\"1\"/><nd ref=\"3\"/><tag k=\"highway\" v=\"footway\"/></way>\n"
      "  <way id=\"14\"><nd ref=\"1\"/><nd ref=\"99\"/><nd ref=\"3\"/><tag k=\"highway\" v=\"service\"/></way>\n"));
  const OsmExtract ex = LoadOsm(path, OsmParams{});
  REQUIRE(ex.ways.size() == 3);  // footway dropped; way 14 split at the missing node into 1-node pieces
  CHECK(ex.num_missing_node_refs == 1);
  CHECK(ex.ways[0].oneway == Oneway::kForward);
  CHECK(ex.ways[0].half_width_m == Approx(3.75));
  CHECK(ex.ways[1].oneway == Oneway::kBackward);
  CHECK(ex.ways[1].half_width_m == Approx(3.0));  // 2 lanes x 3 m / 2
  CHECK(ex.ways[2].oneway == Oneway::kForward);   // motorway default
  CHECK(ex.ways[2].half_width_m == Approx(OsmParams{}.default_half_width_m));
  REQUIRE(ex.features.size() == 2);
  CHECK(ex.features[1].kind == "traffic_sign=DE:205");
}

TEST_CASE("malformed, empty and out-of-range OSM give clear errors", "[map][osm][errors]") {
  const std::string truncated = TempFile("bad.osm", Osm(kNodes).substr(0, 200));
  REQUIRE_THROWS_WITH(LoadOsm(truncated, OsmParams{}), Catch::Contains(truncated) && Catch::Contains("line"));
  const std::string empty_file = TempFile("empty.osm", "");
  REQUIRE_THROWS_WITH(LoadOsm(empty_file, OsmParams{}), Catch::Contains("empty"));
  const std::string no_roads = TempFile("noroads.osm", Osm(std::string(kNodes) +
      "  <way id=\"13\"><nd ref=\"1\"/><nd ref=\"3\"/><tag k=\"highway\" v=\"footway\"/></way>\n"));
  REQUIRE_THROWS_WITH(LoadOsm(no_roads, OsmParams{}), Catch::Contains("no drivable way"));
  const std::string nothing = TempFile("nothing.osm", Osm(""));
  REQUIRE_THROWS_WITH(LoadOsm(nothing, OsmParams{}), Catch::Contains("no drivable way"));
  const std::string far = TempFile("range.osm", Osm("  <node id=\"1\" lat=\"95.0\" lon=\"8.4\"/>\n"));
  REQUIRE_THROWS_WITH(LoadOsm(far, OsmParams{}), Catch::Contains("node 1") && Catch::Contains("out of range"));
  const std::string lon = TempFile("range2.osm", Osm("  <node id=\"7\" lat=\"49.0\" lon=\"-190.0\"/>\n"));
  REQUIRE_THROWS_WITH(LoadOsm(lon, OsmParams{}), Catch::Contains("out of range"));
  REQUIRE_THROWS_WITH(LoadOsm("/nonexistent/x.osm", OsmParams{}), Catch::Contains("cannot open"));
  const std::string garbage = TempFile("garbage.osm.pbf", "this is not a pbf file at all");
  REQUIRE_THROWS_AS(LoadOsm(garbage, OsmParams{}), maploc::Error);
}

TEST_CASE("config: unknown highway values and malformed tags are errors", "[map][osm][config]") {
  OsmParams p;
  p.drivable_highways = {"residential", "residental"};
  std::string why;
  REQUIRE_FALSE(p.Validate(&why));
  CHECK_THAT(why, Catch::Contains("residental"));
  p = OsmParams{};
  p.feature_tags = {"natural"};
  REQUIRE_FALSE(p.Validate(&why));
  CHECK_THAT(why, Catch::Contains("key=value"));

}

TEST_CASE("bundled KITTI 06 GPS fixes lie near the drivable roads and on their Path-Map", "[map][osm][real]") {
  const Map map = Map::Compile(kKitti06, MapParams{});
  const std::string gps = std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06/gps.csv";
  const auto fixes = ReadTrack(gps);
  REQUIRE(fixes.size() == 40);
  const PathMap path = PathMap::FromTrackFile(gps, map.projection(), PathMapParams{});
  const double res = map.distance().resolution_m();
  for (const LatLon& ll : fixes) {
    const Eigen::Vector2d p = map.projection().Forward(ll);
    const double d = map.roads().NearestSegment(p).distance_m;
    // the data README: every seq-06 fix is within 8.56 m of a drivable centre-line
    REQUIRE(d <= 8.56 + 0.01);
    // raster bound of the random-map test: res (1/4 + sqrt 2) + res / sqrt 2
    REQUIRE(std::abs(map.distance().Distance(p.x(), p.y()) - d) <= res * (0.25 + 1.5 * std::sqrt(2.0)));
    // the fixes are vertices of the path polyline (resampling only cuts corners by < spacing)
    REQUIRE(path.NearestSegment(p).distance_m < path.params().node_spacing_m);
  }
}
