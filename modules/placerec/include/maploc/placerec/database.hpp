#pragma once
// Geo-tagged place database (paper A §2.1, "Database Creation"): nodes at a fixed distance spacing,
// each with position, heading, on-road label and one DIRD descriptor per camera, plus the per-camera
// logistic parameters of eq. (3). Stored as a versioned little-endian binary file with a checksum.
#include <cstdint>
#include <string>
#include <vector>

#include "maploc/placerec/codes.hpp"
#include "maploc/placerec/dird.hpp"

namespace maploc::placerec {

/// Eq. (3) parameters of one camera: p = 1 - 1 / (1 + exp(-alpha (d - d0))).
struct CameraLogistic {
  double d0 = 37838.0;   // L1 distance where p = 0.5 [byte units]; libDird: 70000 / 1.85
  double alpha = 2.5e-4;  // steepness [1 / byte unit]; libDird: 1 / 4000
  double weight = 1.0;    // weight in the eq. (4) sum; paper A: 1 for every camera, 0 drops one
};

struct PlaceNode {
  int32_t id = 0;            // node id (index in the database)
  int32_t source_frame = -1; // frame of the traversal it was taken from
  double x = 0, y = 0;       // position in the map frame [m]
  double heading_rad = 0;    // heading in the map frame [rad]
  bool on_road = true;       // label used by the fusion (paper A §3)
};

class PlaceDatabase {
 public:
  /// 2: compact codes after the descriptors (version 1 files still load, without codes).
  static constexpr uint32_t kVersion = 2;

  PlaceDatabase() = default;
  PlaceDatabase(int num_cameras, const DirdParams& dird);  // throws maploc::Error

  int num_cameras() const { return num_cameras_; }
  int descriptor_bytes() const { return descriptor_bytes_; }
  size_t size() const { return nodes_.size(); }
  const DirdParams& dird() const { return dird_; }
  const std::vector<PlaceNode>& nodes() const { return nodes_; }
  const PlaceNode& node(size_t k) const { return nodes_[k]; }
  std::vector<CameraLogistic>& logistic() { return logistic_; }
  const std::vector<CameraLogistic>& logistic() const { return logistic_; }

  /// Appends a node; descriptors holds num_cameras() x descriptor_bytes() bytes, camera-major.
  void Add(const PlaceNode& node, const uint8_t* descriptors);
  /// Node k's descriptor of camera c (contiguous node-major storage: a global search streams).
  const uint8_t* Descriptor(size_t k, int c) const {
    return descriptors_.data() + (k * num_cameras_ + c) * static_cast<size_t>(descriptor_bytes_);
  }
  const uint8_t* NodeDescriptors(size_t k) const { return Descriptor(k, 0); }
  void Reserve(size_t n);

  /// Fits the compact codes of the coarse global search on this database's descriptors (the
  /// reference traversal) and encodes every node. Add() afterwards drops them.
  void BuildCodes(const CompactCodeParams& params);
  bool has_codes() const { return !codes_.empty() && codes_.size() == nodes_.size(); }
  const CompactCodes& codes() const { return codes_; }
  /// Format version of the file it was read from (kVersion for a built one).
  uint32_t file_version() const { return file_version_; }

  /// Throws maploc::Error naming the file when it cannot be written.
  void Save(const std::string& path) const;
  /// Throws maploc::Error naming the file and what is wrong (magic, version, truncation, checksum).
  static PlaceDatabase Load(const std::string& path);
  /// The same on an in-memory image of a file (tests).
  static PlaceDatabase Parse(const std::string& bytes, const std::string& name);
  std::string Serialise() const;

 private:
  int num_cameras_ = 0;
  int descriptor_bytes_ = 0;
  DirdParams dird_;
  std::vector<CameraLogistic> logistic_;
  std::vector<PlaceNode> nodes_;
  std::vector<uint8_t> descriptors_;
  CompactCodes codes_;
  uint32_t file_version_ = kVersion;
};

/// FNV-1a 64-bit hash, the file checksum.
uint64_t Fnv1a64(const uint8_t* data, size_t n);

}  // namespace maploc::placerec
