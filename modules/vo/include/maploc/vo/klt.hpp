#pragma once
// Image pyramid and pyramidal Lucas-Kanade tracking (Bouguet's formulation) that reuse their
// buffers: after the first image of a size, Build and Track never allocate, which the real-time
// VO step requires (OpenCV's calcOpticalFlowPyrLK copies the pyramid vectors and its
// buildOpticalFlowPyramid / pyrDown allocate row buffers on every call).
//
// Differences to OpenCV worth knowing: the pyramid stores no derivative images. The template's
// gradients come from the Scharr operator applied to the bilinearly interpolated patch, which is
// the same as interpolating Scharr derivative images (both are linear shift-invariant filters),
// but costs 121 pixels per feature and level instead of two full-image passes.
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace maploc::vo {

/// Levels 0..max_level of an 8-bit grey image: level 0 a copy, each next level the 5x5 binomial
/// ([1 4 6 4 1] / 16 separable) of the previous one subsampled by 2, size ((w + 1) / 2, (h + 1) / 2),
/// so pixel x of level l + 1 sits at 2 x of level l. Every level has a reflected border (the
/// pixel mirrored about the edge pixel, OpenCV's BORDER_REFLECT_101) of
/// border() pixels on all sides: reads up to border() pixels outside the level are valid.
class Pyramid {
 public:
  /// Needs image.type() == CV_8UC1, max_level >= 0, border_px >= 2. Reuses the buffers when the
  /// size and level count repeat.
  void Build(const cv::Mat& image, int max_level, int border_px);

  int levels() const { return levels_; }
  int border() const { return border_; }
  int cols(int l) const { return size_[l].width; }
  int rows(int l) const { return size_[l].height; }
  size_t step(int l) const { return full_[l].step[0]; }
  /// Pixel (x, y) of level l, valid for -border() <= x < cols(l) + border() (same for y).
  const uint8_t* ptr(int l, int y, int x) const {
    return full_[l].ptr<uint8_t>(y + border_) + x + border_;
  }
  /// Level l without its border (a view into the pyramid's buffer).
  cv::Mat Level(int l) const;

  void swap(Pyramid& o) {
    full_.swap(o.full_);
    std::swap(size_, o.size_);
    std::swap(levels_, o.levels_);
    std::swap(border_, o.border_);
  }

 private:
  static constexpr int kMaxLevels = 8;
  std::vector<cv::Mat> full_;  // levels with border (buffers reused)
  cv::Size size_[kMaxLevels];
  std::vector<uint16_t> row_;  // vertical pass of the downsampling (one row)
  int levels_ = 0, border_ = 0;
};

struct LkOptions {
  int window = 9;            // odd window side [px]
  // At level 0; coarser levels stop at half as many: their result only has to fall in the
  // finer level's convergence basin, and the points that use up the bound there are the ones
  // that do not converge at all (about 5 % of point-levels on KITTI, a third of all iterations).
  int iterations = 20;  // [-]
  float eps_px = 0.03f;      // stop when the update is smaller [px]
  // Smallest eigenvalue of the window's mean gradient matrix [(grey level / px)^2]; a flatter
  // window is not tracked. 0.1 matches OpenCV's default minEigThreshold 1e-4 in its scaling.
  float min_eigen = 0.1f;
};

/// Tracks n points from pyramid `from` to pyramid `to` (same level sizes), coarse to fine over
/// levels max_level..0 (clamped to both pyramids). `next` holds the initial guesses (level-0
/// pixels) and receives the result; status[i] = 1 when point i was tracked, 0 when its window
/// left the image at level 0 or it was too flat. Both pyramids need border() >= window / 2 + 3.
/// Never allocates.
void TrackLk(const Pyramid& from, const Pyramid& to, const cv::Point2f* prev, cv::Point2f* next, uint8_t* status,
             size_t n, int max_level, const LkOptions& options);

}  // namespace maploc::vo
