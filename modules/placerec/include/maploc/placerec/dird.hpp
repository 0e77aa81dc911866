#pragma once
// DIRD holistic image descriptor (Lategahn et al., IV 2013), as specified in
// ../shared/research/algorithms.md §1.2 (reference libDird) and §1.4 ("DIRD+", our improved mode).
//
// Per image: a working grey image (default 192 x 192), integral image, Haar-like responses at 4
// scales (block 2, 4, 8, 16 px; horizontal, vertical, diagonal) giving a 12-vector per pixel that is
// L2-normalised per pixel, pooled at 16 key points (4 x 4 tile centres) over a 3 x 3 x 12 sampling
// pattern as (sum, sum of |.|), quantised to bytes: 216 bytes per key point, 3456 per image.
//
// Only the 1728 pixels the pooling reads are evaluated (the reference computes all 176^2 and then
// reads these), which is what keeps extraction far below 1 ms.
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "maploc/common/params.hpp"

namespace maploc::placerec {

enum class DirdMode : uint8_t {
  /// Bit-compatible with libDird: nearest-neighbour resampling, norm truncated to an integer
  /// (quirk 1.3.1 reproduced, with x86 behaviour for the resulting inf/NaN: byte 0), zero responses
  /// outside the 8 px margin (quirk 1.3.4).
  kCompat = 0,
  /// DIRD+: area (box) resampling, float L2 norm with eps, border-replicated working image so
  /// that every pooled pixel has a real response.
  kImproved = 1,
};

enum class DirdPooling : uint8_t {
  /// Reference: 12 fixed samples in each of 3 x 3 cells spaced 13 px around the key point.
  kSparse = 0,
  /// DIRD+ option: every dense_stride_px-th pixel of 3 x 3 cells of 16 px that tile the whole
  /// 48 px tile; sums scaled by 12 / samples so the bytes keep the reference's range.
  kDense = 1,
};

struct DirdParams {
  DirdMode mode = DirdMode::kImproved;
  int work_width = 192;   // working image width [px]; a multiple of the 48 px tile
  int work_height = 192;  // working image height [px]; 240 gives 4 x 5 tiles for portrait sensors
  float norm_eps = 1e-3f; // improved mode: r / max(||r||, eps) [grey levels]
  DirdPooling pooling = DirdPooling::kSparse;
  int dense_stride_px = 2;  // dense pooling sample step [px]; divides 16
  /// Valid when the working size is a positive multiple of 48 px in both directions.
  bool Validate(std::string* error) const;

  template <typename A>
  void Serialize(A* a) {
    a->VisitEnum("mode", &mode, params::Choices<DirdMode>{{"improved", DirdMode::kImproved}, {"compat", DirdMode::kCompat}},
                 "improved (DIRD+) or compat (bit-compatible with libDird)");
    a->Visit("work_width", &work_width, "px", "working image width, a multiple of the 48 px tile", params::AtLeast(48));
    a->Visit("work_height", &work_height, "px", "working image height, a multiple of the 48 px tile", params::AtLeast(48));
    a->Visit("norm_eps", &norm_eps, "grey levels", "improved mode: r / max(||r||, eps)", params::Positive());
    a->VisitEnum("pooling", &pooling,
                 params::Choices<DirdPooling>{{"sparse", DirdPooling::kSparse}, {"dense", DirdPooling::kDense}},
                 "sparse (reference pattern) or dense (improved mode only)");
    a->Visit("dense_stride_px", &dense_stride_px, "px", "dense pooling sample step; divides 16", params::AtLeast(1));
  }
};

constexpr int kDirdTilePx = 48;           // tile (key point cell) size [px]
constexpr int kDirdBytesPerKeypoint = 216;  // 4 levels x 3 wavelets x 2 (sum, |sum|) x 9 cells
constexpr int kDirdMarginPx = 8;          // half of the largest Haar block

/// Bytes of one descriptor for these parameters (3456 for 192 x 192).
int DirdDescriptorBytes(const DirdParams& params);

/// Byte quantisation q = clamp(int(10 f + 100), 0, 255); non-finite input gives 0 as the x86
/// conversion of the reference does.
uint8_t DirdQuantise(float f);

/// Computes descriptors of images of any size. Not thread-safe (scratch buffers); one per thread.
class DirdExtractor {
 public:
  explicit DirdExtractor(const DirdParams& params = DirdParams());  // throws maploc::Error
  const DirdParams& params() const { return params_; }
  int descriptor_bytes() const { return descriptor_bytes_; }

  /// image: CV_8UC1 or CV_8UC3 (BGR), any size. mask: empty, or CV_8UC1 of the image size where
  /// non-zero marks usable pixels (car body / sky set to 0): a Haar level whose support touches a
  /// masked working pixel contributes zero at that sample. out: descriptor_bytes() bytes.
  /// Throws maploc::Error on a wrong type or size (configuration-time error, not real-time).
  void Compute(const cv::Mat& image, const cv::Mat& mask, uint8_t* out);
  std::vector<uint8_t> Compute(const cv::Mat& image, const cv::Mat& mask = cv::Mat());

  /// The working image of the last Compute (grey, work_width x work_height), for tests.
  const cv::Mat& working_image() const { return work_; }

  /// The normalised 12-vector at working pixel (col, row) of the last Compute, for tests.
  void ResponseAt(int col, int row, float r[12]) const;

 private:
  void Resample(const cv::Mat& gray, cv::Mat* out, bool is_mask);
  void BuildIntegral();
  DirdParams params_;
  int descriptor_bytes_ = 0;
  int pad_ = 0;               // border added around the working image before integration [px]
  cv::Mat gray_, work_, work_mask_, padded_;
  std::vector<uint16_t> acc_;  // resampling row accumulator
  cv::Mat integral_;       // CV_32S (H + 2 pad + 1) x (W + 2 pad + 1), zero first row/col
  cv::Mat mask_integral_;  // same layout, counts masked pixels
  int int_stride_ = 0;
  bool has_mask_ = false;
};

}  // namespace maploc::placerec
