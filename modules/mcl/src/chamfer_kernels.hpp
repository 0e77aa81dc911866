#pragma once
// The inner loop of RoadMcl::ComputeChamferCosts (paper A's truncated chamfer cost
// C_i = (1/K) sum_k min(DT(m_k), tau), m_k = t_i + s_i R(h_i) q_k), as interchangeable kernels:
// a portable scalar loop and x86 SIMD versions (AVX2 8 lanes, AVX-512 16 lanes) chosen at run
// time from the CPU (no global -march: the binary still runs on any x86-64). Internal header of
// modules/mcl (tests and the benchmark include it by path).
//
// The SIMD kernels put one particle per lane and walk the window points in order, computing
// every term with the scalar loop's float operations in its order and summing in its order, so
// all kernels return the same costs bit for bit (tests/chamfer_simd_test.cpp): a filter run
// does not depend on the CPU it runs on.
#include <cstddef>

namespace maploc::mcl {

/// One chamfer evaluation over n particles. Grid coordinates of particle i's point j:
///   gx = ax[i] + c[i] wx[j] - s[i] wy[j],  gy = ay[i] + s[i] wx[j] + c[i] wy[j]   [cells]
/// with (wx, wy) = win_x/win_y + bin[i] * k (bin == nullptr: every particle reads bin 0).
struct ChamferJob {
  const float* grid = nullptr;  // width * height distances, row-major [m]
  int width = 0, height = 0;
  float tau = 0.0f;             // truncation [m]; also the cost of a point off the grid
  const float* win_x = nullptr;  // nb * k window points [VO units]
  const float* win_y = nullptr;
  size_t k = 0;                 // points per window (> 0)
  size_t n = 0;                 // particles
  const float* ax = nullptr;    // per particle: translation [cells] ...
  const float* ay = nullptr;
  const float* c = nullptr;     // ... and s cos(h) / res, s sin(h) / res [cells per VO unit]
  const float* s = nullptr;
  const int* bin = nullptr;     // window bin of each particle (nullptr: all 0)
};

enum class ChamferKernel { kAuto = 0, kScalar, kAvx2, kAvx512 };

/// Writes costs[i] = (1/k) sum_j min(DT(g_ij), tau) for every particle with `kernel`
/// (kAuto: the active one). A SIMD kernel the CPU (or the grid size) cannot run falls back to
/// the scalar loop.
void RunChamferKernel(const ChamferJob& job, float* costs, ChamferKernel kernel = ChamferKernel::kAuto);

/// The kernel kAuto resolves to: the override set by SetChamferKernel, else the environment
/// variable MAPLOC_CHAMFER=scalar|avx2|avx512 (read once; ignored when this CPU cannot run it),
/// else the widest one the CPU supports.
ChamferKernel ActiveChamferKernel();
/// Process-wide override for tests and benchmarks (kAuto: back to the automatic choice).
void SetChamferKernel(ChamferKernel kernel);
/// Whether this CPU and build can run `kernel` (kScalar and kAuto: always).
bool ChamferKernelSupported(ChamferKernel kernel);
const char* ChamferKernelName(ChamferKernel kernel);

}  // namespace maploc::mcl
