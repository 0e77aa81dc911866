#pragma once
// L1 (sum of absolute differences) between byte descriptors: paper A eq. (1).
#include <cstddef>
#include <cstdint>

namespace maploc::placerec {

/// SSE2 `_mm_sad_epu8`, 64 bytes per iteration, any length (scalar tail). Memory bound for
/// database-sized inputs (algorithms.md §1.5: ~125 ns per 3456-byte pair).
uint32_t L1Distance(const uint8_t* a, const uint8_t* b, size_t n);

/// Sum of squared differences (the compact codes' coarse distance: PCA keeps L2), SSE2
/// pmaddwd, 16 bytes per iteration, any length. Exact for n < 66051 (no 32-bit overflow).
uint32_t SquaredL2Distance(const uint8_t* a, const uint8_t* b, size_t n);
uint32_t SquaredL2DistanceScalar(const uint8_t* a, const uint8_t* b, size_t n);

/// The coarse scan: out[i] = (SquaredL2Distance(q, rows + i len, len) << 32) | i for i < n, rows
/// contiguous. AVX2 when the CPU has it (checked once at run time: the build targets SSE4.2), the
/// same sums either way.
void SquaredL2Rows(const uint8_t* q, const uint8_t* rows, size_t len, size_t n, uint64_t* out);

/// Plain loop, the reference for tests.
uint32_t L1DistanceScalar(const uint8_t* a, const uint8_t* b, size_t n);

}  // namespace maploc::placerec
