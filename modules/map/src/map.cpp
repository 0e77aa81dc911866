#include "maploc/map/map.hpp"

#include <cstring>

#include "maploc/common/error.hpp"
#include "maploc/common/time.hpp"

namespace maploc::map {
namespace {

// FNV-1a, 64 bit: stable across platforms and runs (std::hash is not).
struct Fnv {
  uint64_t h = 1469598103934665603ull;
  void Bytes(const void* p, size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  }
  void Str(const std::string& s) { Bytes(s.data(), s.size()); Bytes("\0", 1); }
  template <typename T> void Pod(T v) { Bytes(&v, sizeof v); }
};

}  // namespace

bool MapParams::Validate(std::string* error) const {
  std::string a, b, c;
  const bool ok = projection.Validate(&a) & osm.Validate(&b) & raster.Validate(&c);
  std::string msg;
  for (const std::string* m : {&a, &b, &c})
    if (!m->empty()) msg += (msg.empty() ? "" : "; ") + *m;
  if (error) *error = msg;
  return ok;
}

uint64_t MapParams::Hash() const {
  Fnv f;
  f.Str("maploc-map-params-v1");
  f.Pod(static_cast<int>(projection.kind));
  f.Pod(projection.auto_origin);
  f.Pod(projection.origin_lat_deg);
  f.Pod(projection.origin_lon_deg);
  f.Pod(projection.utm_zone);
  for (const auto& h : osm.drivable_highways) f.Str(h);
  f.Str("|");
  for (const auto& t : osm.feature_tags) f.Str(t);
  f.Pod(osm.lane_width_m);
  f.Pod(osm.default_half_width_m);
  f.Pod(osm.feature_sigma_m);
  f.Pod(raster.resolution_m);
  f.Pod(raster.margin_m);
  f.Pod(raster.max_cells);
  f.Pod(raster.subpixel_correction);
  return f.h;
}

Map Map::Compile(const std::string& osm_path, const MapParams& params) {
  std::string why;
  if (!params.Validate(&why)) throw Error("map parameters: " + why);
  Stopwatch total, sw;
  Map m;
  m.params_ = params;
  m.source_path_ = osm_path;
  const OsmExtract extract = LoadOsm(osm_path, params.osm);
  m.stats_.load_ms = sw.ElapsedMs();
  sw.Restart();
  m.num_osm_nodes_ = extract.num_nodes;
  m.num_osm_ways_ = extract.num_ways;
  const LatLon centre{0.5 * (extract.min_ll.lat_deg + extract.max_ll.lat_deg),
                      0.5 * (extract.min_ll.lon_deg + extract.max_ll.lon_deg)};
  m.projection_ = Projection::Create(params.projection, centre);
  m.roads_ = RoadNetwork::Build(extract, m.projection_);
  m.features_ = FeatureIndex(FeaturesFromOsm(extract, m.projection_, params.osm.feature_sigma_m));
  m.stats_.network_ms = sw.ElapsedMs();
  sw.Restart();
  m.distance_ = DistanceMap::Build(m.roads_, params.raster);
  m.stats_.raster_ms = sw.ElapsedMs();
  m.source_key_ = CacheKey(osm_path, params);
  m.stats_.total_ms = total.ElapsedMs();
  return m;
}

}  // namespace maploc::map
