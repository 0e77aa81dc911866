#pragma once
// Compact codes of the place database for the coarse pass of the global search: per camera, a
// PCA of the reference (database) descriptors, the first `dims` projections quantised to 8 bits
// with one step shared by every dimension and camera. Because the step is shared, the squared L2
// distance between two codes is (up to quantisation) the squared L2 distance of the descriptors'
// projections on the reference span: the PCA preserves L2 there, and the query's part outside the
// span adds the same amount to every node. The sum over cameras stands in for eq. (4)'s sum of
// per-camera terms. The coarse pass ranks every node by it; only the best K are scored exactly
// with eq. (1)-(4).
#include <cstdint>
#include <string>
#include <vector>

#include "maploc/common/params.hpp"

namespace maploc::placerec {

struct CompactCodeParams {
  int dims = 64;               // PCA projections kept per camera (rounded up to 16) [-]
  int max_fit_samples = 1000;  // reference descriptors per camera the PCA is fitted on [-]
  bool Validate(std::string* error) const;

  template <typename A>
  void Serialize(A* a) {
    a->Visit("dims", &dims, "-", "PCA projections kept per camera (rounded up to a multiple of 16)",
             params::Between(1, 1024));
    a->Visit("max_fit_samples", &max_fit_samples, "-", "reference descriptors per camera the PCA is fitted on",
             params::AtLeast(2));
  }
};

class CompactCodes {
 public:
  static constexpr int kQuantCenter = 128;  // code of a zero projection
  static constexpr float kStepsPerSigma = 24.0f;  // quantisation: the first component's std is 24 steps

  CompactCodes() = default;
  /// Fits on descriptors (n nodes x num_cameras x descriptor_bytes, node-major) and encodes them.
  /// Throws maploc::Error on bad params or an empty set.
  static CompactCodes Fit(const uint8_t* descriptors, size_t n, int num_cameras, int descriptor_bytes,
                          const CompactCodeParams& params);

  bool empty() const { return dims_ == 0; }
  int dims() const { return dims_; }                 // per camera, a multiple of 16
  int code_bytes() const { return num_cameras_ * dims_; }  // per node
  int num_cameras() const { return num_cameras_; }
  int descriptor_bytes() const { return descriptor_bytes_; }
  int fit_samples() const { return fit_samples_; }
  float step() const { return step_; }                // quantisation step [descriptor L2 units]
  size_t size() const { return dims_ == 0 ? 0 : codes_.size() / static_cast<size_t>(code_bytes()); }
  const uint8_t* NodeCode(size_t k) const { return codes_.data() + k * static_cast<size_t>(code_bytes()); }

  /// Code of one node-shaped query (num_cameras x descriptor_bytes) into code_bytes() bytes.
  /// No allocation.
  void Encode(const uint8_t* descriptors, uint8_t* code) const;
  /// Encodes and appends n nodes.
  void Append(const uint8_t* descriptors, size_t n);

  /// The file section: dims, fit samples, step, per camera mean, basis and offset, the codes.
  void Serialise(std::string* out) const;
  /// Reads the section at bytes[*pos] for n nodes; throws maploc::Error (prefixed with where).
  static CompactCodes Parse(const std::string& bytes, size_t* pos, size_t n, int num_cameras, int descriptor_bytes,
                            const std::string& where);

 private:
  void EncodeCamera(const uint8_t* x, int c, uint8_t* code) const;

  int num_cameras_ = 0, descriptor_bytes_ = 0, dims_ = 0, fit_samples_ = 0;
  float step_ = 1.0f;
  std::vector<float> basis_;   // num_cameras x dims x descriptor_bytes, rows scaled by 1 / step
  std::vector<float> offset_;  // num_cameras x dims: basis row . mean, in steps
  std::vector<uint8_t> codes_;  // nodes x num_cameras x dims
};

}  // namespace maploc::placerec
