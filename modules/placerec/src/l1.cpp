// SIMD L1 distance. The build guarantees SSE4.2 (-msse4.2), not AVX2; SSE2's psadbw already
// saturates memory bandwidth for 3456-byte descriptors (algorithms.md §1.5), so wider vectors
// would not help the global search. The coarse scan over compact codes is compute bound (its
// bytes are in cache): there an AVX2 path, chosen at run time, halves the instructions.
#include "maploc/placerec/l1.hpp"

#include <cstdlib>

#include <emmintrin.h>
#include <immintrin.h>

namespace maploc::placerec {

uint32_t L1DistanceScalar(const uint8_t* a, const uint8_t* b, size_t n) {
  uint32_t sum = 0;
  for (size_t i = 0; i < n; ++i) sum += static_cast<uint32_t>(std::abs(int(a[i]) - int(b[i])));
  return sum;
}

uint32_t L1Distance(const uint8_t* a, const uint8_t* b, size_t n) {
  __m128i acc0 = _mm_setzero_si128(), acc1 = _mm_setzero_si128();
  size_t i = 0;
  // psadbw gives two 16-bit partial sums in 64-bit lanes; two accumulators hide the add latency.
  for (; i + 64 <= n; i += 64) {
    const __m128i a0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(a + i));
    const __m128i b0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + i));
    const __m128i a1 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(a + i + 16));
    const __m128i b1 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + i + 16));
    const __m128i a2 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(a + i + 32));
    const __m128i b2 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + i + 32));
    const __m128i a3 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(a + i + 48));
    const __m128i b3 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + i + 48));
    acc0 = _mm_add_epi64(acc0, _mm_add_epi64(_mm_sad_epu8(a0, b0), _mm_sad_epu8(a1, b1)));
    acc1 = _mm_add_epi64(acc1, _mm_add_epi64(_mm_sad_epu8(a2, b2), _mm_sad_epu8(a3, b3)));
  }
  for (; i + 16 <= n; i += 16) {
    const __m128i a0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(a + i));
    const __m128i b0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + i));
    acc0 = _mm_add_epi64(acc0, _mm_sad_epu8(a0, b0));
  }
  const __m128i acc = _mm_add_epi64(acc0, acc1);
  uint32_t sum = static_cast<uint32_t>(_mm_cvtsi128_si32(acc)) +
                 static_cast<uint32_t>(_mm_cvtsi128_si32(_mm_unpackhi_epi64(acc, acc)));
  return sum + L1DistanceScalar(a + i, b + i, n - i);
}

uint32_t SquaredL2DistanceScalar(const uint8_t* a, const uint8_t* b, size_t n) {
  uint32_t sum = 0;
  for (size_t i = 0; i < n; ++i) {
    const int d = int(a[i]) - int(b[i]);
    sum += static_cast<uint32_t>(d * d);
  }
  return sum;
}

uint32_t SquaredL2Distance(const uint8_t* a, const uint8_t* b, size_t n) {
  const __m128i zero = _mm_setzero_si128();
  __m128i acc0 = _mm_setzero_si128(), acc1 = _mm_setzero_si128();
  size_t i = 0;
  // Differences widened to 16 bits (|d| <= 255), pmaddwd squares and adds pairs into 32 bits.
  for (; i + 16 <= n; i += 16) {
    const __m128i a0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(a + i));
    const __m128i b0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + i));
    const __m128i lo = _mm_sub_epi16(_mm_unpacklo_epi8(a0, zero), _mm_unpacklo_epi8(b0, zero));
    const __m128i hi = _mm_sub_epi16(_mm_unpackhi_epi8(a0, zero), _mm_unpackhi_epi8(b0, zero));
    acc0 = _mm_add_epi32(acc0, _mm_madd_epi16(lo, lo));
    acc1 = _mm_add_epi32(acc1, _mm_madd_epi16(hi, hi));
  }
  __m128i acc = _mm_add_epi32(acc0, acc1);
  acc = _mm_add_epi32(acc, _mm_shuffle_epi32(acc, _MM_SHUFFLE(1, 0, 3, 2)));
  acc = _mm_add_epi32(acc, _mm_shuffle_epi32(acc, _MM_SHUFFLE(2, 3, 0, 1)));
  return static_cast<uint32_t>(_mm_cvtsi128_si32(acc)) + SquaredL2DistanceScalar(a + i, b + i, n - i);
}

namespace {

__attribute__((target("avx2"))) uint32_t SquaredL2Avx2(const uint8_t* a, const uint8_t* b, size_t n) {
  const __m256i zero = _mm256_setzero_si256();
  __m256i acc0 = _mm256_setzero_si256(), acc1 = _mm256_setzero_si256();
  size_t i = 0;
  for (; i + 32 <= n; i += 32) {
    const __m256i a0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(a + i));
    const __m256i b0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(b + i));
    // |a - b| in bytes, widened per 128-bit lane (the lane order does not matter for a sum).
    const __m256i d = _mm256_or_si256(_mm256_subs_epu8(a0, b0), _mm256_subs_epu8(b0, a0));
    const __m256i lo = _mm256_unpacklo_epi8(d, zero), hi = _mm256_unpackhi_epi8(d, zero);
    acc0 = _mm256_add_epi32(acc0, _mm256_madd_epi16(lo, lo));
    acc1 = _mm256_add_epi32(acc1, _mm256_madd_epi16(hi, hi));
  }
  const __m256i acc = _mm256_add_epi32(acc0, acc1);
  __m128i s = _mm_add_epi32(_mm256_castsi256_si128(acc), _mm256_extracti128_si256(acc, 1));
  s = _mm_add_epi32(s, _mm_shuffle_epi32(s, _MM_SHUFFLE(1, 0, 3, 2)));
  s = _mm_add_epi32(s, _mm_shuffle_epi32(s, _MM_SHUFFLE(2, 3, 0, 1)));
  return static_cast<uint32_t>(_mm_cvtsi128_si32(s)) + SquaredL2Distance(a + i, b + i, n - i);
}

__attribute__((target("avx2"))) void SquaredL2RowsAvx2(const uint8_t* q, const uint8_t* rows, size_t len, size_t n,
                                                       uint64_t* out) {
  for (size_t i = 0; i < n; ++i) out[i] = (uint64_t(SquaredL2Avx2(q, rows + i * len, len)) << 32) | i;
}

const bool kHasAvx2 = __builtin_cpu_supports("avx2");

}  // namespace

void SquaredL2Rows(const uint8_t* q, const uint8_t* rows, size_t len, size_t n, uint64_t* out) {
  if (kHasAvx2) return SquaredL2RowsAvx2(q, rows, len, n, out);
  for (size_t i = 0; i < n; ++i) out[i] = (uint64_t(SquaredL2Distance(q, rows + i * len, len)) << 32) | i;
}

}  // namespace maploc::placerec
