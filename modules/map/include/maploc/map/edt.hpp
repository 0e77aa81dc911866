#pragma once
// Exact Euclidean distance transform of a binary seed image (Felzenszwalb & Huttenlocher,
// "Distance Transforms of Sampled Functions", ToC 2012): a 1-D pass along columns (for a binary
// image the column pass reduces to the distance to the nearest seed row, computed with two
// contiguous sweeps), then the lower envelope of parabolas along rows (their Alg. 1). O(w h).
#include <cstdint>
#include <vector>

namespace maploc::map {

/// seeds: w*h row-major, non-zero = seed. Output: squared distance in cells^2 to the nearest seed
/// (+inf when there is none) and the linear index of that seed (-1 when none). Either output
/// pointer may be null.
void SquaredEdt(const std::vector<uint8_t>& seeds, int w, int h, std::vector<float>* sq_dist,
                std::vector<int32_t>* nearest_seed);

}  // namespace maploc::map
