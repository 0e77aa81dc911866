#pragma once
// WGS84 <-> map frame. The map frame is planar, metric, x east, y north [m], with its origin at
// a configured or automatic geographic point (so float grids keep sub-millimetre precision).
//  - kLocalCartesian: GeographicLib::LocalCartesian (ENU tangent plane at the origin, height 0);
//    x/y are true east/north at the origin. Default.
//  - kUtm: GeographicLib::UTMUPS easting/northing minus the origin's easting/northing, in one
//    fixed zone. y is grid north, which differs from true north by the meridian convergence
//    (about -0.45 deg in Karlsruhe, zone 32); MeridianConvergenceRad() gives it.
// Never Web Mercator metres (their scale is 1/cos(lat), algorithms.md §3.1).
#include <memory>
#include <string>

#include <Eigen/Core>

#include "maploc/common/params.hpp"

namespace maploc::map {

struct LatLon {
  double lat_deg = 0.0;  // WGS84 latitude [deg], [-90, 90]
  double lon_deg = 0.0;  // WGS84 longitude [deg], [-180, 180]
};

/// True when lat/lon are finite and inside [-90, 90] x [-180, 180].
bool IsValidLatLon(const LatLon& ll);

enum class ProjectionKind { kLocalCartesian, kUtm };
std::string ToString(ProjectionKind kind);
/// "local_cartesian" | "utm"; throws maploc::Error naming the accepted values.
ProjectionKind ParseProjectionKind(const std::string& name);
inline params::Choices<ProjectionKind> ProjectionKindChoices() {
  return {{"local_cartesian", ProjectionKind::kLocalCartesian}, {"utm", ProjectionKind::kUtm}};
}

struct ProjectionParams {
  ProjectionKind kind = ProjectionKind::kLocalCartesian;
  bool auto_origin = true;     // origin = centre of the OSM extract's node bounding box
  double origin_lat_deg = 0.0;  // used when auto_origin == false [deg]
  double origin_lon_deg = 0.0;  // used when auto_origin == false [deg]
  int utm_zone = 0;             // kUtm: 0 = zone of the origin, 1..60 forces a zone [-]
  bool Validate(std::string* error) const;

  template <typename A>
  void Serialize(A* a) {
    a->VisitEnum("kind", &kind, ProjectionKindChoices(), "map frame: ENU tangent plane or UTM minus the origin");
    a->Visit("auto_origin", &auto_origin, "-", "origin = centre of the OSM extract's node bounding box");
    a->Visit("origin_lat_deg", &origin_lat_deg, "deg", "origin latitude when auto_origin is false",
             params::Between(-90, 90));
    a->Visit("origin_lon_deg", &origin_lon_deg, "deg", "origin longitude when auto_origin is false",
             params::Between(-180, 180));
    a->Visit("utm_zone", &utm_zone, "-", "UTM zone; 0 = the zone of the origin", params::Between(0, 60));
  }
};

class Projection {
 public:
  Projection();  // local Cartesian at (0, 0); use Create() for a real one
  /// Builds the projection; `automatic_origin` is used when params.auto_origin. Throws
  /// maploc::Error on invalid parameters / origin.
  static Projection Create(const ProjectionParams& params, const LatLon& automatic_origin);

  /// lat/lon -> p_map [m]. Throws maploc::Error for an invalid lat/lon (configure-time use).
  Eigen::Vector2d Forward(const LatLon& ll) const;
  /// p_map [m] -> lat/lon (inverse of Forward to < 1e-6 m within 10 km of the origin).
  LatLon Reverse(const Eigen::Vector2d& p_map) const;
  /// Angle [rad, CCW] from the map +y axis to true north at ll (0 for kLocalCartesian at the
  /// origin; the UTM meridian convergence for kUtm). Headings CCW from east:
  /// heading_true = heading_map - MeridianConvergenceRad.
  double MeridianConvergenceRad(const LatLon& ll) const;

  ProjectionKind kind() const { return kind_; }
  const LatLon& origin() const { return origin_; }
  int utm_zone() const { return utm_zone_; }  // 0 for kLocalCartesian
  std::string Describe() const;                 // e.g. "utm zone 32N, origin 49.01,8.40"

 private:
  struct Impl;
  ProjectionKind kind_ = ProjectionKind::kLocalCartesian;
  LatLon origin_;
  int utm_zone_ = 0;
  bool utm_north_ = true;
  double origin_easting_m_ = 0.0, origin_northing_m_ = 0.0;
  std::shared_ptr<const Impl> impl_;  // GeographicLib objects (immutable, shared by copies)
};

}  // namespace maploc::map
