// Chamfer kernels (see chamfer_kernels.hpp). The SIMD versions are compiled for their ISA with
// function-level target attributes, not with -mavx2 on the file: nothing else in this
// translation unit (or an inline function from a header shared with other files) may pick up
// AVX instructions, so the binary stays runnable on any x86-64 and the choice is made here at
// run time from cpuid.
#include "chamfer_kernels.hpp"

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <vector>

#if (defined(__x86_64__) || defined(__i386__)) && (defined(__GNUC__) || defined(__clang__))
#define MAPLOC_CHAMFER_X86 1
#include <immintrin.h>
#endif

namespace maploc::mcl {
namespace {

// The reference loop (RoadMcl's original): one running float sum per particle.
void ChamferScalar(const ChamferJob& job, float* costs) {
  const float tau = job.tau;
  const float gx_max = static_cast<float>(job.width - 1), gy_max = static_cast<float>(job.height - 1);
  const int width = job.width;
  const float* grid = job.grid;
  const size_t k = job.k;
  const float inv_k = 1.0f / static_cast<float>(k);
  for (size_t i = 0; i < job.n; ++i) {
    const size_t off = job.bin ? static_cast<size_t>(job.bin[i]) * k : 0;
    const float* wx = job.win_x + off;
    const float* wy = job.win_y + off;
    const float ax = job.ax[i], ay = job.ay[i], c = job.c[i], s = job.s[i];
    float sum = 0.0f;
    for (size_t j = 0; j < k; ++j) {
      const float gx = ax + c * wx[j] - s * wy[j];
      const float gy = ay + s * wx[j] + c * wy[j];
      float d = tau;
      if (gx >= 0.0f && gy >= 0.0f && gx < gx_max && gy < gy_max) {
        const int ix = static_cast<int>(gx), iy = static_cast<int>(gy);
        const float fx = gx - static_cast<float>(ix), fy = gy - static_cast<float>(iy);
        const float* p = grid + static_cast<size_t>(iy) * width + ix;
        const float d0 = p[0] + fx * (p[1] - p[0]);
        const float d1 = p[width] + fx * (p[width + 1] - p[width]);
        d = std::min(d0 + fy * (d1 - d0), tau);
      }
      sum += d;
    }
    costs[i] = sum * inv_k;
  }
}

#ifdef MAPLOC_CHAMFER_X86

// SIMD layout: one PARTICLE per lane, the window points in sequence. Each lane then sums its
// terms in the scalar loop's order (0 + d_0 + d_1 + ...), and every term is computed with the
// scalar loop's float operations in its order (target "avx2" without "fma" and
// -ffp-contract=off: no a*b+c contraction), the in-grid test as four ordered compares (false
// for NaN, like the scalar ifs), truncation toward zero for the cell, min(tau, d) with tau
// first (std::min(d, tau) returns d unless tau < d). So every kernel returns the scalar costs
// bit for bit, and a filter run does not depend on the CPU it runs on.
//
// Particles are grouped by window bin (a counting sort, see Groups): a lane group whose
// particles share a bin reads each window point once and broadcasts it; a mixed group gathers
// each lane's point. Lanes off the grid read cell 0 (always valid) or nothing and cost tau;
// the last group is padded with NaN particles (tau, discarded).
struct Groups {
  std::vector<uint32_t> order;  // sorted position -> particle
  std::vector<float> ax, ay, c, s;
  std::vector<int> off;  // window offset bin * k of each sorted particle
  std::vector<uint32_t> start;  // counting sort: first sorted position of each bin
};

void SortIntoGroups(const ChamferJob& job, size_t lanes, Groups* g) {
  const size_t n = job.n, padded = (n + lanes - 1) / lanes * lanes;
  g->order.resize(n);
  if (job.bin) {
    int nb = 0;
    for (size_t i = 0; i < n; ++i) nb = std::max(nb, job.bin[i] + 1);
    std::vector<uint32_t>& start = g->start;
    start.assign(static_cast<size_t>(nb) + 1, 0);
    for (size_t i = 0; i < n; ++i) ++start[static_cast<size_t>(job.bin[i]) + 1];
    for (int b = 0; b < nb; ++b) start[b + 1] += start[b];
    for (size_t i = 0; i < n; ++i) g->order[start[job.bin[i]]++] = static_cast<uint32_t>(i);
  } else {
    for (size_t i = 0; i < n; ++i) g->order[i] = static_cast<uint32_t>(i);
  }
  const float nan = std::numeric_limits<float>::quiet_NaN();
  g->ax.assign(padded, nan);
  g->ay.assign(padded, nan);
  g->c.assign(padded, 0.0f);
  g->s.assign(padded, 0.0f);
  g->off.assign(padded, 0);
  for (size_t m = 0; m < n; ++m) {
    const uint32_t i = g->order[m];
    g->ax[m] = job.ax[i];
    g->ay[m] = job.ay[i];
    g->c[m] = job.c[i];
    g->s[m] = job.s[i];
    g->off[m] = job.bin ? job.bin[i] * static_cast<int>(job.k) : 0;
  }
  // Padding lanes read the window of the last particle. Sorted by bin, a group is uniform when
  // its first and last lanes share a window, which then stays true of the padded last group only
  // when its real particles share one (with the first particle's window, a last group mixing
  // windows was taken as uniform and scored on the first one's).
  for (size_t m = n; m < padded; ++m) g->off[m] = g->off[n - 1];
}

Groups& ThreadGroups() {
  thread_local Groups g;
  return g;
}

struct Avx2Consts {
  __m256 tau, zero, gx_max, gy_max;
  __m256i width;
  const float *g00, *g10;
};

// The terms of window point (qx, qy) for 8 particles (ax, ay, c, s per lane).
__attribute__((target("avx2"))) inline __m256 Avx2Terms(const Avx2Consts& k, __m256 vax, __m256 vay, __m256 vc,
                                                          __m256 vs, __m256 qx, __m256 qy) {
  const __m256 gx = _mm256_sub_ps(_mm256_add_ps(vax, _mm256_mul_ps(vc, qx)), _mm256_mul_ps(vs, qy));
  const __m256 gy = _mm256_add_ps(_mm256_add_ps(vay, _mm256_mul_ps(vs, qx)), _mm256_mul_ps(vc, qy));
  const __m256 in = _mm256_and_ps(
      _mm256_and_ps(_mm256_cmp_ps(gx, k.zero, _CMP_GE_OQ), _mm256_cmp_ps(gy, k.zero, _CMP_GE_OQ)),
      _mm256_and_ps(_mm256_cmp_ps(gx, k.gx_max, _CMP_LT_OQ), _mm256_cmp_ps(gy, k.gy_max, _CMP_LT_OQ)));
  const __m256i ix = _mm256_cvttps_epi32(gx), iy = _mm256_cvttps_epi32(gy);
  const __m256 fx = _mm256_sub_ps(gx, _mm256_cvtepi32_ps(ix));
  const __m256 fy = _mm256_sub_ps(gy, _mm256_cvtepi32_ps(iy));
  const __m256i idx = _mm256_and_si256(_mm256_add_epi32(_mm256_mullo_epi32(iy, k.width), ix),
                                       _mm256_castps_si256(in));
  // The two cells of a row are adjacent: gather them as one 64-bit pair per lane (half the
  // gathered elements of four float gathers). Lanes are pre-permuted to (0 1 4 5 2 3 6 7) so
  // that the in-lane even/odd shuffles of the two halves come out in lane order.
  const __m256i pidx = _mm256_permutevar8x32_epi32(idx, _mm256_setr_epi32(0, 1, 4, 5, 2, 3, 6, 7));
  const __m128i lo = _mm256_castsi256_si128(pidx), hi = _mm256_extracti128_si256(pidx, 1);
  const auto* r0 = reinterpret_cast<const long long*>(k.g00);
  const auto* r1 = reinterpret_cast<const long long*>(k.g10);
  const __m256 a0 = _mm256_castsi256_ps(_mm256_i32gather_epi64(r0, lo, 4));
  const __m256 b0 = _mm256_castsi256_ps(_mm256_i32gather_epi64(r0, hi, 4));
  const __m256 a1 = _mm256_castsi256_ps(_mm256_i32gather_epi64(r1, lo, 4));
  const __m256 b1 = _mm256_castsi256_ps(_mm256_i32gather_epi64(r1, hi, 4));
  const __m256 p00 = _mm256_shuffle_ps(a0, b0, _MM_SHUFFLE(2, 0, 2, 0));
  const __m256 p01 = _mm256_shuffle_ps(a0, b0, _MM_SHUFFLE(3, 1, 3, 1));
  const __m256 p10 = _mm256_shuffle_ps(a1, b1, _MM_SHUFFLE(2, 0, 2, 0));
  const __m256 p11 = _mm256_shuffle_ps(a1, b1, _MM_SHUFFLE(3, 1, 3, 1));
  const __m256 d0 = _mm256_add_ps(p00, _mm256_mul_ps(fx, _mm256_sub_ps(p01, p00)));
  const __m256 d1 = _mm256_add_ps(p10, _mm256_mul_ps(fx, _mm256_sub_ps(p11, p10)));
  const __m256 d = _mm256_min_ps(k.tau, _mm256_add_ps(d0, _mm256_mul_ps(fy, _mm256_sub_ps(d1, d0))));
  return _mm256_blendv_ps(k.tau, d, in);
}

__attribute__((target("avx2"))) void ChamferAvx2(const ChamferJob& job, float* costs) {
  constexpr size_t kLanes = 8;
  Groups& g = ThreadGroups();
  SortIntoGroups(job, kLanes, &g);
  const Avx2Consts kc{_mm256_set1_ps(job.tau), _mm256_setzero_ps(), _mm256_set1_ps(static_cast<float>(job.width - 1)),
                      _mm256_set1_ps(static_cast<float>(job.height - 1)), _mm256_set1_epi32(job.width),
                      job.grid, job.grid + job.width};
  const size_t k = job.k;
  const __m256 inv_k = _mm256_set1_ps(1.0f / static_cast<float>(k));
  alignas(32) float out[kLanes];
  for (size_t m0 = 0; m0 < g.ax.size(); m0 += kLanes) {
    const __m256 vax = _mm256_loadu_ps(&g.ax[m0]), vay = _mm256_loadu_ps(&g.ay[m0]);
    const __m256 vc = _mm256_loadu_ps(&g.c[m0]), vs = _mm256_loadu_ps(&g.s[m0]);
    __m256 acc = kc.zero;
    if (g.off[m0] == g.off[m0 + kLanes - 1]) {  // sorted: the whole group has this window
      const float* wx = job.win_x + g.off[m0];
      const float* wy = job.win_y + g.off[m0];
      for (size_t j = 0; j < k; ++j)
        acc = _mm256_add_ps(acc, Avx2Terms(kc, vax, vay, vc, vs, _mm256_broadcast_ss(wx + j), _mm256_broadcast_ss(wy + j)));
    } else {
      const __m256i voff = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(&g.off[m0]));
      for (size_t j = 0; j < k; ++j) {
        const __m256i vj = _mm256_add_epi32(voff, _mm256_set1_epi32(static_cast<int>(j)));
        acc = _mm256_add_ps(acc, Avx2Terms(kc, vax, vay, vc, vs, _mm256_i32gather_ps(job.win_x, vj, 4),
                                           _mm256_i32gather_ps(job.win_y, vj, 4)));
      }
    }
    _mm256_store_ps(out, _mm256_mul_ps(acc, inv_k));
    for (size_t l = 0; l < kLanes && m0 + l < job.n; ++l) costs[g.order[m0 + l]] = out[l];
  }
}

// GCC 12 flags the _mm512_undefined_*() pass-through operands of its own AVX-512 intrinsics as
// "may be used uninitialized" once they are inlined (a false positive of the header).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
struct Avx512Consts {
  __m512 tau, zero, gx_max, gy_max;
  __m512i width;
  const float *g00, *g10;
};

// The same for 16 particles, with mask registers (lanes off the grid gather nothing).
__attribute__((target("avx512f"))) inline __m512 Avx512Terms(const Avx512Consts& k, __m512 vax, __m512 vay,
                                                               __m512 vc, __m512 vs, __m512 qx, __m512 qy) {
  const __m512 gx = _mm512_sub_ps(_mm512_add_ps(vax, _mm512_mul_ps(vc, qx)), _mm512_mul_ps(vs, qy));
  const __m512 gy = _mm512_add_ps(_mm512_add_ps(vay, _mm512_mul_ps(vs, qx)), _mm512_mul_ps(vc, qy));
  const __mmask16 in = _mm512_cmp_ps_mask(gx, k.zero, _CMP_GE_OQ) & _mm512_cmp_ps_mask(gy, k.zero, _CMP_GE_OQ) &
                       _mm512_cmp_ps_mask(gx, k.gx_max, _CMP_LT_OQ) & _mm512_cmp_ps_mask(gy, k.gy_max, _CMP_LT_OQ);
  const __m512i ix = _mm512_cvttps_epi32(gx), iy = _mm512_cvttps_epi32(gy);
  const __m512 fx = _mm512_sub_ps(gx, _mm512_cvtepi32_ps(ix));
  const __m512 fy = _mm512_sub_ps(gy, _mm512_cvtepi32_ps(iy));
  const __m512i idx = _mm512_add_epi32(_mm512_mullo_epi32(iy, k.width), ix);
  // 64-bit pairs of adjacent cells as in the AVX2 kernel; permutex2var splits them in order.
  const __m256i lo = _mm512_castsi512_si256(idx), hi = _mm512_extracti64x4_epi64(idx, 1);
  const __mmask8 in_lo = static_cast<__mmask8>(in), in_hi = static_cast<__mmask8>(in >> 8);
  const __m512i zi = _mm512_setzero_si512();
  const __m512 a0 = _mm512_castsi512_ps(_mm512_mask_i32gather_epi64(zi, in_lo, lo, k.g00, 4));
  const __m512 b0 = _mm512_castsi512_ps(_mm512_mask_i32gather_epi64(zi, in_hi, hi, k.g00, 4));
  const __m512 a1 = _mm512_castsi512_ps(_mm512_mask_i32gather_epi64(zi, in_lo, lo, k.g10, 4));
  const __m512 b1 = _mm512_castsi512_ps(_mm512_mask_i32gather_epi64(zi, in_hi, hi, k.g10, 4));
  const __m512i even = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
  const __m512i odd = _mm512_setr_epi32(1, 3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31);
  const __m512 p00 = _mm512_permutex2var_ps(a0, even, b0), p01 = _mm512_permutex2var_ps(a0, odd, b0);
  const __m512 p10 = _mm512_permutex2var_ps(a1, even, b1), p11 = _mm512_permutex2var_ps(a1, odd, b1);
  const __m512 d0 = _mm512_add_ps(p00, _mm512_mul_ps(fx, _mm512_sub_ps(p01, p00)));
  const __m512 d1 = _mm512_add_ps(p10, _mm512_mul_ps(fx, _mm512_sub_ps(p11, p10)));
  const __m512 d = _mm512_min_ps(k.tau, _mm512_add_ps(d0, _mm512_mul_ps(fy, _mm512_sub_ps(d1, d0))));
  return _mm512_mask_blend_ps(in, k.tau, d);
}

__attribute__((target("avx512f"))) void ChamferAvx512(const ChamferJob& job, float* costs) {
  constexpr size_t kLanes = 16;
  Groups& g = ThreadGroups();
  SortIntoGroups(job, kLanes, &g);
  const Avx512Consts kc{_mm512_set1_ps(job.tau), _mm512_setzero_ps(), _mm512_set1_ps(static_cast<float>(job.width - 1)),
                        _mm512_set1_ps(static_cast<float>(job.height - 1)), _mm512_set1_epi32(job.width),
                        job.grid, job.grid + job.width};
  const size_t k = job.k;
  const __m512 inv_k = _mm512_set1_ps(1.0f / static_cast<float>(k));
  alignas(64) float out[kLanes];
  for (size_t m0 = 0; m0 < g.ax.size(); m0 += kLanes) {
    const __m512 vax = _mm512_loadu_ps(&g.ax[m0]), vay = _mm512_loadu_ps(&g.ay[m0]);
    const __m512 vc = _mm512_loadu_ps(&g.c[m0]), vs = _mm512_loadu_ps(&g.s[m0]);
    __m512 acc = kc.zero;
    if (g.off[m0] == g.off[m0 + kLanes - 1]) {
      const float* wx = job.win_x + g.off[m0];
      const float* wy = job.win_y + g.off[m0];
      for (size_t j = 0; j < k; ++j)
        acc = _mm512_add_ps(acc, Avx512Terms(kc, vax, vay, vc, vs, _mm512_set1_ps(wx[j]), _mm512_set1_ps(wy[j])));
    } else {
      const __m512i voff = _mm512_loadu_si512(&g.off[m0]);
      for (size_t j = 0; j < k; ++j) {
        const __m512i vj = _mm512_add_epi32(voff, _mm512_set1_epi32(static_cast<int>(j)));
        acc = _mm512_add_ps(acc, Avx512Terms(kc, vax, vay, vc, vs, _mm512_i32gather_ps(vj, job.win_x, 4),
                                             _mm512_i32gather_ps(vj, job.win_y, 4)));
      }
    }
    _mm512_store_ps(out, _mm512_mul_ps(acc, inv_k));
    for (size_t l = 0; l < kLanes && m0 + l < job.n; ++l) costs[g.order[m0 + l]] = out[l];
  }
}

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

#endif  // MAPLOC_CHAMFER_X86

std::atomic<int> g_override{static_cast<int>(ChamferKernel::kAuto)};

ChamferKernel FromEnvironmentOrCpu() {
  const char* env = std::getenv("MAPLOC_CHAMFER");
  if (env && *env) {
    for (ChamferKernel k : {ChamferKernel::kScalar, ChamferKernel::kAvx2, ChamferKernel::kAvx512})
      if (std::strcmp(env, ChamferKernelName(k)) == 0 && ChamferKernelSupported(k)) return k;
  }
  // The widest kernel: on this project's Xeon (Sapphire Rapids class) the 16-lane kernel takes
  // ~0.36 ms where the 8-lane one takes ~0.51 ms and the scalar loop ~1.8 ms (2000 particles x
  // 165 points, `maploc bench mcl` prints all three); MAPLOC_CHAMFER=avx2 picks the narrower one
  // on CPUs where AVX-512 clocks down.
  if (ChamferKernelSupported(ChamferKernel::kAvx512)) return ChamferKernel::kAvx512;
  if (ChamferKernelSupported(ChamferKernel::kAvx2)) return ChamferKernel::kAvx2;
  return ChamferKernel::kScalar;
}

}  // namespace

const char* ChamferKernelName(ChamferKernel kernel) {
  switch (kernel) {
    case ChamferKernel::kScalar: return "scalar";
    case ChamferKernel::kAvx2: return "avx2";
    case ChamferKernel::kAvx512: return "avx512";
    case ChamferKernel::kAuto: break;
  }
  return "auto";
}

bool ChamferKernelSupported(ChamferKernel kernel) {
#ifdef MAPLOC_CHAMFER_X86
  // __builtin_cpu_supports also checks that the OS saves the YMM / ZMM state (XCR0).
  if (kernel == ChamferKernel::kAvx2) return __builtin_cpu_supports("avx2");
  if (kernel == ChamferKernel::kAvx512) return __builtin_cpu_supports("avx512f");
#else
  if (kernel == ChamferKernel::kAvx2 || kernel == ChamferKernel::kAvx512) return false;
#endif
  return true;
}

ChamferKernel ActiveChamferKernel() {
  const auto o = static_cast<ChamferKernel>(g_override.load(std::memory_order_relaxed));
  if (o != ChamferKernel::kAuto) return o;
  static const ChamferKernel automatic = FromEnvironmentOrCpu();
  return automatic;
}

void SetChamferKernel(ChamferKernel kernel) { g_override.store(static_cast<int>(kernel), std::memory_order_relaxed); }

void RunChamferKernel(const ChamferJob& job, float* costs, ChamferKernel kernel) {
  if (job.n == 0) return;
  if (job.k == 0) {
    std::fill(costs, costs + job.n, 0.0f);
    return;
  }
  if (kernel == ChamferKernel::kAuto) kernel = ActiveChamferKernel();
  // The SIMD kernels index the grid with 32-bit lanes.
  const bool small_grid = static_cast<int64_t>(job.width) * job.height <= std::numeric_limits<int32_t>::max();
  if (!small_grid || !ChamferKernelSupported(kernel)) kernel = ChamferKernel::kScalar;
#ifdef MAPLOC_CHAMFER_X86
  if (kernel == ChamferKernel::kAvx2) return ChamferAvx2(job, costs);
  if (kernel == ChamferKernel::kAvx512) return ChamferAvx512(job, costs);
#endif
  ChamferScalar(job, costs);
}

}  // namespace maploc::mcl
