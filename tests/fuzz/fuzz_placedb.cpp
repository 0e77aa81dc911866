// The place-database reader (modules/placerec PlaceDatabase::Parse, what Load reads from a file).
// The file ends with an FNV-1a checksum that a mutation almost never matches; so that the fields
// behind it are reached, bit 0 of byte 0 selects whether the harness rewrites the last 8 bytes with
// the checksum of the rest (the bytes after byte 0 are the file). A file that parses serialises
// back to the same database.
#include <cstdint>
#include <cstring>
#include <string>

#include "fuzz_util.hpp"
#include "maploc/common/error.hpp"
#include "maploc/placerec/database.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  std::string bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
  if ((data[0] & 1) != 0 && bytes.size() >= 8) {
    const uint64_t sum = maploc::placerec::Fnv1a64(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size() - 8);
    std::memcpy(&bytes[bytes.size() - 8], &sum, 8);  // the layout Serialise writes
  }
  try {
    const auto db = maploc::placerec::PlaceDatabase::Parse(bytes, "fuzz.placedb");
    // Not byte-identical to the input (the pad byte and on_road != 0 are written canonically), but
    // what Serialise writes parses back to a database that serialises to the same bytes.
    const std::string written = db.Serialise();
    // A version-1 file is written in the current format (one has_codes byte more).
    const size_t upgrade = db.file_version() == maploc::placerec::PlaceDatabase::kVersion ? 0 : 1;
    maploc::fuzz::Check(written.size() == bytes.size() + upgrade, "a database serialises to its file's size");
    maploc::fuzz::Check(maploc::placerec::PlaceDatabase::Parse(written, "written.placedb").Serialise() == written,
                        "a serialised database parses back to the same database");
  } catch (const maploc::Error& e) {
    maploc::fuzz::CheckPrintable(e.what());
  }
  return 0;
}
