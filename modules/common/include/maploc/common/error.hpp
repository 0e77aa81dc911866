#pragma once
// One exception type for configuration-time and input errors. The message is a complete,
// single-line sentence naming the file, the field and what was expected; the CLI prints it
// as `maploc <command>: error: <message>` and exits non-zero.
#include <stdexcept>
#include <string>

namespace maploc {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace maploc
