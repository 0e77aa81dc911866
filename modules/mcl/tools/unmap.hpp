#pragma once
// Off-map stretches (`--unmap M,LEN`): the drive's OSM extract with its roads removed along
// stretches of the ground-truth path, for scenarios in which the vehicle drives where the map has
// nothing (a new road, a car park, an outdated extract).
#include <string>
#include <vector>

#include "maploc/sim/scenario.hpp"

namespace maploc::mcl {

/// From metre start_m of the drive's ground-truth path, length_m metres [m].
struct UnmapStretch {
  double start_m = 0, length_m = 0;
};

/// "M,LEN" strings -> stretches. Throws maploc::Error naming the malformed one.
std::vector<UnmapStretch> ParseUnmap(const std::vector<std::string>& specs);

struct UnmapSummary {
  std::string osm_path;  // the cut extract
  int ways_cut = 0;      // highway ways that lost a part
  double driven_m = 0;   // travel inside the stretches [m]
};

/// Writes `osm_out` (OSM XML through libosmium): `osm_in` with every point of its highway ways
/// within radius_m of a ground-truth pose of a stretch removed (the ways split there; long
/// segments near a stretch are first subdivided at 2 m so the cut follows the corridor). Every
/// node is kept, so the extract's bounding box, hence the map frame's automatic origin, is
/// unchanged. `m` is the map of `osm_in` (its projection places the nodes). Throws maploc::Error
/// naming the file, or when no frame of the drive lies in the stretches.
UnmapSummary WriteUnmappedOsm(const std::string& osm_in, const map::Map& m, const Drive& drive,
                              const std::vector<UnmapStretch>& stretches, double radius_m,
                              const std::string& osm_out);

}  // namespace maploc::mcl
