#pragma once
// Message -> filter input conversion shared by the mcl node and the in-process replay of
// `maploc eval`, so both feed the filter the same values (VO_DELTA: maploc::OdometryFromMsg).
#include "maploc/mcl/filter.hpp"
#include "maploc/place_match_t.hpp"

namespace maploc::mcl {

inline PlaceMatch ToPlaceMatch(const place_match_t& p) {
  PlaceMatch m;
  m.utime = p.utime;
  m.node_id = p.node_id;
  m.x = p.x;
  m.y = p.y;
  m.heading_rad = p.heading_rad;
  m.probability = p.probability;
  m.confident = p.confident;
  m.on_road = p.on_road;
  return m;
}

}  // namespace maploc::mcl
