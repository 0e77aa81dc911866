#pragma once
// Trajectory files: KITTI (3x4 row-major T_world_cam per line) and TUM (`t x y z qx qy qz qw`,
// which `evo` reads). Every writer throws maploc::Error when the file cannot be written.
#include <string>
#include <vector>

#include "maploc/common/se2.hpp"
#include "maploc/eval/trajectory.hpp"

namespace maploc::eval {

void WriteKittiTrajectory(const std::string& path, const Trajectory& t);
/// One line per pose; times_s[i] when given, else 0.1 s per frame.
void WriteTumTrajectory(const std::string& path, const std::vector<double>& times_s, const Trajectory& t);
/// A planar trajectory (z = 0, yaw-only quaternion), positions to 0.1 mm; poses whose `valid`
/// entry is false (no estimate yet) are left out.
void WriteTumTrajectory(const std::string& path, const std::vector<double>& times_s, const std::vector<SE2>& poses,
                        const std::vector<bool>* valid = nullptr);

}  // namespace maploc::eval
