#pragma once
// vo_delta_t <-> OdometryIncrement: the one conversion every node and tool uses, so the filter,
// the tracker and the graph builder see the same values from a VO_DELTA message.
#include "maploc/common/odometry.hpp"
#include "maploc/vo_delta_t.hpp"

namespace maploc {

/// The planar part of a VO_DELTA. A non-finite odometry heading becomes NaN (consumers reject it).
OdometryIncrement OdometryFromMsg(const vo_delta_t& m);

}  // namespace maploc
