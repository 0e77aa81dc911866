// The saved map round-trips through the feature CSV (map::WriteFeatureCsv -> map::ReadFeatureCsv),
// and malformed files are rejected with file:line.
#include <cmath>
#include <fstream>
#include <random>

#include <catch2/catch.hpp>

#include "map_out.hpp"
#include "maploc/common/build_paths.hpp"
#include "maploc/common/error.hpp"
#include "maploc/map/features.hpp"

using namespace maploc;

namespace {

std::string TempPath(const std::string& name) { return std::string(MAPLOC_BINARY_DIR) + "/tests/" + name; }

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
}

// 9 decimals of a degree: each coordinate is off by at most 0.5e-9 deg, i.e. at most
// 0.5e-9 * pi / 180 * 6399594 m (the largest meridian radius of curvature of WGS84, which bounds
// the east-west radius too) = 5.6e-5 m per axis; Reverse and Forward each add < 1e-6 m within
// 10 km of the origin (map::Projection). The bound is the L1 sum of these.
constexpr double kPrintedPrecisionM = 2 * 0.5e-9 * M_PI / 180.0 * 6399594.0 + 2e-6;

}  // namespace

TEST_CASE("a saved feature map round-trips within the CSV's printed precision", "[graph][enrich][csv]") {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> pos(-10000.0, 10000.0), sd(0.05, 3.0), rho(-0.9, 0.9), width(0.05, 1.0);
  for (const map::ProjectionKind kind : {map::ProjectionKind::kLocalCartesian, map::ProjectionKind::kUtm}) {
    map::ProjectionParams pp;
    pp.kind = kind;
    const map::Projection proj = map::Projection::Create(pp, map::LatLon{48.98, 8.39});
    std::vector<MapFeature> in;
    std::vector<std::string> source;
    for (int i = 0; i < 300; ++i) {
      MapFeature f;
      f.id = 1000 + 3 * i;
      f.kind = i % 2 ? "landmark=pole" : "natural=tree";
      f.p_map = {pos(rng), pos(rng) * 0.7};  // within 10 km of the origin
      const double sx = sd(rng), sy = sd(rng), r = rho(rng);
      f.cov_m2 << sx * sx, r * sx * sy, r * sx * sy, sy * sy;
      f.width_m = i % 3 ? width(rng) : -1.0;
      in.push_back(f);
      source.push_back(i % 3 ? "graph" : "map");
    }
    const std::string path = TempPath("enriched_roundtrip.csv");
    map::WriteFeatureCsv(path, in, proj, {"simulated: a test map", "second comment"}, source);
    const std::vector<MapFeature> out = map::ReadFeatureCsv(path, proj, 9.0);
    REQUIRE(out.size() == in.size());
    double worst = 0;
    for (size_t i = 0; i < in.size(); ++i) {
      CHECK(out[i].id == in[i].id);
      CHECK(out[i].kind == in[i].kind);
      worst = std::max(worst, (out[i].p_map - in[i].p_map).cwiseAbs().sum());
      // Covariance and width are written as the shortest decimal that reads back exactly.
      CHECK(out[i].cov_m2 == in[i].cov_m2);
      CHECK(out[i].width_m == in[i].width_m);
    }
    INFO(map::ToString(kind) << ": worst position difference " << worst << " m");
    CHECK(worst <= kPrintedPrecisionM);
    std::ifstream f(path);
    std::string header, comment, row;
    std::getline(f, header);
    std::getline(f, comment);
    CHECK(header == "id,kind,lat_deg,lon_deg,sxx_m2,sxy_m2,syy_m2,width_m,source");
    CHECK(comment == "# simulated: a test map");
    std::getline(f, row);
    std::getline(f, row);
    CHECK(row.substr(row.rfind(',') + 1) == "map");  // provenance column of the first feature
  }
}

TEST_CASE("malformed feature CSVs are rejected with file:line", "[graph][enrich][csv]") {
  const map::Projection proj = map::Projection::Create(map::ProjectionParams{}, map::LatLon{48.98, 8.39});
  const std::string h = "id,kind,lat_deg,lon_deg,sxx_m2,sxy_m2,syy_m2,width_m,source\n# comment\n";
  const std::string ok = "1,natural=tree,48.98,8.39,0.09,0,0.09,0.3,map\n";
  const std::string p = TempPath("enriched_bad.csv");
  WriteText(p, h + ok + "2,natural=tree,48.98,x8.39,0.09,0,0.09,,graph\n");
  REQUIRE_THROWS_WITH(map::ReadFeatureCsv(p, proj, 1.0), Catch::Contains(p + ":4:") && Catch::Contains("lon_deg"));
  WriteText(p, h + ok + "2,natural=tree,48.98,8.39,0.09,0.2,0.09,,graph\n");
  REQUIRE_THROWS_WITH(map::ReadFeatureCsv(p, proj, 1.0), Catch::Contains(p + ":4:") && Catch::Contains("positive definite"));
  WriteText(p, h + ok + "2,natural=tree,48.98\n");
  REQUIRE_THROWS_WITH(map::ReadFeatureCsv(p, proj, 1.0), Catch::Contains(p + ":4:") && Catch::Contains("missing column"));
  WriteText(p, h + "3,natural=tree,48.98,8.39,0.09,0,0.09,wide,map\n");
  REQUIRE_THROWS_WITH(map::ReadFeatureCsv(p, proj, 1.0), Catch::Contains(p + ":3:") && Catch::Contains("width_m"));
  WriteText(p, "id,kind,lat,lon\n" + ok);
  REQUIRE_THROWS_WITH(map::ReadFeatureCsv(p, proj, 1.0), Catch::Contains(p + ":1:"));
  // The writer refuses what the reader could not split, and names the file it cannot write.
  MapFeature f;
  f.kind = "a,b";
  REQUIRE_THROWS_WITH(map::WriteFeatureCsv(p, {f}, proj, {}), Catch::Contains(p) && Catch::Contains("comma"));
  REQUIRE_THROWS_WITH(map::WriteFeatureCsv("/nonexistent/dir/m.csv", {}, proj, {}),
                      Catch::Contains("/nonexistent/dir/m.csv"));
}

TEST_CASE("WriteEnrichedMap writes the merge with its provenance and reads back", "[graph][enrich][csv]") {
  const map::Projection proj = map::Projection::Create(map::ProjectionParams{}, map::LatLon{48.98, 8.39});
  const std::string given_path = TempPath("enriched_given.csv");
  WriteText(given_path, "id,kind,x_m,y_m,sxx_m2,sxy_m2,syy_m2\n# simulated roadside features, test\n");
  MapFeature g;
  g.id = 4;
  g.kind = "natural=tree";
  g.p_map = {10, 2};
  g.cov_m2 = Eigen::Matrix2d::Identity() * 0.09;
  graph::LandmarkEstimate matched, fresh;
  matched.track_id = 1;
  matched.feature_id = 4;
  matched.p_map = {10.2, 2.1};
  matched.cov = Eigen::Matrix2d::Identity() * 0.04;
  fresh.track_id = 2;
  fresh.p_map = {40, -3};
  fresh.cov = Eigen::Matrix2d::Identity() * 0.25;
  fresh.class_id = 2;
  graph::EnrichParams ep;
  const std::string out = TempPath("enriched_out.csv");
  const graph::EnrichSummary s =
      graph::WriteEnrichedMap(out, {g}, given_path, {matched, fresh}, ep, proj, "drive 1 of a test");
  CHECK(s.matched == 1);
  CHECK(s.added == 1);
  const std::vector<MapFeature> back = map::ReadFeatureCsv(out, proj, 9.0);
  REQUIRE(back.size() == 2);
  CHECK((back[0].p_map - matched.p_map).cwiseAbs().sum() <= kPrintedPrecisionM);
  CHECK(back[0].cov_m2(0, 0) == Approx(0.04 + ep.min_sigma_m * ep.min_sigma_m).epsilon(1e-12));
  CHECK((back[1].p_map - fresh.p_map).cwiseAbs().sum() <= kPrintedPrecisionM);
  CHECK(back[1].id == 5);
  CHECK(back[1].kind == "landmark=pole");
  std::ifstream f(out);
  std::string line, text;
  while (std::getline(f, line)) text += line + "\n";
  CHECK(text.find("# simulated: enriched from " + given_path) != std::string::npos);  // the flag travels
  CHECK(text.find("# drive 1 of a test\n") != std::string::npos);
  CHECK(text.find(",map+graph\n") != std::string::npos);
  CHECK(text.find(",graph\n") != std::string::npos);
}
