#include "maploc/map/projection.hpp"

#include <cmath>
#include <sstream>

#include <GeographicLib/Constants.hpp>
#include <GeographicLib/LocalCartesian.hpp>
#include <GeographicLib/TransverseMercator.hpp>
#include <GeographicLib/UTMUPS.hpp>

#include "maploc/common/error.hpp"

namespace maploc::map {

struct Projection::Impl {
  GeographicLib::LocalCartesian local;
};

bool IsValidLatLon(const LatLon& ll) {
  return std::isfinite(ll.lat_deg) && std::isfinite(ll.lon_deg) && ll.lat_deg >= -90.0 &&
         ll.lat_deg <= 90.0 && ll.lon_deg >= -180.0 && ll.lon_deg <= 180.0;
}

std::string ToString(ProjectionKind kind) {
  return kind == ProjectionKind::kUtm ? "utm" : "local_cartesian";
}

ProjectionKind ParseProjectionKind(const std::string& name) {
  if (name == "utm") return ProjectionKind::kUtm;
  if (name == "local_cartesian") return ProjectionKind::kLocalCartesian;
  throw Error("projection kind '" + name + "' is unknown (expected 'local_cartesian' or 'utm')");
}

bool ProjectionParams::Validate(std::string* error) const {
  std::ostringstream e;
  if (!auto_origin && !IsValidLatLon({origin_lat_deg, origin_lon_deg}))
    e << "projection.origin_lat_deg/origin_lon_deg = " << origin_lat_deg << ", " << origin_lon_deg
      << " out of range (expected [-90, 90] x [-180, 180]); ";
  if (utm_zone < 0 || utm_zone > 60) e << "projection.utm_zone = " << utm_zone << " (expected 0..60); ";
  if (kind == ProjectionKind::kUtm && !auto_origin && std::abs(origin_lat_deg) > 84.0)
    e << "projection: UTM is defined for |lat| <= 84 deg (origin " << origin_lat_deg << "); ";
  if (error) *error = e.str();
  return e.str().empty();
}

Projection::Projection() : impl_(std::make_shared<Impl>(Impl{GeographicLib::LocalCartesian(0, 0, 0)})) {}

Projection Projection::Create(const ProjectionParams& params, const LatLon& automatic_origin) {
  std::string why;
  if (!params.Validate(&why)) throw Error(why);
  Projection p;
  p.kind_ = params.kind;
  p.origin_ = params.auto_origin ? automatic_origin : LatLon{params.origin_lat_deg, params.origin_lon_deg};
  if (!IsValidLatLon(p.origin_))
    throw Error("projection origin " + std::to_string(p.origin_.lat_deg) + ", " +
                std::to_string(p.origin_.lon_deg) + " is not a valid WGS84 lat/lon");
  p.impl_ = std::make_shared<Impl>(Impl{GeographicLib::LocalCartesian(p.origin_.lat_deg, p.origin_.lon_deg, 0.0)});
  if (p.kind_ == ProjectionKind::kUtm) {
    if (std::abs(p.origin_.lat_deg) > 84.0)
      throw Error("projection: UTM is defined for |lat| <= 84 deg, origin is at " +
                  std::to_string(p.origin_.lat_deg));
    p.utm_zone_ = params.utm_zone > 0 ? params.utm_zone
                                      : GeographicLib::UTMUPS::StandardZone(p.origin_.lat_deg, p.origin_.lon_deg);
    p.utm_north_ = p.origin_.lat_deg >= 0.0;
    int zone = 0;
    bool northp = true;
    double gamma, k;
    GeographicLib::UTMUPS::Forward(p.origin_.lat_deg, p.origin_.lon_deg, zone, northp,
                                   p.origin_easting_m_, p.origin_northing_m_, gamma, k, p.utm_zone_);
    // Keep the hemisphere of the origin: a map crossing the equator stays continuous.
    if (northp != p.utm_north_) p.origin_northing_m_ += northp ? -10e6 : 10e6;
  }
  return p;
}

Eigen::Vector2d Projection::Forward(const LatLon& ll) const {
  if (!IsValidLatLon(ll))
    throw Error("coordinate lat " + std::to_string(ll.lat_deg) + ", lon " + std::to_string(ll.lon_deg) +
                " out of range (expected lat in [-90, 90], lon in [-180, 180])");
  if (kind_ == ProjectionKind::kUtm) {
    int zone = 0;
    bool northp = true;
    double e, n, gamma, k;
    GeographicLib::UTMUPS::Forward(ll.lat_deg, ll.lon_deg, zone, northp, e, n, gamma, k, utm_zone_);
    if (northp != utm_north_) n += northp ? 10e6 : -10e6;  // one continuous northing
    return {e - origin_easting_m_, n - origin_northing_m_};
  }
  double x, y, z;
  impl_->local.Forward(ll.lat_deg, ll.lon_deg, 0.0, x, y, z);
  return {x, y};
}

LatLon Projection::Reverse(const Eigen::Vector2d& p_map) const {
  LatLon ll;
  if (kind_ == ProjectionKind::kUtm) {
    double e = p_map.x() + origin_easting_m_, n = p_map.y() + origin_northing_m_;
    bool northp = utm_north_;
    if (n < 0.0 && northp) { n += 10e6; northp = false; }
    else if (n >= 10e6 && !northp) { n -= 10e6; northp = true; }
    GeographicLib::UTMUPS::Reverse(utm_zone_, northp, e, n, ll.lat_deg, ll.lon_deg);
    return ll;
  }
  // Forward drops the ENU up component of a point at ellipsoid height 0 (the tangent plane lies
  // above the ellipsoid by ~d^2 / 2R). Reversing with up = 0 would mis-place the point by
  // ~(d^2/2R) * d/R; one fixed-point step on the up component makes the round trip exact.
  double h;
  double z = -p_map.squaredNorm() / (2.0 * GeographicLib::Constants::WGS84_a());
  for (int i = 0; i < 3; ++i) {
    impl_->local.Reverse(p_map.x(), p_map.y(), z, ll.lat_deg, ll.lon_deg, h);
    double x, y, z0;
    impl_->local.Forward(ll.lat_deg, ll.lon_deg, 0.0, x, y, z0);
    z = z0;
  }
  impl_->local.Reverse(p_map.x(), p_map.y(), z, ll.lat_deg, ll.lon_deg, h);
  return ll;
}

double Projection::MeridianConvergenceRad(const LatLon& ll) const {
  if (kind_ == ProjectionKind::kUtm) {
    int zone = 0;
    bool northp = true;
    double e, n, gamma, k;
    GeographicLib::UTMUPS::Forward(ll.lat_deg, ll.lon_deg, zone, northp, e, n, gamma, k, utm_zone_);
    // GeographicLib's gamma is the bearing of grid north measured clockwise from true north; the
    // CCW angle from grid +y to true north is then +gamma.
    return gamma * M_PI / 180.0;
  }
  // ENU tangent plane: true north at ll deviates from +y by the change in the east vector,
  // ~ dlon * sin(lat0) for small distances.
  const Eigen::Vector2d p = Forward(ll);
  LatLon north = ll;
  north.lat_deg += 1e-5;
  const Eigen::Vector2d q = Forward(north) - p;
  return std::atan2(-q.x(), q.y());
}

std::string Projection::Describe() const {
  std::ostringstream s;
  s.precision(9);
  if (kind_ == ProjectionKind::kUtm)
    s << "utm zone " << utm_zone_ << (utm_north_ ? "N" : "S") << ", ";
  else
    s << "local_cartesian, ";
  s << "origin " << origin_.lat_deg << "," << origin_.lon_deg;
  return s.str();
}

}  // namespace maploc::map
