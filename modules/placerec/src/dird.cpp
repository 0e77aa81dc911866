// DIRD / DIRD+ extraction (algorithms.md §1.2, §1.3, §1.4).
#include "maploc/placerec/dird.hpp"

#include <cmath>
#include <limits>

#include <emmintrin.h>
#include <opencv2/imgproc.hpp>

#include "maploc/common/error.hpp"

namespace maploc::placerec {
namespace {

constexpr int kLevels = 4;
constexpr int kChannels = 12;  // 4 levels x (H1, H2, H3)
constexpr int kFineSamples = 12;
// Fine sampling pattern (row, col) relative to a cell centre, §1.2.
constexpr int kFineOffsets[kFineSamples][2] = {{0, 0},  {-3, 0}, {-2, -2}, {-1, -3}, {2, -2}, {5, 0},
                                               {-1, 1}, {0, 1},  {2, 1},   {2, 2},   {-1, 3}, {-1, 5}};
constexpr int kCellSpacingPx = 13;  // 3 x 3 coarse cells, centres at -13, 0, +13

// Area-resampling taps along one axis: output i covers input [i f, (i + 1) f), f = n_in / n_out;
// the weight of input j is its overlap with that interval divided by f, in 8-bit fixed point with
// the weights of every output summing to exactly 256 (so a grey offset passes through exactly).
struct Taps {
  std::vector<int> first;         // per output: first input index
  std::vector<int> count;         // per output: number of taps
  std::vector<int> offset;        // per output: start in weights
  std::vector<uint16_t> weights;  // concatenated, x 256
};

Taps AreaTaps(int n_in, int n_out) {
  Taps t;
  const double f = static_cast<double>(n_in) / n_out;
  for (int i = 0; i < n_out; ++i) {
    const double a = i * f, b = (i + 1) * f;
    const int j0 = static_cast<int>(std::floor(a)), j1 = std::min(n_in - 1, static_cast<int>(std::ceil(b)) - 1);
    t.first.push_back(j0);
    t.offset.push_back(static_cast<int>(t.weights.size()));
    int sum = 0, largest = 0;
    for (int j = j0; j <= j1; ++j) {
      const double w = (std::min(b, j + 1.0) - std::max(a, static_cast<double>(j))) / f;
      const int q = static_cast<int>(std::lround(256.0 * w));
      t.weights.push_back(static_cast<uint16_t>(q));
      sum += q;
      if (q > t.weights[t.offset.back() + largest]) largest = j - j0;
    }
    t.weights[t.offset.back() + largest] = static_cast<uint16_t>(t.weights[t.offset.back() + largest] + 256 - sum);
    t.count.push_back(j1 - j0 + 1);
  }
  return t;
}

// Separable area resampling of an 8-bit image: vertical taps on whole rows in 16-bit SSE2
// arithmetic (sum of weights 256, so 255 x 256 fits), then horizontal taps on the few output rows.
// cv::resize(INTER_AREA) takes ~0.9 ms for 1024 x 768 -> 192 x 192 (non-integer ratio).
void AreaResample(const cv::Mat& src, int out_w, int out_h, cv::Mat* dst, std::vector<uint16_t>* acc_buf) {
  // Taps depend only on the sizes: cached per thread so that steady-state extraction does not
  // allocate (a camera's image size does not change between frames).
  struct Cache {
    int in_w = -1, in_h = -1, out_w = -1, out_h = -1;
    Taps tx, ty;
  };
  thread_local Cache cache;
  if (cache.in_w != src.cols || cache.in_h != src.rows || cache.out_w != out_w || cache.out_h != out_h) {
    cache.tx = AreaTaps(src.cols, out_w);
    cache.ty = AreaTaps(src.rows, out_h);
    cache.in_w = src.cols, cache.in_h = src.rows, cache.out_w = out_w, cache.out_h = out_h;
  }
  const Taps& tx = cache.tx;
  const Taps& ty = cache.ty;
  dst->create(out_h, out_w, CV_8UC1);
  const int cols = src.cols;
  acc_buf->resize(static_cast<size_t>(cols) + 16);
  uint16_t* acc = acc_buf->data();
  const __m128i zero = _mm_setzero_si128();
  for (int r = 0; r < out_h; ++r) {
    std::fill(acc, acc + cols, uint16_t(0));
    for (int k = 0; k < ty.count[r]; ++k) {
      const uint16_t w = ty.weights[ty.offset[r] + k];
      const uint8_t* s = src.ptr<uint8_t>(ty.first[r] + k);
      const __m128i wv = _mm_set1_epi16(static_cast<short>(w));
      int c = 0;
      for (; c + 16 <= cols; c += 16) {
        const __m128i px = _mm_loadu_si128(reinterpret_cast<const __m128i*>(s + c));
        __m128i* a = reinterpret_cast<__m128i*>(acc + c);
        const __m128i lo = _mm_mullo_epi16(_mm_unpacklo_epi8(px, zero), wv);
        const __m128i hi = _mm_mullo_epi16(_mm_unpackhi_epi8(px, zero), wv);
        _mm_storeu_si128(a, _mm_add_epi16(_mm_loadu_si128(a), lo));
        _mm_storeu_si128(a + 1, _mm_add_epi16(_mm_loadu_si128(a + 1), hi));
      }
      for (; c < cols; ++c) acc[c] = static_cast<uint16_t>(acc[c] + w * s[c]);
    }
    uint8_t* d = dst->ptr<uint8_t>(r);
    for (int c = 0; c < out_w; ++c) {
      uint32_t v = 0;
      const uint16_t* w = &tx.weights[tx.offset[c]];
      const uint16_t* a = acc + tx.first[c];
      for (int k = 0; k < tx.count[c]; ++k) v += uint32_t(w[k]) * a[k];
      d[c] = static_cast<uint8_t>((v + 32768u) >> 16);  // weights sum to 256 x 256: no overflow past 255
    }
  }
}

}  // namespace

bool DirdParams::Validate(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  // The upper bound (100 tiles, far above any sensor's width) keeps DirdDescriptorBytes inside int:
  // a damaged database header claimed a 155189264 px wide working image.
  constexpr int kMaxWorkPx = 100 * kDirdTilePx;
  if (work_width <= 0 || work_width % kDirdTilePx != 0 || work_width > kMaxWorkPx)
    return fail("dird.work_width must be a positive multiple of 48 px up to " + std::to_string(kMaxWorkPx) + ", got " +
                std::to_string(work_width));
  if (work_height <= 0 || work_height % kDirdTilePx != 0 || work_height > kMaxWorkPx)
    return fail("dird.work_height must be a positive multiple of 48 px up to " + std::to_string(kMaxWorkPx) + ", got " +
                std::to_string(work_height));
  if (!(norm_eps > 0.f)) return fail("dird.norm_eps must be > 0 grey levels");
  if (pooling == DirdPooling::kDense && mode == DirdMode::kCompat)
    return fail("dird.pooling dense needs the improved mode (compat reproduces the reference)");
  if (pooling == DirdPooling::kDense && (dense_stride_px < 1 || (kDirdTilePx / 3) % dense_stride_px != 0))
    return fail("dird.dense_stride_px must divide the 16 px cell, got " + std::to_string(dense_stride_px));
  return true;
}

int DirdDescriptorBytes(const DirdParams& p) {
  return (p.work_width / kDirdTilePx) * (p.work_height / kDirdTilePx) * kDirdBytesPerKeypoint;
}

uint8_t DirdQuantise(float f) {
  if (!std::isfinite(f)) return 0;  // cvttss2si gives INT_MIN, clamped to 0 by the reference
  const float v = 10.f * f + 100.f;
  if (v <= 0.f) return 0;  // int() truncates toward zero: (-1, 0) -> 0 as well
  if (v >= 255.f) return 255;
  return static_cast<uint8_t>(static_cast<int>(v));
}

DirdExtractor::DirdExtractor(const DirdParams& params) : params_(params) {
  std::string err;
  if (!params_.Validate(&err)) throw Error("DIRD parameters: " + err);
  descriptor_bytes_ = DirdDescriptorBytes(params_);
  // The pooling reaches 8..(W - 6) px; Haar boxes reach 8 px further. Improved mode pads by 8 px
  // (replicated border) so every pooled pixel has a real response; compat mode keeps the
  // reference's zero responses outside the margin instead.
  pad_ = params_.mode == DirdMode::kImproved ? kDirdMarginPx : 0;
}

void DirdExtractor::Resample(const cv::Mat& src, cv::Mat* out, bool is_mask) {
  const int W = params_.work_width, H = params_.work_height;
  if (params_.mode == DirdMode::kCompat) {
    // Reference: nearest neighbour u' = floor(u * W_in / W).
    out->create(H, W, CV_8UC1);
    for (int r = 0; r < H; ++r) {
      const uint8_t* s = src.ptr<uint8_t>(static_cast<int>(static_cast<int64_t>(r) * src.rows / H));
      uint8_t* d = out->ptr<uint8_t>(r);
      for (int c = 0; c < W; ++c) d[c] = s[static_cast<int64_t>(c) * src.cols / W];
    }
  } else {
    // Area filter against aliasing (quirk 1.3.3).
    AreaResample(src, W, H, out, &acc_);
  }
  if (is_mask) cv::threshold(*out, *out, 127, 255, cv::THRESH_BINARY);
}

void DirdExtractor::BuildIntegral() {
  // cv::integral's layout is ours: (H + 1) x (W + 1) with a zero first row and column.
  const cv::Mat* src = &work_;
  if (pad_ > 0) {
    cv::copyMakeBorder(work_, padded_, pad_, pad_, pad_, pad_, cv::BORDER_REPLICATE);
    src = &padded_;
  }
  cv::integral(*src, integral_, CV_32S);
  int_stride_ = integral_.cols;
  if (has_mask_) {
    // Count masked pixels: integrate (mask == 0).
    cv::Mat masked = work_mask_ == 0, padded_mask;
    if (pad_ > 0) {
      cv::copyMakeBorder(masked, padded_mask, pad_, pad_, pad_, pad_, cv::BORDER_REPLICATE);
      masked = padded_mask;
    }
    masked /= 255;
    cv::integral(masked, mask_integral_, CV_32S);
  }
}

void DirdExtractor::ResponseAt(int x, int y, float r[12]) const {
  const int W = params_.work_width, H = params_.work_height;
  for (int j = 0; j < kChannels; ++j) r[j] = 0.f;
  if (params_.mode == DirdMode::kCompat &&
      (x < kDirdMarginPx || y < kDirdMarginPx || x > W - 1 - kDirdMarginPx || y > H - 1 - kDirdMarginPx))
    return;  // the reference computes responses for 8..W-9 only (quirk 1.3.4)
  if (x < -pad_ + kDirdMarginPx - 1 || y < -pad_ + kDirdMarginPx - 1 || x > W - 1 + pad_ - kDirdMarginPx ||
      y > H - 1 + pad_ - kDirdMarginPx)
    return;  // outside the integrable area (only reachable through ResponseAt in tests)
  const int stride = int_stride_;
  // Inclusive integral at working (x, y): boxes are (x0, x1] x (y0, y1].
  auto at = [&](const cv::Mat& ii, int xx, int yy) {
    return reinterpret_cast<const int32_t*>(ii.data)[static_cast<size_t>(yy + pad_ + 1) * stride + (xx + pad_ + 1)];
  };
  auto box = [&](const cv::Mat& ii, int x0, int x1, int y0, int y1) {
    return at(ii, x1, y1) - at(ii, x0, y1) - at(ii, x1, y0) + at(ii, x0, y0);
  };
  for (int i = 0; i < kLevels; ++i) {
    const int b = 2 << i, h = b / 2;
    if (has_mask_ && box(mask_integral_, x - h, x + h, y - h, y + h) > 0) continue;  // masked support
    const int32_t tl = box(integral_, x - h, x, y - h, y), tr = box(integral_, x, x + h, y - h, y);
    const int32_t bl = box(integral_, x - h, x, y, y + h), br = box(integral_, x, x + h, y, y + h);
    const float inv_area = 1.f / static_cast<float>(b * b);
    r[3 * i + 0] = static_cast<float>(tl + bl - tr - br) * inv_area;  // H1: left - right
    r[3 * i + 1] = static_cast<float>(tl + tr - bl - br) * inv_area;  // H2: top - bottom
    r[3 * i + 2] = static_cast<float>(tl + br - tr - bl) * inv_area;  // H3: checkerboard
  }
  float n2 = 0.f;
  for (int j = 0; j < kChannels; ++j) n2 += r[j] * r[j];
  if (params_.mode == DirdMode::kCompat) {
    // Reference: divide by the norm cast to int when ||r||^2 > 0.001 (0 < ||r|| < 1 divides by 0).
    if (n2 > 0.001f) {
      const float d = static_cast<float>(static_cast<int>(std::sqrt(n2)));
      for (int j = 0; j < kChannels; ++j) r[j] = r[j] / d;  // inf/NaN when d == 0, as the reference
    }
  } else {
    const float inv = 1.f / std::max(std::sqrt(n2), params_.norm_eps);
    for (int j = 0; j < kChannels; ++j) r[j] *= inv;
  }
}

void DirdExtractor::Compute(const cv::Mat& image, const cv::Mat& mask, uint8_t* out) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw Error("DIRD: expected a non-empty 8-bit grey or BGR image, got type " + std::to_string(image.type()) +
                " of " + std::to_string(image.cols) + "x" + std::to_string(image.rows));
  if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != image.size()))
    throw Error("DIRD: the mask must be 8-bit single-channel of the image size " + std::to_string(image.cols) + "x" +
                std::to_string(image.rows) + ", got type " + std::to_string(mask.type()) + " of " +
                std::to_string(mask.cols) + "x" + std::to_string(mask.rows));
  const cv::Mat* gray = &image;
  if (image.channels() == 3) {
    cv::cvtColor(image, gray_, cv::COLOR_BGR2GRAY);
    gray = &gray_;
  }
  Resample(*gray, &work_, false);
  has_mask_ = !mask.empty();
  if (has_mask_) Resample(mask, &work_mask_, true);
  BuildIntegral();

  const int tiles_x = params_.work_width / kDirdTilePx, tiles_y = params_.work_height / kDirdTilePx;
  float r[kChannels];
  const bool dense = params_.pooling == DirdPooling::kDense;
  const int stride = params_.dense_stride_px, cell_px = kDirdTilePx / 3;
  const int per_cell = (cell_px / stride) * (cell_px / stride);
  // Dense pooling averages over the cell; scaling by 12 / samples keeps the reference's byte range.
  const float scale = dense ? static_cast<float>(kFineSamples) / static_cast<float>(per_cell) : 1.f;
  for (int tx = 0; tx < tiles_x; ++tx) {    // key points: x outer,
    for (int ty = 0; ty < tiles_y; ++ty) {  // y inner (reference order)
      const int u = kDirdTilePx / 2 + kDirdTilePx * tx, v = kDirdTilePx / 2 + kDirdTilePx * ty;
      uint8_t* kp = out + (tx * tiles_y + ty) * kDirdBytesPerKeypoint;
      int cell = 0;
      for (int ci = -1; ci <= 1; ++ci) {    // column outer,
        for (int cj = -1; cj <= 1; ++cj) {  // row inner
          float s[kChannels] = {}, a[kChannels] = {};
          auto add = [&](int x, int y) {
            ResponseAt(x, y, r);
            for (int j = 0; j < kChannels; ++j) {
              s[j] += r[j];
              a[j] += std::fabs(r[j]);
            }
          };
          if (dense) {
            // The 3 x 3 cells of 16 px tile the whole 48 px tile (no gaps between key points).
            const int x0 = u - kDirdTilePx / 2 + (ci + 1) * cell_px, y0 = v - kDirdTilePx / 2 + (cj + 1) * cell_px;
            for (int yy = y0 + stride / 2; yy < y0 + cell_px; yy += stride)
              for (int xx = x0 + stride / 2; xx < x0 + cell_px; xx += stride) add(xx, yy);
          } else {
            for (const auto& o : kFineOffsets) add(u + ci * kCellSpacingPx + o[1], v + cj * kCellSpacingPx + o[0]);
          }
          for (int j = 0; j < kChannels; ++j) {
            kp[2 * (j + kChannels * cell)] = DirdQuantise(scale * s[j]);
            kp[2 * (j + kChannels * cell) + 1] = DirdQuantise(scale * a[j]);
          }
          ++cell;
        }
      }
    }
  }
}

std::vector<uint8_t> DirdExtractor::Compute(const cv::Mat& image, const cv::Mat& mask) {
  std::vector<uint8_t> out(static_cast<size_t>(descriptor_bytes_));
  Compute(image, mask, out.data());
  return out;
}

}  // namespace maploc::placerec
