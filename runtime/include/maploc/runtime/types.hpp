#pragma once
// The message set known to this build, by fingerprint (for the monitor and for replay errors).
#include <cstdint>
#include <string>

namespace maploc::runtime {

/// "maploc.stereo_frame_t" for a known fingerprint, "" otherwise.
std::string TypeNameOfFingerprint(int64_t fingerprint);
/// "maploc.stereo_frame_t" or "an unknown type (fingerprint 0x1234abcd...)".
std::string DescribeFingerprint(int64_t fingerprint);

}  // namespace maploc::runtime
