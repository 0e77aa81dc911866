#pragma once
// Poor initial guesses for benchmark pose graphs: the odometry chain recomposed with heading
// noise. The edges (the measurements) are kept, so the optimum is the clean file's; only the
// values the file starts from change.
#include <cstdint>

#include "maploc/graph/graph.hpp"

namespace maploc::graph {

struct PerturbStats {
  int chain_steps = 0;  // poses recomposed from a consecutive-pose odometry edge (noise added)
  int kept_steps = 0;   // poses recomposed from the file's relative pose (no such edge, or fixed)
};

/// Recomposes the poses in ascending id order: pose k+1 = pose k (+) z_k with z_k the odometry
/// edge between the two (inverted when it points backwards) and N(0, heading_sigma_rad^2) added
/// to z_k's heading; without such an edge the file's relative pose is kept, without noise. The
/// first pose, fixed poses and points keep their values. heading_sigma_rad 0 gives the plain
/// odometry chain. The noise comes from std::mt19937_64(seed) through a Box-Muller transform
/// written here, so a seed gives the same file with every standard library.
/// Throws maploc::Error for a negative or non-finite sigma or a graph without two poses.
PerturbStats PerturbOdometryChain(Graph& graph, double heading_sigma_rad, uint64_t seed);

}  // namespace maploc::graph
