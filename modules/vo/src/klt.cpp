#include "maploc/vo/klt.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define MAPLOC_LK_AVX2 1  // an 8-wide FMA variant of the window loop, chosen at run time
#endif

namespace maploc::vo {

namespace {
constexpr int kMaxWindow = 31;               // StereoParams::Validate keeps klt_window within
constexpr int kMaxPatch = kMaxWindow + 2;    // the template plus a 1 px margin for the gradients

/// True when a bilinear read of side x side samples starting at (x0, y0) stays within the
/// level and its border (the read touches floor(x0) .. floor(x0) + side).
bool Readable(const Pyramid& p, int l, float x0, float y0, int side) {
  if (!(std::isfinite(x0) && std::isfinite(y0))) return false;
  const float b = static_cast<float>(p.border());
  if (x0 < -b || y0 < -b || x0 >= static_cast<float>(p.cols(l)) || y0 >= static_cast<float>(p.rows(l)))
    return false;
  const int ix = static_cast<int>(std::floor(x0)), iy = static_cast<int>(std::floor(y0));
  return ix + side < p.cols(l) + p.border() && iy + side < p.rows(l) + p.border();
}

struct Bilinear {
  int ix, iy;
  float w00, w01, w10, w11;
  Bilinear(float x0, float y0) {
    const float fx = std::floor(x0), fy = std::floor(y0);
    ix = static_cast<int>(fx);
    iy = static_cast<int>(fy);
    const float a = x0 - fx, b = y0 - fy;
    w00 = (1 - a) * (1 - b);
    w01 = a * (1 - b);
    w10 = (1 - a) * b;
    w11 = a * b;
  }
};

/// The template of one level: intensities and Scharr gradients (grey levels per px) of the
/// window, and the inverse of the gradient matrix. False when the window is too flat.
/// Rows are `stride` (win rounded up to 8) apart, so the tracking loop reads them 8 at a time.
struct Template {
  static constexpr int kStride = (kMaxWindow + 7) / 8 * 8;
  alignas(16) float I[kMaxWindow * kStride];
  alignas(16) float gx[kMaxWindow * kStride];
  alignas(16) float gy[kMaxWindow * kStride];
  float a11 = 0, a12 = 0, a22 = 0, det = 0;
  int stride = 0;

  bool Build(const float* patch, int win, float min_eigen) {
    const int side = win + 2;
    stride = (win + 7) / 8 * 8;
    float s11 = 0, s12 = 0, s22 = 0;
    int j4 = 0;
#if defined(__SSE2__)
    j4 = win / 4 * 4;
    const __m128 k3 = _mm_set1_ps(3.0f / 32), k10 = _mm_set1_ps(10.0f / 32);
    __m128 v11 = _mm_setzero_ps(), v12 = v11, v22 = v11;
    for (int i = 0; i < win; ++i) {
      for (int j = 0; j < j4; j += 4) {
        const float* c = patch + (i + 1) * side + (j + 1);
        auto at = [&](int o) { return _mm_loadu_ps(c + o); };
        const __m128 x = _mm_add_ps(_mm_mul_ps(k3, _mm_add_ps(_mm_sub_ps(at(-side + 1), at(-side - 1)),
                                                              _mm_sub_ps(at(side + 1), at(side - 1)))),
                                    _mm_mul_ps(k10, _mm_sub_ps(at(1), at(-1))));
        const __m128 y = _mm_add_ps(_mm_mul_ps(k3, _mm_add_ps(_mm_sub_ps(at(side - 1), at(-side - 1)),
                                                              _mm_sub_ps(at(side + 1), at(-side + 1)))),
                                    _mm_mul_ps(k10, _mm_sub_ps(at(side), at(-side))));
        const int k = i * stride + j;
        _mm_store_ps(I + k, at(0));
        _mm_store_ps(gx + k, x);
        _mm_store_ps(gy + k, y);
        v11 = _mm_add_ps(v11, _mm_mul_ps(x, x));
        v12 = _mm_add_ps(v12, _mm_mul_ps(x, y));
        v22 = _mm_add_ps(v22, _mm_mul_ps(y, y));
      }
    }
    alignas(16) float h[3][4];
    _mm_store_ps(h[0], v11);
    _mm_store_ps(h[1], v12);
    _mm_store_ps(h[2], v22);
    s11 = (h[0][0] + h[0][1]) + (h[0][2] + h[0][3]);
    s12 = (h[1][0] + h[1][1]) + (h[1][2] + h[1][3]);
    s22 = (h[2][0] + h[2][1]) + (h[2][2] + h[2][3]);
#endif
    for (int i = 0; i < win; ++i) {
      for (int j = j4; j < win; ++j) {
        const float* c = patch + (i + 1) * side + (j + 1);
        const float x = (3 * (c[-side + 1] - c[-side - 1]) + 10 * (c[1] - c[-1]) + 3 * (c[side + 1] - c[side - 1])) *
                        (1.0f / 32);
        const float y = (3 * (c[side - 1] - c[-side - 1]) + 10 * (c[side] - c[-side]) + 3 * (c[side + 1] - c[-side + 1])) *
                        (1.0f / 32);
        const int k = i * stride + j;
        I[k] = c[0];
        gx[k] = x;
        gy[k] = y;
        s11 += x * x;
        s12 += x * y;
        s22 += y * y;
      }
    }
    a11 = s11;
    a12 = s12;
    a22 = s22;
    det = s11 * s22 - s12 * s12;
    const float area = static_cast<float>(win * win);
    const float min_eig = (s11 + s22 - std::sqrt((s11 - s22) * (s11 - s22) + 4 * s12 * s12)) / (2 * area);
    return min_eig >= min_eigen && det > 0;
  }
};

#if defined(__SSE2__)
/// 8 bilinear samples r0[j..j+7] (rows r0, r1 = r0 + step) as two float vectors.
inline void Bilinear8(const uint8_t* r0, const uint8_t* r1, const __m128 w[4], __m128* lo, __m128* hi) {
  const __m128i z = _mm_setzero_si128();
  auto load = [&](const uint8_t* p) { return _mm_unpacklo_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p)), z); };
  const __m128i a = load(r0), b = load(r0 + 1), c = load(r1), d = load(r1 + 1);
  auto half = [&](__m128i (*unpack)(__m128i, __m128i)) {
    return _mm_add_ps(_mm_add_ps(_mm_mul_ps(w[0], _mm_cvtepi32_ps(unpack(a, z))), _mm_mul_ps(w[1], _mm_cvtepi32_ps(unpack(b, z)))),
                      _mm_add_ps(_mm_mul_ps(w[2], _mm_cvtepi32_ps(unpack(c, z))), _mm_mul_ps(w[3], _mm_cvtepi32_ps(unpack(d, z)))));
  };
  *lo = half(_mm_unpacklo_epi16);
  *hi = half(_mm_unpackhi_epi16);
}
#endif

void SamplePatch(const Pyramid& p, int l, float x0, float y0, int side, float* out) {
  const Bilinear w(x0, y0);
  const size_t st = p.step(l);
  int j8 = 0;
#if defined(__SSE2__)
  j8 = side / 8 * 8;
  const __m128 wv[4] = {_mm_set1_ps(w.w00), _mm_set1_ps(w.w01), _mm_set1_ps(w.w10), _mm_set1_ps(w.w11)};
#endif
  for (int i = 0; i < side; ++i) {
    const uint8_t* r0 = p.ptr(l, w.iy + i, w.ix);
    const uint8_t* r1 = r0 + st;
    float* o = out + i * side;
#if defined(__SSE2__)
    for (int j = 0; j < j8; j += 8) {
      __m128 lo, hi;
      Bilinear8(r0 + j, r1 + j, wv, &lo, &hi);
      _mm_storeu_ps(o + j, lo);
      _mm_storeu_ps(o + j + 4, hi);
    }
#endif
    for (int j = j8; j < side; ++j) o[j] = w.w00 * r0[j] + w.w01 * r0[j + 1] + w.w10 * r1[j] + w.w11 * r1[j + 1];
  }
}

/// sum (J - I) gx and sum (J - I) gy over the window with J bilinear at (x0, y0) + (j, i).
void Mismatch(const Template& t, const Pyramid& to, int l, float x0, float y0, int win, float* b1, float* b2) {
  const Bilinear w(x0, y0);
  const size_t st = to.step(l);
  float s1 = 0, s2 = 0;
  int j8 = 0;
#if defined(__SSE2__)
  j8 = win / 8 * 8;
  const __m128 wv[4] = {_mm_set1_ps(w.w00), _mm_set1_ps(w.w01), _mm_set1_ps(w.w10), _mm_set1_ps(w.w11)};
  __m128 v1 = _mm_setzero_ps(), v2 = _mm_setzero_ps();
#endif
  for (int i = 0; i < win; ++i) {
    const uint8_t* r0 = to.ptr(l, w.iy + i, w.ix);
    const uint8_t* r1 = r0 + st;
    const int k0 = i * t.stride;
#if defined(__SSE2__)
    for (int j = 0; j < j8; j += 8) {
      __m128 lo, hi;
      Bilinear8(r0 + j, r1 + j, wv, &lo, &hi);
      const __m128 d0 = _mm_sub_ps(lo, _mm_load_ps(t.I + k0 + j)), d1 = _mm_sub_ps(hi, _mm_load_ps(t.I + k0 + j + 4));
      v1 = _mm_add_ps(v1, _mm_add_ps(_mm_mul_ps(d0, _mm_load_ps(t.gx + k0 + j)), _mm_mul_ps(d1, _mm_load_ps(t.gx + k0 + j + 4))));
      v2 = _mm_add_ps(v2, _mm_add_ps(_mm_mul_ps(d0, _mm_load_ps(t.gy + k0 + j)), _mm_mul_ps(d1, _mm_load_ps(t.gy + k0 + j + 4))));
    }
#endif
    for (int j = j8; j < win; ++j) {
      const float d = w.w00 * r0[j] + w.w01 * r0[j + 1] + w.w10 * r1[j] + w.w11 * r1[j + 1] - t.I[k0 + j];
      s1 += d * t.gx[k0 + j];
      s2 += d * t.gy[k0 + j];
    }
  }
#if defined(__SSE2__)
  alignas(16) float a[4], b[4];
  _mm_store_ps(a, v1);
  _mm_store_ps(b, v2);
  s1 += (a[0] + a[1]) + (a[2] + a[3]);
  s2 += (b[0] + b[1]) + (b[2] + b[3]);
#endif
  *b1 = s1;
  *b2 = s2;
}

#if defined(MAPLOC_LK_AVX2)
/// Mismatch with AVX2 + FMA (8 columns per instruction).
__attribute__((target("avx2,fma"))) void MismatchAvx2(const Template& t, const Pyramid& to, int l, float x0, float y0,
                                                       int win, float* b1, float* b2) {
  const Bilinear w(x0, y0);
  const size_t st = to.step(l);
  const int j8 = win / 8 * 8;
  const __m256 w00 = _mm256_set1_ps(w.w00), w01 = _mm256_set1_ps(w.w01), w10 = _mm256_set1_ps(w.w10),
               w11 = _mm256_set1_ps(w.w11);
  __m256 v1 = _mm256_setzero_ps(), v2 = _mm256_setzero_ps();
  float s1 = 0, s2 = 0;
#define MAPLOC_LOAD8(p) _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p))))
  for (int i = 0; i < win; ++i) {
    const uint8_t* r0 = to.ptr(l, w.iy + i, w.ix);
    const uint8_t* r1 = r0 + st;
    const int k0 = i * t.stride;
    for (int j = 0; j < j8; j += 8) {
      const __m256 J = _mm256_fmadd_ps(
          w00, MAPLOC_LOAD8(r0 + j),
          _mm256_fmadd_ps(w01, MAPLOC_LOAD8(r0 + j + 1),
                          _mm256_fmadd_ps(w10, MAPLOC_LOAD8(r1 + j), _mm256_mul_ps(w11, MAPLOC_LOAD8(r1 + j + 1)))));
      const __m256 d = _mm256_sub_ps(J, _mm256_loadu_ps(t.I + k0 + j));
      v1 = _mm256_fmadd_ps(d, _mm256_loadu_ps(t.gx + k0 + j), v1);
      v2 = _mm256_fmadd_ps(d, _mm256_loadu_ps(t.gy + k0 + j), v2);
    }
    for (int j = j8; j < win; ++j) {
      const float d = w.w00 * r0[j] + w.w01 * r0[j + 1] + w.w10 * r1[j] + w.w11 * r1[j + 1] - t.I[k0 + j];
      s1 += d * t.gx[k0 + j];
      s2 += d * t.gy[k0 + j];
    }
  }
#undef MAPLOC_LOAD8
  alignas(32) float a[8], b[8];
  _mm256_store_ps(a, v1);
  _mm256_store_ps(b, v2);
  *b1 = s1 + ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]));
  *b2 = s2 + ((b[0] + b[1]) + (b[2] + b[3])) + ((b[4] + b[5]) + (b[6] + b[7]));
}

bool HaveAvx2Fma() {
  // __builtin_cpu_init first: this may run before the CPU detection's own constructor.
  static const bool have = (__builtin_cpu_init(), __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"));
  return have;
}
#endif

/// Gauss-Newton steps on level l from *q; false when the window leaves the level.
bool IterateLevel(const Template& t, const Pyramid& to, int l, int win, const LkOptions& o, cv::Point2f* q) {
  const float half = static_cast<float>(win / 2);
  const float eps2 = o.eps_px * o.eps_px;
  cv::Point2f prev_delta(0, 0);
  const int iterations = l > 0 ? std::max(1, o.iterations / 2) : o.iterations;
  for (int it = 0; it < iterations; ++it) {
    const float x0 = q->x - half, y0 = q->y - half;
    if (!Readable(to, l, x0, y0, win)) return false;
    float b1 = 0, b2 = 0;
#if defined(MAPLOC_LK_AVX2)
    if (HaveAvx2Fma())
      MismatchAvx2(t, to, l, x0, y0, win, &b1, &b2);
    else
#endif
      Mismatch(t, to, l, x0, y0, win, &b1, &b2);
    const cv::Point2f delta((t.a12 * b2 - t.a22 * b1) / t.det, (t.a12 * b1 - t.a11 * b2) / t.det);
    *q += delta;
    if (delta.dot(delta) <= eps2) break;
    // Oscillation between two positions (as OpenCV): take the midpoint.
    if (it > 0 && std::abs(delta.x + prev_delta.x) < 0.01f && std::abs(delta.y + prev_delta.y) < 0.01f) {
      *q -= delta * 0.5f;
      break;
    }
    prev_delta = delta;
  }
  return true;
}

bool TrackPoint(const Pyramid& from, const Pyramid& to, cv::Point2f p0, cv::Point2f* next, int max_level,
                const LkOptions& o) {
  const int win = o.window, side = win + 2;
  const float half = static_cast<float>(win / 2);
  float patch[kMaxPatch * kMaxPatch];
  Template t;
  cv::Point2f q = *next * (1.0f / static_cast<float>(1 << max_level));
  for (int l = max_level; l >= 0; --l) {
    if (l < max_level) q *= 2.0f;
    const float s = 1.0f / static_cast<float>(1 << l);
    const float tx = p0.x * s - half - 1, ty = p0.y * s - half - 1;
    // A coarse level that cannot hold the template is skipped (the finer ones still track).
    if (!Readable(from, l, tx, ty, side)) {
      if (l == 0) return false;
      continue;
    }
    SamplePatch(from, l, tx, ty, side, patch);
    if (!t.Build(patch, win, o.min_eigen)) {
      if (l == 0) return false;
      continue;
    }
    if (!IterateLevel(t, to, l, win, o, &q) && l == 0) return false;
  }
  if (!(std::isfinite(q.x) && std::isfinite(q.y))) return false;
  *next = q;
  return true;
}
}  // namespace

cv::Mat Pyramid::Level(int l) const {
  return full_[l](cv::Rect(border_, border_, size_[l].width, size_[l].height));
}

void Pyramid::Build(const cv::Mat& image, int max_level, int border_px) {
  levels_ = std::min(max_level + 1, kMaxLevels);
  border_ = std::max(border_px, 3);  // the downsampling reads 3 px beyond a level
  if (static_cast<int>(full_.size()) < levels_) full_.resize(levels_);
  const int B = border_;
  size_[0] = image.size();
  for (int l = 1; l < levels_; ++l) size_[l] = cv::Size((size_[l - 1].width + 1) / 2, (size_[l - 1].height + 1) / 2);
  for (int l = 0; l < levels_; ++l) full_[l].create(size_[l].height + 2 * B, size_[l].width + 2 * B, CV_8UC1);
  auto row = [&](int l, int y) { return full_[l].ptr<uint8_t>(y + B) + B; };
  auto fill_border = [&](int l) {
    const int w = size_[l].width, h = size_[l].height;
    // Reflected about the edge pixel (OpenCV's BORDER_REFLECT_101); replicated where a level
    // is narrower than the border.
    auto mirror = [](int i, int n) {
      if (n == 1) return 0;
      while (i < 0 || i >= n) i = i < 0 ? -i : 2 * (n - 1) - i;
      return i;
    };
    for (int y = 0; y < h; ++y) {
      uint8_t* r = row(l, y);
      for (int k = 1; k <= B; ++k) {
        r[-k] = r[mirror(-k, w)];
        r[w - 1 + k] = r[mirror(w - 1 + k, w)];
      }
    }
    for (int y = 1; y <= B; ++y) {
      std::memcpy(row(l, -y) - B, row(l, mirror(-y, h)) - B, w + 2 * B);
      std::memcpy(row(l, h - 1 + y) - B, row(l, mirror(h - 1 + y, h)) - B, w + 2 * B);
    }
  };
  for (int y = 0; y < size_[0].height; ++y) std::memcpy(row(0, y), image.ptr<uint8_t>(y), size_[0].width);
  fill_border(0);
  for (int l = 1; l < levels_; ++l) {
    const int wd = size_[l].width, hd = size_[l].height;
    const size_t n = static_cast<size_t>(2 * wd + 4);
    if (row_.size() < n) row_.resize(n);
    uint16_t* v = row_.data();
    for (int y = 0; y < hd; ++y) {
      // Vertical [1 4 6 4 1] over source columns -2 .. 2 wd + 1, then horizontal and subsample.
      const uint8_t *a = row(l - 1, 2 * y - 2) - 2, *b = row(l - 1, 2 * y - 1) - 2, *c = row(l - 1, 2 * y) - 2;
      const uint8_t *e = row(l - 1, 2 * y + 1) - 2, *f = row(l - 1, 2 * y + 2) - 2;
      for (size_t x = 0; x < n; ++x) v[x] = static_cast<uint16_t>(a[x] + 4 * (b[x] + e[x]) + 6 * c[x] + f[x]);
      uint8_t* d = row(l, y);
      for (int x = 0; x < wd; ++x) {
        const uint16_t* s = v + 2 * x;
        d[x] = static_cast<uint8_t>((s[0] + 4 * (s[1] + s[3]) + 6 * s[2] + s[4] + 128) >> 8);
      }
    }
    fill_border(l);
  }
}

void TrackLk(const Pyramid& from, const Pyramid& to, const cv::Point2f* prev, cv::Point2f* next, uint8_t* status,
             size_t n, int max_level, const LkOptions& options) {
  const int top = std::max(0, std::min({max_level, from.levels() - 1, to.levels() - 1}));
  for (size_t i = 0; i < n; ++i) status[i] = TrackPoint(from, to, prev[i], &next[i], top, options) ? 1 : 0;
}

}  // namespace maploc::vo
