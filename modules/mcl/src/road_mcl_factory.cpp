// Factory "road": RoadMcl on the map module's distance map (DistanceMap's grid is used in place,
// no copy; the filter keeps the map alive).
#include <memory>

#include "maploc/common/error.hpp"
#include "maploc/map/map.hpp"
#include "maploc/mcl/filter.hpp"
#include "maploc/mcl/road_mcl.hpp"

namespace maploc::mcl {
namespace {

class MapRoadMcl : public RoadMcl {
 public:
  MapRoadMcl(const RoadMclParams& params, const RoadField& field,
             std::shared_ptr<const map::Map> map)
      : RoadMcl(params, field), map_(std::move(map)) {}

 private:
  std::shared_ptr<const map::Map> map_;
};

}  // namespace

RoadField FieldFromMap(const map::Map& m) {
  const map::DistanceMap& dt = m.distance();
  if (dt.empty()) throw Error("map " + m.source_path() + ": the road distance map is empty");
  RoadField f;
  f.dist_m = dt.distances_m().data();
  f.width = dt.width();
  f.height = dt.height();
  f.x0_m = dt.origin_map().x();
  f.y0_m = dt.origin_map().y();
  f.resolution_m = dt.resolution_m();
  const map::DistanceMap* p = &dt;
  f.tangent_heading_rad = [p](double x, double y) { return static_cast<double>(p->TangentHeadingAt(x, y)); };
  return f;
}

std::shared_ptr<const map::Map> MapFromContext(const FilterContext& ctx) {
  if (ctx.shared_map) return std::static_pointer_cast<const map::Map>(ctx.shared_map);
  if (ctx.osm_path.empty()) throw Error("filter context: no map (osm_path is empty)");
  map::MapParams mp;
  if (ctx.has_origin) {
    mp.projection.auto_origin = false;
    mp.projection.origin_lat_deg = ctx.origin_lat_deg;
    mp.projection.origin_lon_deg = ctx.origin_lon_deg;
  }
  return std::make_shared<const map::Map>(map::Map::Compile(ctx.osm_path, mp));
}

void RegisterRoadMclFactory() {
  RegisterFilterFactory("road", [](const FilterContext& ctx) -> std::unique_ptr<LocalizationFilter> {
    RoadMclParams params;
    params.seed = ctx.seed;
    if (ctx.params.has_value()) {
      const RoadMclParams* given = std::any_cast<RoadMclParams>(&ctx.params);
      if (!given) throw Error("road filter: FilterContext::params must hold mcl::RoadMclParams");
      params = *given;
    }
    std::shared_ptr<const map::Map> m = MapFromContext(ctx);
    return std::make_unique<MapRoadMcl>(params, FieldFromMap(*m), m);
  });
}

}  // namespace maploc::mcl
