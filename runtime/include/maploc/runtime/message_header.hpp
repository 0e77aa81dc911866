#pragma once
// The common prefix of every maploc message on the wire: LCM's 8-byte type fingerprint, then our
// convention (DESIGN §3) `int64_t utime; int32_t seq;` as the first two fields, all big-endian.
// Lets the bus, the monitor and the replay read time and sequence without knowing the type.
#include <cstddef>
#include <cstdint>

namespace maploc::runtime {

struct MessageHeader {
  int64_t fingerprint = 0;
  int64_t utime = 0;
  int32_t seq = 0;
};

inline bool ParseMessageHeader(const uint8_t* d, size_t size, MessageHeader* h) {
  if (size < 20) return false;
  auto be64 = [](const uint8_t* p) {
    uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v = (v << 8) | p[i];
    return static_cast<int64_t>(v);
  };
  h->fingerprint = be64(d);
  h->utime = be64(d + 8);
  h->seq = static_cast<int32_t>((uint32_t{d[16]} << 24) | (uint32_t{d[17]} << 16) | (uint32_t{d[18]} << 8) | d[19]);
  return true;
}

}  // namespace maploc::runtime
