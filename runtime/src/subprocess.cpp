#include "maploc/runtime/subprocess.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <thread>

#include "maploc/common/error.hpp"

namespace maploc::runtime {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/// The capture files of one call, removed on every exit path.
struct CaptureFiles {
  fs::path out, err;
  CaptureFiles() {
    static int calls = 0;
    const std::string tag = "maploc_run_" + std::to_string(::getpid()) + "_" + std::to_string(calls++);
    out = fs::temp_directory_path() / (tag + ".out");
    err = fs::temp_directory_path() / (tag + ".err");
  }
  ~CaptureFiles() {
    std::error_code ec;
    fs::remove(out, ec);
    fs::remove(err, ec);
  }
  CaptureFiles(const CaptureFiles&) = delete;
  CaptureFiles& operator=(const CaptureFiles&) = delete;
};

[[noreturn]] void ExecChild(const std::vector<std::string>& argv, const CaptureFiles& files) {
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const int fo = ::open(files.out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  const int fe = ::open(files.err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fo < 0 || fe < 0 || ::dup2(fo, STDOUT_FILENO) < 0 || ::dup2(fe, STDERR_FILENO) < 0) ::_exit(126);
  ::execvp(args[0], args.data());
  const int e = errno;
  char msg[256];
  const int n = std::snprintf(msg, sizeof(msg), "%s: %s\n", args[0], std::strerror(e));
  if (n > 0) {
    [[maybe_unused]] const ssize_t w = ::write(STDERR_FILENO, msg, static_cast<size_t>(n));
  }
  ::_exit(e == EACCES || e == ENOEXEC ? 126 : 127);
}

}  // namespace

ProcessResult RunCaptured(const std::vector<std::string>& argv, double limit_s) {
  if (argv.empty()) throw Error("RunCaptured: no program");
  const CaptureFiles files;
  const pid_t pid = ::fork();
  if (pid < 0) throw Error(argv[0] + ": cannot start it: fork failed: " + std::strerror(errno));
  if (pid == 0) ExecChild(argv, files);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(limit_s);
  int status = 0;
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (limit_s > 0 && std::chrono::steady_clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      char limit[32];
      std::snprintf(limit, sizeof(limit), "%.0f", limit_s);
      throw Error(argv[0] + ": no result after " + limit + " s, killed");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ProcessResult r;
  if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
  else r.exit_code = WEXITSTATUS(status);
  r.out = Slurp(files.out);
  r.err = Slurp(files.err);
  return r;
}

std::string LastLine(const std::string& text) {
  std::string line, last;
  std::istringstream in(text);
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return last;
}

}  // namespace maploc::runtime
