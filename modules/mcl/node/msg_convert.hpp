#pragma once
// Message -> filter input conversion shared by the mcl node and the in-process replay of
// `maploc eval`, so both feed the filter the same values.
#include "maploc/mcl/filter.hpp"
#include "maploc/place_match_t.hpp"
#include "maploc/vo_delta_t.hpp"

namespace maploc::mcl {

inline VoDelta ToVoDelta(const vo_delta_t& v) {
  VoDelta d;
  d.utime = v.utime;
  d.prev_utime = v.prev_utime;
  d.status = static_cast<VoStatus>(v.status);
  d.kind = static_cast<VoKind>(v.kind);
  d.dx = v.dx;
  d.dy = v.dy;
  d.dheading = v.dheading;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) d.cov(r, c) = v.cov_planar[r * 3 + c];
  d.ground_scale = v.ground_scale;
  return d;
}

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
