#pragma once
// Shared by the fuzz targets: the readers that take a path get the input through a file that
// lives for one call (libFuzzer runs one input at a time per process, so one name per process).
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace maploc::fuzz {

/// Writes the bytes to `<TMPDIR or /tmp>/maploc-fuzz-<pid><suffix>` and returns the path.
inline std::string WriteTempFile(const uint8_t* data, size_t size, const char* suffix) {
  const char* dir = std::getenv("TMPDIR");
  const std::string path = std::string(dir != nullptr && *dir != '\0' ? dir : "/tmp") + "/maploc-fuzz-" +
                           std::to_string(static_cast<long>(getpid())) + suffix;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) std::abort();  // the harness cannot run: not a finding about the input
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  return path;
}

/// A broken invariant found by a target (libFuzzer reports the abort with the input).
inline void Check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz invariant broken: %s\n", what);
    std::abort();
  }
}

/// Error messages go to a terminal: printable ASCII only (a reader quotes bad input escaped).
inline void CheckPrintable(const char* message) {
  for (const char* c = message; *c != '\0'; ++c) {
    if (*c < 0x20 || *c > 0x7e) {
      std::fprintf(stderr, "fuzz: error message with byte 0x%02x: %s\n", static_cast<unsigned char>(*c), message);
      std::abort();
    }
  }
}

}  // namespace maploc::fuzz
