// DIRD unit-test vectors of algorithms.md §1.4b and the invariances of §1.4b item 3.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "maploc/common/error.hpp"
#include "maploc/placerec/dird.hpp"
#include "maploc/placerec/l1.hpp"

using namespace maploc::placerec;

namespace {

constexpr int kCells = 9, kChannels = 12;

DirdParams Mode(DirdMode m) {
  DirdParams p;
  p.mode = m;
  return p;
}

// Smooth random texture with grey values in [lo, hi] (a blurred noise field: every pixel has
// gradients well above the norm eps).
cv::Mat Texture(int w, int h, int lo, int hi, unsigned seed) {
  cv::Mat f(h, w, CV_32F);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) f.at<float>(r, c) = u(rng);
  cv::GaussianBlur(f, f, cv::Size(0, 0), 2.0);
  cv::normalize(f, f, lo, hi, cv::NORM_MINMAX);
  cv::Mat out;
  f.convertTo(out, CV_8U);
  return out;
}

uint8_t Byte(const std::vector<uint8_t>& d, int tx, int ty, int cell, int channel, bool abs_part) {
  const int kp = tx * 4 + ty;
  return d[kp * kDirdBytesPerKeypoint + 2 * (channel + kChannels * cell) + (abs_part ? 1 : 0)];
}

}  // namespace

TEST_CASE("DIRD descriptor has 3456 bytes on a 192x192 working image and 4320 on 192x240", "[placerec][dird]") {
  CHECK(DirdDescriptorBytes(DirdParams()) == 3456);
  DirdParams portrait;
  portrait.work_height = 240;  // 5 tiles of 48 px (the notes' 256 is not a multiple of 48)
  CHECK(DirdDescriptorBytes(portrait) == 4 * 5 * 216);
  DirdExtractor e(portrait);
  CHECK(e.Compute(Texture(768, 1024, 0, 255, 1)).size() == 4320u);
  DirdParams bad;
  bad.work_width = 100;
  std::string err;
  CHECK_FALSE(bad.Validate(&err));
  CHECK(err.find("work_width") != std::string::npos);
  CHECK_THROWS_AS(DirdExtractor(bad), maploc::Error);
}

TEST_CASE("DIRD quantisation truncates toward zero and clamps", "[placerec][dird]") {
  CHECK(DirdQuantise(0.f) == 100);
  CHECK(DirdQuantise(-0.05f) == 99);   // int(99.5)
  CHECK(DirdQuantise(-10.05f) == 0);   // int(-0.5) = 0
  CHECK(DirdQuantise(15.49f) == 254);
  CHECK(DirdQuantise(1e9f) == 255);
  CHECK(DirdQuantise(-1e9f) == 0);
  CHECK(DirdQuantise(std::nanf("")) == 0);
  CHECK(DirdQuantise(INFINITY) == 0);  // x86 integer indefinite, then clamp (reference behaviour)
}

TEST_CASE("DIRD test vector 1: constant images give bytes of 100 and distance 0", "[placerec][dird]") {
  for (DirdMode m : {DirdMode::kCompat, DirdMode::kImproved}) {
    DirdExtractor e(Mode(m));
    const auto a = e.Compute(cv::Mat(192, 192, CV_8UC1, cv::Scalar(37)));
    const auto b = e.Compute(cv::Mat(480, 640, CV_8UC3, cv::Scalar(200, 200, 200)));
    for (uint8_t v : a) REQUIRE(v == 100);
    CHECK(L1Distance(a.data(), b.data(), a.size()) == 0u);
  }
}

TEST_CASE("DIRD test vector 2: horizontal ramp", "[placerec][dird]") {
  cv::Mat ramp(192, 192, CV_8UC1);
  for (int r = 0; r < 192; ++r)
    for (int c = 0; c < 192; ++c) ramp.at<uint8_t>(r, c) = static_cast<uint8_t>(c);
  // H1 = -b/4 at every level; ||r|| = sqrt(21.25). Bytes from §1.4b: float norm (improved) and the
  // reference's integer norm (floor 4.61 = 4).
  const int sum_improved[4] = {86, 73, 47, 0}, abs_improved[4] = {113, 126, 152, 204};
  const int sum_compat[4] = {85, 70, 40, 0}, abs_compat[4] = {115, 130, 160, 220};
  for (DirdMode m : {DirdMode::kCompat, DirdMode::kImproved}) {
    DirdExtractor e(Mode(m));
    const auto d = e.Compute(ramp);
    float r[12];
    e.ResponseAt(100, 90, r);
    const bool improved = m == DirdMode::kImproved;
    CHECK(r[0] == Approx(improved ? -0.5 / std::sqrt(21.25) : -0.5 / 4).epsilon(1e-5));
    // Key points whose pooled pixels (centre -16..+18) and Haar boxes (+-8) stay inside 0..191:
    // tile centres 24, 72, 120 in x; in y every tile in improved mode (replicated border keeps the
    // ramp), the first three in compat mode (zero responses beyond the margin, quirk 1.3.4).
    for (int tx = 0; tx < 3; ++tx)
      for (int ty = 0; ty < (improved ? 4 : 3); ++ty)
        for (int cell = 0; cell < kCells; ++cell)
          for (int level = 0; level < 4; ++level) {
            INFO("mode " << int(m) << " kp " << tx << "," << ty << " cell " << cell << " level " << level);
            REQUIRE(int(Byte(d, tx, ty, cell, 3 * level, false)) == (improved ? sum_improved : sum_compat)[level]);
            REQUIRE(int(Byte(d, tx, ty, cell, 3 * level, true)) == (improved ? abs_improved : abs_compat)[level]);
            for (int k = 1; k < 3; ++k) {
              REQUIRE(Byte(d, tx, ty, cell, 3 * level + k, false) == 100);
              REQUIRE(Byte(d, tx, ty, cell, 3 * level + k, true) == 100);
            }
          }
  }
}

TEST_CASE("DIRD compat mode reproduces the zero responses beyond the 8 px margin", "[placerec][dird]") {
  DirdExtractor e(Mode(DirdMode::kCompat));
  e.Compute(Texture(192, 192, 0, 255, 3));
  float r[12];
  e.ResponseAt(184, 100, r);
  for (float v : r) CHECK(v == 0.f);
  e.ResponseAt(183, 100, r);
  float n2 = 0;
  for (float v : r) n2 += v * v;
  CHECK(n2 > 0.f);
}

TEST_CASE("DIRD is invariant to a brightness offset", "[placerec][dird]") {
  const cv::Mat img = Texture(192, 192, 20, 200, 7);
  cv::Mat brighter = img + cv::Scalar(40);
  for (DirdMode m : {DirdMode::kCompat, DirdMode::kImproved}) {
    DirdExtractor e(Mode(m));
    const auto a = e.Compute(img), b = e.Compute(brighter);
    // Box differences cancel the offset exactly in integer arithmetic.
    CHECK(L1Distance(a.data(), b.data(), a.size()) == 0u);
  }
}

TEST_CASE("DIRD improved mode is invariant to a brightness gain", "[placerec][dird]") {
  // Even grey values so that 1.5 x I is exact in 8 bits; box sums then scale by exactly 1.5 and
  // the float L2 normalisation removes it up to float rounding, which can move a byte by at most
  // one quantisation step where 10 f + 100 falls within rounding of an integer.
  cv::Mat img = Texture(192, 192, 10, 160, 11);
  for (int r = 0; r < img.rows; ++r)
    for (int c = 0; c < img.cols; ++c) img.at<uint8_t>(r, c) &= 0xFE;  // (not a MatExpr: it folds scales)
  cv::Mat gained;
  img.convertTo(gained, CV_8U, 1.5);
  DirdExtractor e(Mode(DirdMode::kImproved));
  const auto a = e.Compute(img), b = e.Compute(gained);
  const auto other = e.Compute(Texture(192, 192, 10, 160, 12));
  int max_diff = 0;
  for (size_t i = 0; i < a.size(); ++i) max_diff = std::max(max_diff, std::abs(int(a[i]) - int(b[i])));
  CHECK(max_diff <= 1);
  // And far below the distance between two different textures.
  CHECK(L1Distance(a.data(), b.data(), a.size()) * 100 < L1Distance(a.data(), other.data(), a.size()));
}

TEST_CASE("DIRD on a 1024x768 camera image is stable under offset and gain", "[placerec][dird]") {
  // Area resampling by 5.33 x 4 rounds to 8 bits, so invariance is approximate here.
  const cv::Mat img = Texture(1024, 768, 20, 150, 5);
  cv::Mat changed;
  img.convertTo(changed, CV_8U, 1.4, 25);
  DirdExtractor e;
  const auto a = e.Compute(img), b = e.Compute(changed), other = e.Compute(Texture(1024, 768, 20, 150, 6));
  CHECK(L1Distance(a.data(), b.data(), a.size()) * 10 < L1Distance(a.data(), other.data(), a.size()));
}

TEST_CASE("DIRD mask: masked pixels do not influence the descriptor", "[placerec][dird]") {
  const cv::Mat img = Texture(384, 384, 0, 255, 21);
  cv::Mat mask(384, 384, CV_8UC1, cv::Scalar(255));
  mask(cv::Rect(0, 0, 384, 120)).setTo(0);  // e.g. sky in the top rows
  cv::Mat changed = img.clone();
  changed(cv::Rect(0, 0, 384, 120)).setTo(0);
  DirdExtractor e;
  const auto a = e.Compute(img, mask), b = e.Compute(changed, mask);
  CHECK(L1Distance(a.data(), b.data(), a.size()) == 0u);
  // Without the mask the change is visible; a full mask equals no mask.
  const auto c = e.Compute(img), d = e.Compute(changed);
  CHECK(L1Distance(c.data(), d.data(), c.size()) > 0u);
  const auto full = e.Compute(img, cv::Mat(384, 384, CV_8UC1, cv::Scalar(255)));
  CHECK(L1Distance(c.data(), full.data(), c.size()) == 0u);
  CHECK_THROWS_AS(e.Compute(img, cv::Mat(10, 10, CV_8UC1)), maploc::Error);
  CHECK_THROWS_AS(e.Compute(cv::Mat()), maploc::Error);
}

TEST_CASE("DIRD improved mode area resampling keeps constants and the mean", "[placerec][dird]") {
  DirdExtractor e;
  e.Compute(cv::Mat(768, 1024, CV_8UC1, cv::Scalar(77)));
  double lo = 0, hi = 0;
  cv::minMaxLoc(e.working_image(), &lo, &hi);
  CHECK(lo == 77);
  CHECK(hi == 77);
  REQUIRE(e.working_image().cols == 192);
  REQUIRE(e.working_image().rows == 192);
  // Area weights sum to one: the mean grey level is preserved up to the 8-bit rounding (+-0.5).
  for (cv::Size size : {cv::Size(1024, 768), cv::Size(160, 120), cv::Size(1241, 376)}) {
    const cv::Mat img = Texture(size.width, size.height, 0, 255, 9);
    e.Compute(img);
    CHECK(cv::mean(e.working_image())[0] == Approx(cv::mean(img)[0]).margin(0.6));
  }
}
