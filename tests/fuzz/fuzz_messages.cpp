// Every message type through the runtime's input path: the bus thread's OnRaw (header, fingerprint,
// sequence tracking, mailbox) and the module thread's Input<T>::Take (the LCM decode into the
// persistent message). Input: byte 0 picks the type (modulo the number of types) and whether the
// type's fingerprint is put in front of the rest (bit 7 clear) or the rest goes on the bus as it
// is (a foreign or damaged header). A decoded message must encode, and decode to the same message.
#include <algorithm>
#include <cstdint>
#include <vector>

#include "fuzz_util.hpp"
#include "maploc/all_types.hpp"
#include "maploc/runtime/module.hpp"

namespace {

template <class T>
void DecodeAs(const uint8_t* data, size_t size, bool with_fingerprint) {
  std::vector<uint8_t> wire;
  if (with_fingerprint) {
    const uint64_t h = static_cast<uint64_t>(T::getHash());
    for (int i = 7; i >= 0; --i) wire.push_back(static_cast<uint8_t>(h >> (8 * i)));  // big-endian
  }
  wire.insert(wire.end(), data, data + size);
  maploc::runtime::Input<T> input("FUZZ", maploc::runtime::InputPolicy::Fifo(2));
  input.OnRaw(wire.data(), wire.size(), 0);
  input.OnRaw(wire.data(), wire.size(), 1);  // the same bytes again: decode into a used message
  int decoded = 0;
  while (input.Take()) {
    ++decoded;
    const T& msg = input.msg();
    const int n = msg.getEncodedSize();
    maploc::fuzz::Check(n > 0 && static_cast<size_t>(n) <= wire.size(), "encoded size within the received bytes");
    // LCM accepts what it does not write back (a string with a NUL inside is encoded up to the NUL,
    // a string's last byte is not checked to be NUL), so the check is that one encode gives
    // bytes that decode and encode to themselves, not that it reproduces the wire.
    std::vector<uint8_t> once(static_cast<size_t>(n));
    const int m = msg.encode(once.data(), 0, n);
    maploc::fuzz::Check(m > 0 && m <= n, "a decoded message encodes");
    T copy;
    maploc::fuzz::Check(copy.decode(once.data(), 0, m) == m, "an encoded message decodes");
    std::vector<uint8_t> twice(static_cast<size_t>(m));
    maploc::fuzz::Check(copy.encode(twice.data(), 0, m) == m && std::equal(twice.begin(), twice.end(), once.begin()),
                        "encode(decode(encode(x))) == encode(x)");
  }
  maploc::fuzz::Check(decoded + input.decode_errors() + input.wrong_type() == 2,
                      "every message is decoded or counted");
}

using DecodeFn = void (*)(const uint8_t*, size_t, bool);
#define MAPLOC_FUZZ_DECODER(t) &DecodeAs<maploc::t>,
constexpr DecodeFn kDecoders[] = {MAPLOC_FOR_EACH_LCM_TYPE(MAPLOC_FUZZ_DECODER)};
#undef MAPLOC_FUZZ_DECODER
constexpr size_t kNumTypes = sizeof(kDecoders) / sizeof(kDecoders[0]);

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const DecodeFn decode = kDecoders[(data[0] & 0x7f) % kNumTypes];
  decode(data + 1, size - 1, (data[0] & 0x80) == 0);
  return 0;
}
