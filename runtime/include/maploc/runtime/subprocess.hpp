#pragma once
// Running another program from a command (the benchmarks' out-of-tree anchors): argv directly,
// no shell, its stdout and stderr captured, killed when it outlives a time limit.
#include <string>
#include <vector>

namespace maploc::runtime {

struct ProcessResult {
  int exit_code = -1;  // the program's exit status; 127 when it could not be executed (not found),
                       // 126 when it is not executable (as a shell reports them); -1 when signalled
  int signal = 0;      // the signal that ended it, 0 when it exited
  std::string out, err;
};

/// Runs argv[0] (a path, or a name looked up on PATH) with the arguments argv[1..]; waits at most
/// `limit_s` seconds (<= 0: no limit). Throws maploc::Error naming argv[0] when it cannot be started
/// or when it is killed at the limit.
ProcessResult RunCaptured(const std::vector<std::string>& argv, double limit_s);

/// The last non-empty line of `text` ("" when none): a program's one-line answer or message.
std::string LastLine(const std::string& text);

}  // namespace maploc::runtime
