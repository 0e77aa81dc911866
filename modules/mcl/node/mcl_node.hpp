#pragma once
// The `mcl` runtime module and the map loading it shares with the mcl commands.
#include <memory>
#include <string>

namespace maploc {
namespace map { class Map; }
namespace mcl {

/// Registers the `mcl` runtime module.
void RegisterMclModule();
/// Map::LoadOrCompile with default MapParams and the cache in <build>/map-cache. Throws
/// maploc::Error when the OSM extract does not exist.
std::shared_ptr<const map::Map> LoadMapCached(const std::string& osm);

}  // namespace mcl
}  // namespace maploc
