// The bounds checks of the generated decoders (cmake/LcmDecodeGuards.cmake), through the runtime's
// input path: a message whose array count or string length cannot fit the bytes received is a
// counted decode error, not std::terminate or a count-sized allocation; valid messages still decode.
#include <catch2/catch.hpp>

#include <cstdint>
#include <vector>

#include "maploc/image_t.hpp"
#include "maploc/module_stats_t.hpp"
#include "maploc/runtime/module.hpp"

namespace {

template <class T>
std::vector<uint8_t> Encode(const T& msg) {
  std::vector<uint8_t> bytes(static_cast<size_t>(msg.getEncodedSize()));
  REQUIRE(msg.encode(bytes.data(), 0, static_cast<int>(bytes.size())) == static_cast<int>(bytes.size()));
  return bytes;
}

void PutBe32(std::vector<uint8_t>* bytes, size_t at, uint32_t v) {
  for (int i = 0; i < 4; ++i) (*bytes)[at + i] = static_cast<uint8_t>(v >> (24 - 8 * i));
}

template <class T>
using In = maploc::runtime::Input<T>;
const auto kLatest = maploc::runtime::InputPolicy::Latest();

maploc::image_t Image(int32_t size) {
  maploc::image_t img{};
  img.width = size, img.height = 1, img.stride = size, img.pixel_format = maploc::image_t::FORMAT_GRAY8;
  img.size = size;
  img.data.assign(static_cast<size_t>(size), 7);
  return img;
}

// Byte offset of image_t.size on the wire: fingerprint 8, utime 8, seq, width, height, stride 4 each, format 1.
constexpr size_t kImageSizeField = 8 + 8 + 4 * 4 + 1;

}  // namespace

TEST_CASE("decode guard: a valid image decodes through Input") {
  In<maploc::image_t> input("TEST", kLatest);
  const std::vector<uint8_t> bytes = Encode(Image(5));
  input.OnRaw(bytes.data(), bytes.size(), 0);
  REQUIRE(input.Take());
  CHECK(input.msg().size == 5);
  CHECK(input.msg().data.size() == 5);
  CHECK(input.decode_errors() == 0);
}

TEST_CASE("decode guard: negative and oversized array counts are decode errors") {
  for (uint32_t count : {0xffffffffu, 0x80000000u, 0x7fffffffu, 6u}) {  // 6: one more than the 5 bytes sent
    std::vector<uint8_t> bytes = Encode(Image(5));
    PutBe32(&bytes, kImageSizeField, count);
    In<maploc::image_t> input("TEST", kLatest);
    input.OnRaw(bytes.data(), bytes.size(), 0);
    CHECK_FALSE(input.Take());
    CHECK(input.decode_errors() == 1);
    CHECK(input.msg().data.capacity() == 0);  // nothing was allocated for the claimed count
  }
}

TEST_CASE("decode guard: string lengths below one or beyond the message are decode errors") {
  maploc::module_stats_t stats{};  // lcm-gen's classes leave their scalars uninitialised
  stats.module = "mcl";
  // The module string's length prefix follows fingerprint, utime and seq; it counts the NUL.
  constexpr size_t kModuleLength = 8 + 8 + 4;
  for (uint32_t length : {0u, 0xffffffffu, 0x80000000u, 1000u}) {
    std::vector<uint8_t> bytes = Encode(stats);
    PutBe32(&bytes, kModuleLength, length);
    In<maploc::module_stats_t> input("TEST", kLatest);
    input.OnRaw(bytes.data(), bytes.size(), 0);
    CHECK_FALSE(input.Take());
    CHECK(input.decode_errors() == 1);
  }
  In<maploc::module_stats_t> input("TEST", kLatest);
  const std::vector<uint8_t> bytes = Encode(stats);
  input.OnRaw(bytes.data(), bytes.size(), 0);
  REQUIRE(input.Take());
  CHECK(input.msg().module == "mcl");
}
