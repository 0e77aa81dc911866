// The OSM loader (modules/map LoadOsm: libosmium's XML parser, then way and tag handling). Any file
// either loads (with at least one drivable way of two or more resolved nodes, as documented) or is
// refused with maploc::Error whose message is printable.
#include <cstdint>
#include <string>

#include "fuzz_util.hpp"
#include "maploc/common/error.hpp"
#include "maploc/map/osm.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = maploc::fuzz::WriteTempFile(data, size, ".osm");
  try {
    const maploc::map::OsmExtract x = maploc::map::LoadOsm(path, maploc::map::OsmParams{});
    maploc::fuzz::Check(!x.ways.empty(), "a loaded extract has a drivable way");
    for (const auto& w : x.ways)
      maploc::fuzz::Check(w.nodes.size() >= 2 && w.nodes.size() == w.node_ids.size(), "ways have resolved nodes");
  } catch (const maploc::Error& e) {
    maploc::fuzz::CheckPrintable(e.what());
  }
  return 0;
}
