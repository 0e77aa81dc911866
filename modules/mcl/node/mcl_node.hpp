#pragma once
// The `mcl` runtime module and the map loading it shares with the mcl commands.
#include <memory>
#include <string>

namespace maploc {
namespace map { class Map; struct MapParams; }
namespace mcl {

/// Registers the `mcl` runtime module.
void RegisterMclModule();
/// Map::LoadOrCompile with the cache in <build>/map-cache (default MapParams: the commands';
/// the node passes its `map:` section). Throws maploc::Error when the OSM extract does not exist.
std::shared_ptr<const map::Map> LoadMapCached(const std::string& osm);
std::shared_ptr<const map::Map> LoadMapCached(const std::string& osm, const map::MapParams& mp);

}  // namespace mcl
}  // namespace maploc
