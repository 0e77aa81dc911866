// Compact codes: PCA of the reference descriptors per camera, 8-bit projections.
#include "maploc/placerec/codes.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <opencv2/core.hpp>
#include <smmintrin.h>

#include "maploc/common/error.hpp"

namespace maploc::placerec {
namespace {

constexpr int kChunk = 512;     // descriptor bytes converted to float at a time (stack buffer)
constexpr int kMaxDims = 1024;  // CompactCodeParams::dims upper bound

template <typename T>
void Put(std::string* s, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  s->append(b, sizeof(T));
}

template <typename T>
T Get(const std::string& b, size_t* pos) {
  T v;
  std::memcpy(&v, b.data() + *pos, sizeof(T));
  *pos += sizeof(T);
  return v;
}

float Dot(const float* a, const float* b, int n) {
  // Four independent sums hide the add latency; the order is fixed, so a query and a database
  // node with the same descriptor get the same code.
  __m128 s0 = _mm_setzero_ps(), s1 = _mm_setzero_ps(), s2 = _mm_setzero_ps(), s3 = _mm_setzero_ps();
  int i = 0;
  for (; i + 16 <= n; i += 16) {
    s0 = _mm_add_ps(s0, _mm_mul_ps(_mm_loadu_ps(a + i), _mm_loadu_ps(b + i)));
    s1 = _mm_add_ps(s1, _mm_mul_ps(_mm_loadu_ps(a + i + 4), _mm_loadu_ps(b + i + 4)));
    s2 = _mm_add_ps(s2, _mm_mul_ps(_mm_loadu_ps(a + i + 8), _mm_loadu_ps(b + i + 8)));
    s3 = _mm_add_ps(s3, _mm_mul_ps(_mm_loadu_ps(a + i + 12), _mm_loadu_ps(b + i + 12)));
  }
  for (; i + 4 <= n; i += 4) s0 = _mm_add_ps(s0, _mm_mul_ps(_mm_loadu_ps(a + i), _mm_loadu_ps(b + i)));
  alignas(16) float t[4];
  _mm_store_ps(t, _mm_add_ps(_mm_add_ps(s0, s1), _mm_add_ps(s2, s3)));
  float s = (t[0] + t[1]) + (t[2] + t[3]);
  for (; i < n; ++i) s += a[i] * b[i];
  return s;
}

uint8_t Quantise(float v) {
  const long q = std::lround(v) + CompactCodes::kQuantCenter;
  return static_cast<uint8_t>(std::clamp(q, 0L, 255L));
}

}  // namespace

bool CompactCodeParams::Validate(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (dims < 1 || dims > kMaxDims) return fail("codes.dims must be 1.." + std::to_string(kMaxDims));
  if (max_fit_samples < 2) return fail("codes.max_fit_samples must be >= 2");
  return true;
}

CompactCodes CompactCodes::Fit(const uint8_t* descriptors, size_t n, int num_cameras, int descriptor_bytes,
                               const CompactCodeParams& params) {
  std::string err;
  if (!params.Validate(&err)) throw Error("compact codes: " + err);
  if (n < 2) throw Error("compact codes: the PCA needs at least 2 reference nodes, got " + std::to_string(n));
  CompactCodes cc;
  cc.num_cameras_ = num_cameras;
  cc.descriptor_bytes_ = descriptor_bytes;
  const int B = descriptor_bytes;
  const size_t m = std::min(n, static_cast<size_t>(params.max_fit_samples));
  cc.fit_samples_ = static_cast<int>(m);
  // At most m - 1 components carry variance; dims is padded to 16 with zero rows (code 128 on
  // both sides: they add nothing to a distance) so that the scan runs on whole vectors.
  const int kept = std::min(params.dims, static_cast<int>(m) - 1);
  cc.dims_ = (params.dims + 15) / 16 * 16;
  std::vector<cv::Mat> bases;
  std::vector<cv::Mat> means;
  float sigma1 = 0.0f;
  for (int c = 0; c < num_cameras; ++c) {
    // Evenly spread samples of the traversal (deterministic).
    cv::Mat data(static_cast<int>(m), B, CV_32F);
    for (size_t i = 0; i < m; ++i) {
      const size_t k = i * n / m;
      const uint8_t* d = descriptors + (k * num_cameras + c) * static_cast<size_t>(B);
      float* row = data.ptr<float>(static_cast<int>(i));
      for (int j = 0; j < B; ++j) row[j] = d[j];
    }
    cv::PCA pca(data, cv::noArray(), cv::PCA::DATA_AS_ROW, kept);
    bases.push_back(pca.eigenvectors.clone());
    means.push_back(pca.mean.clone());
    if (!pca.eigenvalues.empty()) sigma1 = std::max(sigma1, std::sqrt(std::max(0.0f, pca.eigenvalues.at<float>(0))));
  }
  // One step for every camera and dimension keeps code L1 proportional to projection L1.
  cc.step_ = sigma1 > 0 ? sigma1 / kStepsPerSigma : 1.0f;
  cc.basis_.assign(static_cast<size_t>(num_cameras) * cc.dims_ * B, 0.0f);
  cc.offset_.assign(static_cast<size_t>(num_cameras) * cc.dims_, 0.0f);
  for (int c = 0; c < num_cameras; ++c) {
    const cv::Mat& e = bases[static_cast<size_t>(c)];
    const float* mean = means[static_cast<size_t>(c)].ptr<float>(0);
    for (int j = 0; j < e.rows; ++j) {
      float* row = &cc.basis_[(static_cast<size_t>(c) * cc.dims_ + j) * B];
      const float* ej = e.ptr<float>(j);
      for (int i = 0; i < B; ++i) row[i] = ej[i] / cc.step_;
      cc.offset_[static_cast<size_t>(c) * cc.dims_ + j] = Dot(row, mean, B);
    }
  }
  cc.Append(descriptors, n);
  return cc;
}

void CompactCodes::EncodeCamera(const uint8_t* x, int c, uint8_t* code) const {
  const int B = descriptor_bytes_;
  float acc[kMaxDims];
  const float* off = &offset_[static_cast<size_t>(c) * dims_];
  for (int j = 0; j < dims_; ++j) acc[j] = -off[j];
  alignas(16) float xf[kChunk];
  for (int b0 = 0; b0 < B; b0 += kChunk) {
    const int len = std::min(kChunk, B - b0);
    for (int i = 0; i < len; ++i) xf[i] = x[b0 + i];
    const float* rows = &basis_[static_cast<size_t>(c) * dims_ * B] + b0;
    for (int j = 0; j < dims_; ++j) acc[j] += Dot(rows + static_cast<size_t>(j) * B, xf, len);
  }
  for (int j = 0; j < dims_; ++j) code[j] = Quantise(acc[j]);
}

void CompactCodes::Encode(const uint8_t* descriptors, uint8_t* code) const {
  for (int c = 0; c < num_cameras_; ++c)
    EncodeCamera(descriptors + static_cast<size_t>(c) * descriptor_bytes_, c, code + static_cast<size_t>(c) * dims_);
}

void CompactCodes::Append(const uint8_t* descriptors, size_t n) {
  // Blocks of nodes share each basis chunk while it is in cache (one node at a time streams the
  // whole basis, ~0.9 MB per camera, from memory). Same chunks, same Dot: the codes are those
  // Encode gives.
  constexpr size_t kBlock = 16;
  const int B = descriptor_bytes_;
  const size_t node_bytes = static_cast<size_t>(num_cameras_) * B;
  const size_t old = codes_.size();
  codes_.resize(old + n * static_cast<size_t>(code_bytes()));
  std::vector<float> acc(kBlock * dims_), xf(kBlock * kChunk);
  for (size_t k0 = 0; k0 < n; k0 += kBlock) {
    const size_t m = std::min(kBlock, n - k0);
    for (int c = 0; c < num_cameras_; ++c) {
      const float* off = &offset_[static_cast<size_t>(c) * dims_];
      for (size_t b = 0; b < m; ++b)
        for (int j = 0; j < dims_; ++j) acc[b * dims_ + j] = -off[j];
      for (int b0 = 0; b0 < B; b0 += kChunk) {
        const int len = std::min(kChunk, B - b0);
        for (size_t b = 0; b < m; ++b) {
          const uint8_t* x = descriptors + (k0 + b) * node_bytes + static_cast<size_t>(c) * B + b0;
          for (int i = 0; i < len; ++i) xf[b * kChunk + i] = x[i];
        }
        const float* rows = &basis_[static_cast<size_t>(c) * dims_ * B] + b0;
        for (int j = 0; j < dims_; ++j)
          for (size_t b = 0; b < m; ++b) acc[b * dims_ + j] += Dot(rows + static_cast<size_t>(j) * B, &xf[b * kChunk], len);
      }
      for (size_t b = 0; b < m; ++b)
        for (int j = 0; j < dims_; ++j)
          codes_[old + (k0 + b) * code_bytes() + static_cast<size_t>(c) * dims_ + j] = Quantise(acc[b * dims_ + j]);
    }
  }
}

void CompactCodes::Serialise(std::string* s) const {
  Put<uint32_t>(s, static_cast<uint32_t>(dims_));
  Put<uint32_t>(s, static_cast<uint32_t>(fit_samples_));
  Put<float>(s, step_);
  s->append(reinterpret_cast<const char*>(basis_.data()), basis_.size() * sizeof(float));
  s->append(reinterpret_cast<const char*>(offset_.data()), offset_.size() * sizeof(float));
  s->append(reinterpret_cast<const char*>(codes_.data()), codes_.size());
}

CompactCodes CompactCodes::Parse(const std::string& bytes, size_t* pos, size_t n, int num_cameras,
                                 int descriptor_bytes, const std::string& where) {
  CompactCodes cc;
  if (bytes.size() < *pos + 12) throw Error(where + "truncated inside the compact-code header");
  cc.num_cameras_ = num_cameras;
  cc.descriptor_bytes_ = descriptor_bytes;
  const uint32_t dims = Get<uint32_t>(bytes, pos);
  cc.fit_samples_ = static_cast<int>(Get<uint32_t>(bytes, pos));
  cc.step_ = Get<float>(bytes, pos);
  if (dims == 0 || dims % 16 != 0 || dims > static_cast<uint32_t>(kMaxDims))
    throw Error(where + "field code_dims = " + std::to_string(dims) + ", expected a multiple of 16 in 16.." +
                std::to_string(kMaxDims));
  if (!(cc.step_ > 0) || !std::isfinite(cc.step_))
    throw Error(where + "field code_step must be finite and > 0");
  cc.dims_ = static_cast<int>(dims);
  const size_t nb = static_cast<size_t>(num_cameras) * dims * descriptor_bytes;
  const size_t no = static_cast<size_t>(num_cameras) * dims;
  const size_t nc = n * num_cameras * dims;
  if (bytes.size() < *pos + (nb + no) * sizeof(float) + nc)
    throw Error(where + "truncated inside the compact codes (" + std::to_string(dims) + " dims x " +
                std::to_string(num_cameras) + " cameras)");
  cc.basis_.resize(nb);
  std::memcpy(cc.basis_.data(), bytes.data() + *pos, nb * sizeof(float));
  *pos += nb * sizeof(float);
  cc.offset_.resize(no);
  std::memcpy(cc.offset_.data(), bytes.data() + *pos, no * sizeof(float));
  *pos += no * sizeof(float);
  cc.codes_.assign(reinterpret_cast<const uint8_t*>(bytes.data()) + *pos,
                   reinterpret_cast<const uint8_t*>(bytes.data()) + *pos + nc);
  *pos += nc;
  return cc;
}

}  // namespace maploc::placerec
