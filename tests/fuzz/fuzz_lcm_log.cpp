// The LCM log reader (runtime/src/lcm_log.cpp) on arbitrary files: it either refuses the file with
// maploc::Error or reads events, skipping damaged stretches and stopping at a truncation; it never
// reads outside an event or past the file, and a second pass after Rewind() sees the same events.
#include <cstdint>
#include <string>

#include "fuzz_util.hpp"
#include "maploc/common/error.hpp"
#include "maploc/runtime/lcm_log.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = maploc::fuzz::WriteTempFile(data, size, ".lcmlog");
  try {
    maploc::runtime::LogReader reader(path);
    maploc::runtime::LogEvent ev;
    int64_t first_pass = 0, bytes = 0;
    while (reader.Next(&ev)) {
      ++first_pass;
      bytes += static_cast<int64_t>(ev.channel.size() + ev.data.size());
      maploc::fuzz::Check(ev.file_offset >= 0 && ev.file_offset < reader.file_size(), "event inside the file");
    }
    maploc::fuzz::Check(bytes <= static_cast<int64_t>(size), "events hold no more bytes than the file");
    maploc::fuzz::Check(reader.offset() <= reader.file_size(), "offset within the file");
    maploc::fuzz::Check(first_pass == reader.events(), "events() counts what Next returned");
    reader.Rewind();
    int64_t second_pass = 0;
    while (reader.Next(&ev)) ++second_pass;
    maploc::fuzz::Check(second_pass == first_pass, "a second pass after Rewind reads the same events");
  } catch (const maploc::Error& e) {
    maploc::fuzz::CheckPrintable(e.what());
    // refused with a message naming the file: the expected outcome for most inputs
  }
  return 0;
}
