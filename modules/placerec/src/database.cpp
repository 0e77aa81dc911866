// Place database file. Layout (little endian, version 2):
//   "MLPLACDB" | u32 version | u32 num_cameras | u32 descriptor_bytes |
//   u8 dird_mode, u8 dird_pooling, u8 dense_stride_px, u8 zero | i32 work_width | i32 work_height | f32 norm_eps | u64 num_nodes |
//   num_cameras x (f64 d0, f64 alpha, f64 weight) |
//   num_nodes x (i32 id, i32 source_frame, f64 x, f64 y, f64 heading_rad, u8 on_road) |
//   num_nodes x num_cameras x descriptor_bytes |
//   u8 has_codes (0 | 1) | [codes: u32 dims | u32 fit_samples | f32 step | num_cameras x dims x
//   descriptor_bytes f32 basis | num_cameras x dims f32 offset | num_nodes x num_cameras x dims u8] |
//   u64 FNV-1a of everything before it.
// Version 1 is the same without the has_codes byte and the codes.
#include "maploc/placerec/database.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "maploc/common/error.hpp"

namespace maploc::placerec {
namespace {

constexpr char kMagic[8] = {'M', 'L', 'P', 'L', 'A', 'C', 'D', 'B'};
constexpr size_t kHeaderBytes = 8 + 4 * 3 + 4 + 4 * 3 + 8;
constexpr size_t kCameraBytes = 3 * 8;
constexpr size_t kNodeBytes = 4 + 4 + 3 * 8 + 1;
constexpr int kMaxCameras = 64;

template <typename T>
void Put(std::string* s, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));  // the project targets x86-64: host order is little endian
  s->append(b, sizeof(T));
}

class Reader {
 public:
  explicit Reader(const std::string& bytes) : b_(bytes) {}
  template <typename T>
  T Get() {
    T v;
    std::memcpy(&v, b_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  size_t pos() const { return pos_; }

 private:
  const std::string& b_;
  size_t pos_ = 0;
};

// Version 2: the file size with the code section the has_codes byte announces (the fixed part
// alone when the file is too short to hold that byte: the caller reports the truncation).
uint64_t WithCodes(const std::string& bytes, uint64_t fixed, uint64_t num_cameras, uint64_t descriptor_bytes,
                   uint64_t num_nodes, const std::string& where, uint8_t* has_codes) {
  if (bytes.size() < fixed) return fixed;
  *has_codes = static_cast<uint8_t>(bytes[fixed - 9]);
  if (*has_codes > 1) throw Error(where + "field has_codes = " + std::to_string(*has_codes) + ", expected 0 or 1");
  if (*has_codes == 0) return fixed;
  if (bytes.size() < fixed + 12) return fixed + 12;
  uint32_t dims = 0;
  std::memcpy(&dims, bytes.data() + fixed - 8, 4);
  if (dims > 1024) throw Error(where + "field code_dims = " + std::to_string(dims) + " is implausible");
  return fixed + 12 + (num_cameras * dims * descriptor_bytes + num_cameras * dims) * 4 + num_nodes * num_cameras * dims;
}

}  // namespace

uint64_t Fnv1a64(const uint8_t* data, size_t n) {
  uint64_t h = 14695981039346656037ull;
  for (size_t i = 0; i < n; ++i) {
    h ^= data[i];
    h *= 1099511628211ull;
  }
  return h;
}

PlaceDatabase::PlaceDatabase(int num_cameras, const DirdParams& dird) : num_cameras_(num_cameras), dird_(dird) {
  std::string err;
  if (num_cameras < 1 || num_cameras > kMaxCameras)
    throw Error("place database: num_cameras must be 1.." + std::to_string(kMaxCameras) + ", got " +
                std::to_string(num_cameras));
  if (!dird.Validate(&err)) throw Error("place database: " + err);
  descriptor_bytes_ = DirdDescriptorBytes(dird);
  logistic_.assign(static_cast<size_t>(num_cameras), CameraLogistic());
  // libDird's m, s belong to 3456-byte descriptors; scale d0 with the length (§1.4 DIRD+).
  const double scale = descriptor_bytes_ / 3456.0;
  for (auto& l : logistic_) {
    l.d0 *= scale;
    l.alpha /= scale;
  }
}

void PlaceDatabase::Reserve(size_t n) {
  nodes_.reserve(n);
  descriptors_.reserve(n * num_cameras_ * static_cast<size_t>(descriptor_bytes_));
}

void PlaceDatabase::BuildCodes(const CompactCodeParams& params) {
  codes_ = CompactCodes::Fit(descriptors_.data(), nodes_.size(), num_cameras_, descriptor_bytes_, params);
}

void PlaceDatabase::Add(const PlaceNode& node, const uint8_t* descriptors) {
  if (!codes_.empty()) codes_ = CompactCodes();  // stale: refit after adding nodes
  nodes_.push_back(node);
  descriptors_.insert(descriptors_.end(), descriptors,
                      descriptors + static_cast<size_t>(num_cameras_) * descriptor_bytes_);
}

std::string PlaceDatabase::Serialise() const {
  std::string s;
  s.reserve(kHeaderBytes + logistic_.size() * kCameraBytes + nodes_.size() * kNodeBytes + descriptors_.size() + 8);
  s.append(kMagic, 8);
  Put<uint32_t>(&s, kVersion);
  Put<uint32_t>(&s, static_cast<uint32_t>(num_cameras_));
  Put<uint32_t>(&s, static_cast<uint32_t>(descriptor_bytes_));
  Put<uint8_t>(&s, static_cast<uint8_t>(dird_.mode));
  Put<uint8_t>(&s, static_cast<uint8_t>(dird_.pooling));
  Put<uint8_t>(&s, static_cast<uint8_t>(dird_.dense_stride_px));
  Put<uint8_t>(&s, 0);
  Put<int32_t>(&s, dird_.work_width);
  Put<int32_t>(&s, dird_.work_height);
  Put<float>(&s, dird_.norm_eps);
  Put<uint64_t>(&s, nodes_.size());
  for (const auto& l : logistic_) {
    Put<double>(&s, l.d0);
    Put<double>(&s, l.alpha);
    Put<double>(&s, l.weight);
  }
  for (const auto& n : nodes_) {
    Put<int32_t>(&s, n.id);
    Put<int32_t>(&s, n.source_frame);
    Put<double>(&s, n.x);
    Put<double>(&s, n.y);
    Put<double>(&s, n.heading_rad);
    Put<uint8_t>(&s, n.on_road ? 1 : 0);
  }
  s.append(reinterpret_cast<const char*>(descriptors_.data()), descriptors_.size());
  Put<uint8_t>(&s, has_codes() ? 1 : 0);
  if (has_codes()) codes_.Serialise(&s);
  Put<uint64_t>(&s, Fnv1a64(reinterpret_cast<const uint8_t*>(s.data()), s.size()));
  return s;
}

void PlaceDatabase::Save(const std::string& path) const {
  const std::string bytes = Serialise();
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw Error("place database " + path + ": cannot open for writing");
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!f) throw Error("place database " + path + ": write failed after " + std::to_string(bytes.size()) + " bytes");
}

PlaceDatabase PlaceDatabase::Load(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error("place database " + path + ": cannot open (missing file?)");
  std::ostringstream ss;
  ss << f.rdbuf();
  return Parse(ss.str(), path);
}

PlaceDatabase PlaceDatabase::Parse(const std::string& bytes, const std::string& name) {
  const std::string where = "place database " + name + ": ";
  if (bytes.size() < kHeaderBytes)
    throw Error(where + "truncated: " + std::to_string(bytes.size()) + " bytes, the header alone is " +
                std::to_string(kHeaderBytes));
  if (std::memcmp(bytes.data(), kMagic, 8) != 0) throw Error(where + "not a place database (magic 'MLPLACDB' missing)");
  Reader r(bytes);
  r.Get<uint64_t>();
  const uint32_t version = r.Get<uint32_t>();
  if (version != kVersion && version != 1)
    throw Error(where + "version " + std::to_string(version) + " is not supported (expected 1 or " +
                std::to_string(kVersion) + "; rebuild it with maploc placedb build)");
  const uint32_t num_cameras = r.Get<uint32_t>();
  const uint32_t descriptor_bytes = r.Get<uint32_t>();
  DirdParams dird;
  const uint8_t mode = r.Get<uint8_t>();
  const uint8_t pooling = r.Get<uint8_t>();
  dird.dense_stride_px = r.Get<uint8_t>();
  r.Get<uint8_t>();
  dird.work_width = r.Get<int32_t>();
  dird.work_height = r.Get<int32_t>();
  dird.norm_eps = r.Get<float>();
  const uint64_t num_nodes = r.Get<uint64_t>();
  if (mode > 1) throw Error(where + "field dird_mode = " + std::to_string(mode) + ", expected 0 (compat) or 1 (improved)");
  dird.mode = static_cast<DirdMode>(mode);
  if (pooling > 1) throw Error(where + "field dird_pooling = " + std::to_string(pooling) + ", expected 0 (sparse) or 1 (dense)");
  dird.pooling = static_cast<DirdPooling>(pooling);
  std::string err;
  if (num_cameras < 1 || num_cameras > static_cast<uint32_t>(kMaxCameras))
    throw Error(where + "field num_cameras = " + std::to_string(num_cameras) + ", expected 1.." +
                std::to_string(kMaxCameras));
  if (!dird.Validate(&err)) throw Error(where + "header: " + err);
  if (static_cast<int>(descriptor_bytes) != DirdDescriptorBytes(dird))
    throw Error(where + "field descriptor_bytes = " + std::to_string(descriptor_bytes) + ", expected " +
                std::to_string(DirdDescriptorBytes(dird)) + " for a " + std::to_string(dird.work_width) + "x" +
                std::to_string(dird.work_height) + " working image");
  // Sizes in 64 bits with an upper bound so that a corrupted count cannot overflow the product.
  if (num_nodes > (uint64_t(1) << 32)) throw Error(where + "field num_nodes = " + std::to_string(num_nodes) + " is implausible");
  const uint64_t fixed = kHeaderBytes + num_cameras * kCameraBytes + num_nodes * kNodeBytes +
                         num_nodes * num_cameras * descriptor_bytes + (version >= 2 ? 1 : 0) + 8;
  uint8_t has_codes = 0;
  const uint64_t expected = version >= 2 ? WithCodes(bytes, fixed, num_cameras, descriptor_bytes, num_nodes, where, &has_codes)
                                         : fixed;
  if (bytes.size() < expected)
    throw Error(where + "truncated: " + std::to_string(bytes.size()) + " bytes, the header (" +
                std::to_string(num_nodes) + " nodes x " + std::to_string(num_cameras) + " cameras x " +
                std::to_string(descriptor_bytes) + " B) needs " + std::to_string(expected));
  if (bytes.size() > expected)
    throw Error(where + std::to_string(bytes.size() - expected) + " unexpected trailing bytes after the checksum");
  uint64_t stored = 0;
  std::memcpy(&stored, bytes.data() + expected - 8, 8);
  if (stored != Fnv1a64(reinterpret_cast<const uint8_t*>(bytes.data()), expected - 8))
    throw Error(where + "checksum mismatch: the file is corrupted");

  PlaceDatabase db(static_cast<int>(num_cameras), dird);
  for (auto& l : db.logistic_) {
    l.d0 = r.Get<double>();
    l.alpha = r.Get<double>();
    l.weight = r.Get<double>();
    if (!std::isfinite(l.d0) || !std::isfinite(l.alpha) || !(l.alpha > 0) || !std::isfinite(l.weight) || l.weight < 0)
      throw Error(where + "camera logistic parameters must be finite with alpha > 0 and weight >= 0");
  }
  db.nodes_.resize(num_nodes);
  for (auto& n : db.nodes_) {
    n.id = r.Get<int32_t>();
    n.source_frame = r.Get<int32_t>();
    n.x = r.Get<double>();
    n.y = r.Get<double>();
    n.heading_rad = r.Get<double>();
    n.on_road = r.Get<uint8_t>() != 0;
  }
  const size_t blob = static_cast<size_t>(num_nodes * num_cameras * descriptor_bytes);
  db.descriptors_.assign(reinterpret_cast<const uint8_t*>(bytes.data()) + r.pos(),
                         reinterpret_cast<const uint8_t*>(bytes.data()) + r.pos() + blob);
  db.file_version_ = version;
  if (has_codes == 1) {
    size_t pos = r.pos() + blob + 1;
    db.codes_ = CompactCodes::Parse(bytes, &pos, static_cast<size_t>(num_nodes), static_cast<int>(num_cameras),
                                    static_cast<int>(descriptor_bytes), where);
  }
  return db;
}

}  // namespace maploc::placerec
