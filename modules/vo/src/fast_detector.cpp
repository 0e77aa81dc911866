// FAST-9 corners (Rosten and Drummond, ECCV 2006: 9 contiguous pixels of the 16 on a radius-3
// circle all brighter than centre + t or all darker than centre - t) with the usual score (the
// largest t for which the pixel stays a corner) and 3x3 non-maximum suppression, computed only
// inside the buckets that still need features. The score orders corners as OpenCV's cv::FAST
// does (its score is this one minus 1), so the selection is the same, without its per-call row
// buffers and keypoint vector.
#include <algorithm>
#include <cstddef>
#include <cstring>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define MAPLOC_FAST_AVX2 1  // a 32-pixel variant, chosen at run time when the CPU has AVX2
#endif

#include "maploc/vo/stereo_odometry.hpp"

namespace maploc::vo {

namespace {
// The circle in order (x, y), so that contiguous indices are neighbours on the circle.
constexpr int kCircle[16][2] = {{0, 3},  {1, 3},   {2, 2},   {3, 1},   {3, 0},  {3, -1}, {2, -2}, {1, -3},
                                {0, -3}, {-1, -3}, {-2, -2}, {-3, -1}, {-3, 0}, {-3, 1}, {-2, 2}, {-1, 3}};

bool HasArcOf9(unsigned m) {
  const unsigned m2 = m | (m << 16);  // the circle unrolled twice: an arc may wrap
  const unsigned r2 = m2 & (m2 >> 1), r4 = r2 & (r2 >> 2), r8 = r4 & (r4 >> 4);
  return (r8 & (m2 >> 8)) != 0;
}

/// 0 for no corner, else the largest arc minimum (> t) of the brighter or darker arcs of 9.
int FastScore(const uint8_t* c, const std::ptrdiff_t* off, int t) {
  const int v = c[0], hi = v + t, lo = v - t;
  const int p0 = c[off[0]], p4 = c[off[4]], p8 = c[off[8]], p12 = c[off[12]];
  // Every arc of 9 holds one of circle points 0 / 8 and one of 4 / 12.
  const bool bright = (p0 > hi || p8 > hi) && (p4 > hi || p12 > hi);
  const bool dark = (p0 < lo || p8 < lo) && (p4 < lo || p12 < lo);
  if (!bright && !dark) return 0;
  int d[16];
  unsigned mb = 0, md = 0;
  for (int k = 0; k < 16; ++k) {
    d[k] = c[off[k]] - v;
    if (d[k] > t) mb |= 1u << k;
    if (d[k] < -t) md |= 1u << k;
  }
  const bool is_bright = HasArcOf9(mb), is_dark = HasArcOf9(md);
  if (!is_bright && !is_dark) return 0;
  // Minimum (maximum) of every arc of 9 by doubling: runs of 2, 4, 8, then 8 + 1.
  int e[25];
  for (int k = 0; k < 25; ++k) e[k] = d[k & 15];
  int best = t;
  if (is_bright) {
    int m[24];
    for (int k = 0; k < 24; ++k) m[k] = std::min(e[k], e[k + 1]);
    for (int k = 0; k < 22; ++k) m[k] = std::min(m[k], m[k + 2]);
    for (int k = 0; k < 18; ++k) m[k] = std::min(m[k], m[k + 4]);
    for (int k = 0; k < 16; ++k) best = std::max(best, std::min(m[k], e[k + 8]));
  }
  if (is_dark) {
    int m[24];
    for (int k = 0; k < 24; ++k) m[k] = std::max(e[k], e[k + 1]);
    for (int k = 0; k < 22; ++k) m[k] = std::max(m[k], m[k + 2]);
    for (int k = 0; k < 18; ++k) m[k] = std::max(m[k], m[k + 4]);
    for (int k = 0; k < 16; ++k) best = std::max(best, -std::max(m[k], e[k + 8]));
  }
  return best;
}
#if defined(__SSE2__)
/// Largest arc minimum over the 16 arcs of 9 of e[0..24] (the circle unrolled), per byte lane:
/// minima of runs of 2, 4, 8, then 8 + 1.
inline __m128i MaxArcMin(const __m128i* e) {
  __m128i m[24];
  for (int k = 0; k < 24; ++k) m[k] = _mm_min_epu8(e[k], e[k + 1]);
  for (int k = 0; k < 22; ++k) m[k] = _mm_min_epu8(m[k], m[k + 2]);
  for (int k = 0; k < 18; ++k) m[k] = _mm_min_epu8(m[k], m[k + 4]);
  __m128i best = _mm_setzero_si128();
  for (int k = 0; k < 16; ++k) best = _mm_max_epu8(best, _mm_min_epu8(m[k], e[k + 8]));
  return best;
}
#endif

/// Scores of the 16 pixels c[0..15] into score[0..15] (FastScore, 0 for no corner); returns the
/// bit mask of the corners. c[off[k] + 15] must be readable.
unsigned Score16(const uint8_t* c, const std::ptrdiff_t* off, int t, uint8_t* score) {
#if defined(__SSE2__)
  auto load = [&](std::ptrdiff_t o) { return _mm_loadu_si128(reinterpret_cast<const __m128i*>(c + o)); };
  const __m128i t8 = _mm_set1_epi8(static_cast<char>(t));
  const __m128i v = load(0);
  const __m128i hi = _mm_adds_epu8(v, t8), lo = _mm_subs_epu8(v, t8);
  // Saturating differences: non-zero exactly where p > v + t (bright) or p < v - t (dark).
  const __m128i p0 = load(off[0]), p4 = load(off[4]), p8 = load(off[8]), p12 = load(off[12]);
  const __m128i b = _mm_min_epu8(_mm_max_epu8(_mm_subs_epu8(p0, hi), _mm_subs_epu8(p8, hi)),
                                 _mm_max_epu8(_mm_subs_epu8(p4, hi), _mm_subs_epu8(p12, hi)));
  const __m128i d = _mm_min_epu8(_mm_max_epu8(_mm_subs_epu8(lo, p0), _mm_subs_epu8(lo, p8)),
                                 _mm_max_epu8(_mm_subs_epu8(lo, p4), _mm_subs_epu8(lo, p12)));
  if (_mm_movemask_epi8(_mm_cmpeq_epi8(_mm_max_epu8(b, d), _mm_setzero_si128())) == 0xFFFF) return 0;
  // The score: the largest arc minimum of the brighter (p - v) and darker (v - p) differences,
  // saturated at 0; a corner when it exceeds t.
  __m128i eb[25], ed[25];
  for (int k = 0; k < 16; ++k) {
    const __m128i p = load(off[k]);
    eb[k] = _mm_subs_epu8(p, v);
    ed[k] = _mm_subs_epu8(v, p);
  }
  for (int k = 16; k < 25; ++k) {
    eb[k] = eb[k - 16];
    ed[k] = ed[k - 16];
  }
  const __m128i best = _mm_max_epu8(MaxArcMin(eb), MaxArcMin(ed));
  const __m128i not_corner = _mm_cmpeq_epi8(_mm_subs_epu8(best, t8), _mm_setzero_si128());
  _mm_storeu_si128(reinterpret_cast<__m128i*>(score), _mm_andnot_si128(not_corner, best));
  return ~static_cast<unsigned>(_mm_movemask_epi8(not_corner)) & 0xFFFFu;
#else
  unsigned m = 0;
  for (int i = 0; i < 16; ++i) {
    score[i] = static_cast<uint8_t>(std::min(FastScore(c + i, off, t), 255));
    if (score[i]) m |= 1u << i;
  }
  return m;
#endif
}

#if defined(MAPLOC_FAST_AVX2)
__attribute__((target("avx2"))) inline __m256i MaxArcMin32(const __m256i* e) {
  __m256i m[24];
  for (int k = 0; k < 24; ++k) m[k] = _mm256_min_epu8(e[k], e[k + 1]);
  for (int k = 0; k < 22; ++k) m[k] = _mm256_min_epu8(m[k], m[k + 2]);
  for (int k = 0; k < 18; ++k) m[k] = _mm256_min_epu8(m[k], m[k + 4]);
  __m256i best = _mm256_setzero_si256();
  for (int k = 0; k < 16; ++k) best = _mm256_max_epu8(best, _mm256_min_epu8(m[k], e[k + 8]));
  return best;
}

/// Score16 for 32 pixels with AVX2.
__attribute__((target("avx2"))) unsigned Score32(const uint8_t* c, const std::ptrdiff_t* off, int t, uint8_t* score) {
#define load(o) _mm256_loadu_si256(reinterpret_cast<const __m256i*>(c + (o)))  // lambdas lose the target
  const __m256i t8 = _mm256_set1_epi8(static_cast<char>(t)), zero = _mm256_setzero_si256();
  const __m256i v = load(0);
  const __m256i hi = _mm256_adds_epu8(v, t8), lo = _mm256_subs_epu8(v, t8);
  const __m256i p0 = load(off[0]), p4 = load(off[4]), p8 = load(off[8]), p12 = load(off[12]);
  const __m256i b = _mm256_min_epu8(_mm256_max_epu8(_mm256_subs_epu8(p0, hi), _mm256_subs_epu8(p8, hi)),
                                    _mm256_max_epu8(_mm256_subs_epu8(p4, hi), _mm256_subs_epu8(p12, hi)));
  const __m256i d = _mm256_min_epu8(_mm256_max_epu8(_mm256_subs_epu8(lo, p0), _mm256_subs_epu8(lo, p8)),
                                    _mm256_max_epu8(_mm256_subs_epu8(lo, p4), _mm256_subs_epu8(lo, p12)));
  if (static_cast<unsigned>(_mm256_movemask_epi8(_mm256_cmpeq_epi8(_mm256_max_epu8(b, d), zero))) == 0xFFFFFFFFu)
    return 0;
  __m256i eb[25], ed[25];
  for (int k = 0; k < 16; ++k) {
    const __m256i p = load(off[k]);
    eb[k] = _mm256_subs_epu8(p, v);
    ed[k] = _mm256_subs_epu8(v, p);
  }
  for (int k = 16; k < 25; ++k) {
    eb[k] = eb[k - 16];
    ed[k] = ed[k - 16];
  }
  const __m256i best = _mm256_max_epu8(MaxArcMin32(eb), MaxArcMin32(ed));
  const __m256i not_corner = _mm256_cmpeq_epi8(_mm256_subs_epu8(best, t8), zero);
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(score), _mm256_andnot_si256(not_corner, best));
  return ~static_cast<unsigned>(_mm256_movemask_epi8(not_corner));
#undef load
}

bool HaveAvx2() {
  // __builtin_cpu_init first: this may run before the CPU detection's own constructor.
  static const bool have = (__builtin_cpu_init(), __builtin_cpu_supports("avx2"));
  return have;
}
#endif

/// Scores of the corners of row y, columns [xa, xb), into s[x] (a row of the zeroed score map).
/// Calls emit(x, score) for each corner.
template <typename Emit>
void ScoreRow(const cv::Mat& img, int y, int xa, int xb, const std::ptrdiff_t* off, int t, uint8_t* s, Emit emit) {
  const uint8_t* r = img.ptr<uint8_t>(y);
  auto score = [&](int x) {
    if (const int v = FastScore(r + x, off, t)) {
      s[x] = static_cast<uint8_t>(std::min(v, 255));
      emit(x, v);
    }
  };
  int x = xa;
  uint8_t sc[32];
#if defined(MAPLOC_FAST_AVX2)
  if (HaveAvx2()) {
    for (; x + 32 <= xb && x + 35 <= img.cols; x += 32) {
      for (unsigned m = Score32(r + x, off, t, sc); m; m &= m - 1) {
        const int i = __builtin_ctz(m);
        s[x + i] = sc[i];
        emit(x + i, sc[i]);
      }
    }
  }
#endif
  // 16 at a time while the rightmost circle pixel (x + 15 + 3) stays inside the row.
  for (; x + 16 <= xb && x + 19 <= img.cols; x += 16) {
    for (unsigned m = Score16(r + x, off, t, sc); m; m &= m - 1) {
      const int i = __builtin_ctz(m);
      s[x + i] = sc[i];
      emit(x + i, sc[i]);
    }
  }
  for (; x < xb; ++x) score(x);
}
}  // namespace

void BucketedDetector::CountExisting(const std::vector<cv::Point2f>& pts) {
  count_.assign(static_cast<size_t>(grid_.width * grid_.height), 0);
  occ_.assign(static_cast<size_t>(occ_cols_ * occ_rows_), 0);
  for (const auto& p : pts) {
    const int bx = std::clamp(static_cast<int>(p.x) / bucket_, 0, grid_.width - 1);
    const int by = std::clamp(static_cast<int>(p.y) / bucket_, 0, grid_.height - 1);
    ++count_[by * grid_.width + bx];
    const int cx = static_cast<int>(p.x) / cell_ + 1, cy = static_cast<int>(p.y) / cell_ + 1;
    if (cx >= 1 && cy >= 1 && cx < occ_cols_ - 1 && cy < occ_rows_ - 1) occ_[cy * occ_cols_ + cx] = 1;
  }
}

void BucketedDetector::ScanBand(const cv::Mat& img, const cv::Size& full, int by, bool use_half, const StereoParams& p,
                                const std::ptrdiff_t* off) {
  // Full-resolution coordinate a (a bucket or border edge) -> first detection pixel at or after it.
  auto to_det = [&](int a) { return use_half ? (a + 1) / 2 : a; };
  const int b = bucket_, cols = grid_.width, border = p.border_px;
  corners_.clear();
  const int y0 = std::max(to_det(std::max(by * b, border)), 3);
  const int y1 = std::min(to_det(std::min((by + 1) * b, full.height - border)), img.rows - 3);
  if (y0 >= y1) return;
  for (int bx = 0; bx < cols;) {
    if (count_[by * cols + bx] >= p.max_per_bucket) {
      ++bx;
      continue;
    }
    int bx1 = bx + 1;
    while (bx1 < cols && count_[by * cols + bx1] < p.max_per_bucket) ++bx1;
    const int x0 = std::max(to_det(std::max(bx * b, border)), 3);
    const int x1 = std::min(to_det(std::min(bx1 * b, full.width - border)), img.cols - 3);
    bx = bx1;
    if (x0 >= x1) continue;
    // Scores with a 1 px margin for the suppression (0 for no corner and outside the
    // FAST-able area); the corners of the run proper are the candidates.
    const int xa = std::max(x0 - 1, 3), xb = std::min(x1 + 1, img.cols - 3);
    for (int y = std::max(y0 - 1, 3); y < std::min(y1 + 1, img.rows - 3); ++y) {
      const bool inner = y >= y0 && y < y1;
      ScoreRow(img, y, xa, xb, off, p.fast_threshold, score_.ptr<uint8_t>(y), [&](int x, int v) {
        if (!inner || x < x0 || x >= x1) return;
        const float fx = static_cast<float>(x), fy = static_cast<float>(y);
        const cv::Point2f pt = use_half ? cv::Point2f(2 * fx + 0.5f, 2 * fy + 0.5f) : cv::Point2f(fx, fy);
        const int bucket = by * cols + std::min(static_cast<int>(pt.x) / b, cols - 1);
        corners_.push_back({v, bucket, x, y, pt});
      });
    }
  }
}

void BucketedDetector::SuppressNonMaxima() {
  size_t kept = 0;
  for (size_t k = 0; k < corners_.size(); ++k) {
    const Corner& c = corners_[k];
    const int v = std::min(c.score, 255);
    const uint8_t* a = score_.ptr<uint8_t>(c.y - 1) + c.x;
    const uint8_t* m = score_.ptr<uint8_t>(c.y) + c.x;
    const uint8_t* n = score_.ptr<uint8_t>(c.y + 1) + c.x;
    if (v <= a[-1] || v <= a[0] || v <= a[1] || v <= m[-1] || v <= m[1] || v <= n[-1] || v <= n[0] || v <= n[1])
      continue;
    corners_[kept] = c;
    corners_[kept].order = static_cast<int>(kept);
    ++kept;
  }
  corners_.resize(kept);
}

void BucketedDetector::InsertBand(int max_per_bucket, std::vector<cv::Point2f>* pts) {
  // Bucket by bucket, strongest first (ties in scan order).
  std::sort(corners_.begin(), corners_.end(), [](const Corner& p, const Corner& q) {
    if (p.bucket != q.bucket) return p.bucket < q.bucket;
    if (p.score != q.score) return p.score > q.score;
    return p.order < q.order;
  });
  for (const Corner& c : corners_) {
    if (count_[c.bucket] >= max_per_bucket) continue;
    const int cx = static_cast<int>(c.pt.x) / cell_ + 1, cy = static_cast<int>(c.pt.y) / cell_ + 1;
    bool free = true;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) free = free && !occ_[(cy + dy) * occ_cols_ + cx + dx];
    if (!free) continue;
    ++count_[c.bucket];
    occ_[cy * occ_cols_ + cx] = 1;
    pts->push_back(c.pt);
  }
}

void BucketedDetector::Detect(const cv::Mat& left, const StereoParams& params, std::vector<cv::Point2f>* pts,
                              const cv::Mat& half) {
  bucket_ = params.bucket_px;
  grid_ = cv::Size((left.cols + bucket_ - 1) / bucket_, (left.rows + bucket_ - 1) / bucket_);
  // Occupancy at the minimum feature distance: a new corner needs its cell and the 8 around free.
  cell_ = std::max(1, params.min_feature_distance_px);
  occ_cols_ = left.cols / cell_ + 2;
  occ_rows_ = left.rows / cell_ + 2;
  // A band's corners: at most its pixels (no growth after the first call).
  corners_.reserve(static_cast<size_t>(bucket_) * static_cast<size_t>(left.cols));
  CountExisting(*pts);
  // Corners of the half-resolution image (4x fewer pixels) map to 2 x + 0.5: LK tracks the
  // patch, not the corner, so a 1 px (full-resolution) location offset costs nothing downstream.
  const bool use_half = !half.empty();
  const cv::Mat& img = use_half ? half : left;
  std::ptrdiff_t off[16];
  for (int k = 0; k < 16; ++k)
    off[k] = static_cast<std::ptrdiff_t>(kCircle[k][1]) * static_cast<std::ptrdiff_t>(img.step[0]) + kCircle[k][0];
  // FAST scores of the scanned pixels, 0 elsewhere (zeroed once per call, buffer reused).
  score_.create(img.rows, img.cols, CV_8UC1);
  std::memset(score_.data, 0, score_.total());  // create() makes a continuous buffer
  // Band by band of buckets: each band's rows are scanned once over the runs of buckets that
  // still need features (long rows keep the 32-pixel loop busy).
  for (int by = 0; by < grid_.height; ++by) {
    ScanBand(img, left.size(), by, use_half, params, off);
    SuppressNonMaxima();
    InsertBand(params.max_per_bucket, pts);
  }
}

void DetectBucketed(const cv::Mat& image, const StereoParams& params, std::vector<cv::Point2f>* pts,
                    const cv::Mat& half) {
  BucketedDetector detector;
  detector.Detect(image, params, pts, half);
}

}  // namespace maploc::vo
