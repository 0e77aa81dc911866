#pragma once
// Top-down PNG of an estimated trajectory against ground truth (for the demo and reports).
#include <string>
#include <vector>

#include "maploc/eval/trajectory.hpp"

namespace maploc::vo {

/// Draws the x/z (ground-plane) tracks of the camera, est in red and gt in green (gt may be
/// empty), with a metric grid and a caption. Throws maploc::Error when the PNG cannot be written.
void PlotTrajectories(const std::string& png_path, const Trajectory& est, const Trajectory& gt,
                      const std::string& caption);

}  // namespace maploc::vo
