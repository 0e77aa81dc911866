#include <cmath>
#include <random>

#include <catch2/catch.hpp>

#include "maploc/common/error.hpp"
#include "maploc/map/projection.hpp"

using maploc::map::LatLon;
using maploc::map::Projection;
using maploc::map::ProjectionKind;
using maploc::map::ProjectionParams;

namespace {
Projection Make(ProjectionKind kind, double lat, double lon, int zone = 0) {
  ProjectionParams p;
  p.kind = kind;
  p.auto_origin = false;
  p.origin_lat_deg = lat;
  p.origin_lon_deg = lon;
  p.utm_zone = zone;
  return Projection::Create(p, {});
}
}  // namespace

TEST_CASE("projection round trips within 10 km for both kinds", "[map][projection]") {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> lat0(-70, 70), lon0(-179, 179), off(-10000, 10000);
  for (ProjectionKind kind : {ProjectionKind::kLocalCartesian, ProjectionKind::kUtm}) {
    for (int i = 0; i < 200; ++i) {
      const Projection p = Make(kind, lat0(rng), lon0(rng));
      const Eigen::Vector2d q(off(rng), off(rng));
      const LatLon ll = p.Reverse(q);
      const Eigen::Vector2d back = p.Forward(ll);
      // 1e-6 m: far below anything a map needs, far above double rounding at 1e4 m (1e-12).
      REQUIRE((back - q).norm() < 1e-6);
      const LatLon ll2 = p.Reverse(p.Forward(ll));
      REQUIRE(std::abs(ll2.lat_deg - ll.lat_deg) < 1e-11);
      REQUIRE(std::abs(ll2.lon_deg - ll.lon_deg) < 1e-11);
    }
  }
}

TEST_CASE("UTM matches known points computed independently with PROJ cs2cs", "[map][projection]") {
  // Values from `cs2cs +proj=longlat +datum=WGS84 +to +proj=utm +zone=Z`: 33.3N 44.4E (the
  // GeoConvert manual's example, 38n 444140.54 3684706.36), 45N on zone 32's central meridian
  // (k0 * meridian arc = 0.9996 * 4984944.378 m), and a point in Karlsruhe.
  struct Known { double lat, lon; int zone; double e, n; };
  const Known known[] = {{33.3, 44.4, 38, 444140.545, 3684706.356},
                         {45.0, 9.0, 32, 500000.000, 4982950.400},
                         {49.0, 8.4, 32, 456114.596, 5427629.204}};
  for (const Known& k : known) {
    // origin on the equator at the zone's central meridian -> map = (E - 500000, N)
    const Projection p = Make(ProjectionKind::kUtm, 0.0, -183.0 + 6.0 * k.zone, k.zone);
    const Eigen::Vector2d xy = p.Forward({k.lat, k.lon});
    CHECK(xy.x() + 500000.0 == Approx(k.e).margin(0.005));
    CHECK(xy.y() == Approx(k.n).margin(0.005));
  }
}

TEST_CASE("local Cartesian: metres per degree match the WGS84 radii of curvature", "[map][projection]") {
  const double lat = 49.0, a = 6378137.0, f = 1 / 298.257223563, e2 = f * (2 - f);
  const double s = std::sin(lat * M_PI / 180);
  const double M = a * (1 - e2) / std::pow(1 - e2 * s * s, 1.5);  // meridional radius
  const double N = a / std::sqrt(1 - e2 * s * s);                 // prime vertical radius
  const Projection p = Make(ProjectionKind::kLocalCartesian, lat, 8.4);
  const double d = 1e-3;  // deg, ~100 m: curvature corrections are < 1 mm here
  const Eigen::Vector2d north = p.Forward({lat + d, 8.4});
  const Eigen::Vector2d east = p.Forward({lat, 8.4 + d});
  CHECK(north.x() == Approx(0.0).margin(1e-6));
  CHECK(north.y() == Approx(M * d * M_PI / 180).margin(1e-3));
  CHECK(east.x() == Approx(N * std::cos(lat * M_PI / 180) * d * M_PI / 180).margin(1e-3));
  CHECK(std::abs(east.y()) < 1e-3);
}

TEST_CASE("UTM meridian convergence in Karlsruhe is dlon sin(lat)", "[map][projection]") {
  const Projection p = Make(ProjectionKind::kUtm, 49.0, 8.4);
  // first-order formula gamma = dlon * sin(lat); higher terms ~ dlon^3, < 1e-4 deg here
  const double expected_deg = (8.4 - 9.0) * std::sin(49.0 * M_PI / 180);
  CHECK(p.MeridianConvergenceRad({49.0, 8.4}) * 180 / M_PI == Approx(expected_deg).margin(1e-3));
  CHECK(p.utm_zone() == 32);
  // a step due north on the ellipsoid has map heading pi/2 + convergence
  for (ProjectionKind kind : {ProjectionKind::kUtm, ProjectionKind::kLocalCartesian}) {
    const Projection q = Make(kind, 49.0, 8.4);
    const LatLon a{49.01, 8.38};
    const Eigen::Vector2d d = q.Forward({a.lat_deg + 1e-4, a.lon_deg}) - q.Forward(a);
    CHECK(std::atan2(d.y(), d.x()) - q.MeridianConvergenceRad(a) == Approx(M_PI / 2).margin(1e-6));
  }
}

TEST_CASE("projection rejects out-of-range coordinates and parameters", "[map][projection]") {
  const Projection p = Make(ProjectionKind::kLocalCartesian, 49.0, 8.4);
  REQUIRE_THROWS_AS(p.Forward({91.0, 8.0}), maploc::Error);
  REQUIRE_THROWS_AS(p.Forward({49.0, 181.0}), maploc::Error);
  REQUIRE_THROWS_AS(p.Forward({NAN, 8.0}), maploc::Error);
  REQUIRE_THROWS_WITH(Make(ProjectionKind::kUtm, 49.0, 8.4, 61), Catch::Contains("utm_zone"));
  REQUIRE_THROWS_WITH(Make(ProjectionKind::kLocalCartesian, 95.0, 8.4), Catch::Contains("out of range"));
  REQUIRE_THROWS_WITH(maploc::map::ParseProjectionKind("mercator"), Catch::Contains("local_cartesian"));
}
