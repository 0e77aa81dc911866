#include "gtsam_anchor.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>

#include <yaml-cpp/yaml.h>

#include "maploc/common/build_paths.hpp"
#include "maploc/common/error.hpp"

namespace maploc::graph {
namespace {

namespace fs = std::filesystem;

constexpr int kExitNoGtsam = 3;  // gtsam_anchor.py: the module does not import
constexpr int kExitNotFound = 127;  // the shell: no such command
constexpr int kExitNotExecutable = 126;

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string LastLine(const fs::path& p) {
  std::ifstream in(p);
  std::string line, last;
  while (std::getline(in, line)) {
    if (!line.empty()) last = line;
  }
  return last;
}

struct Output {
  int code = -1;
  std::string out, err;  // last non-empty line of each
};

/// Runs `python script args` with stdout and stderr to temporary files (the script's messages
/// become the one error line of the command, never extra output).
Output RunScript(const std::string& python, const std::string& script, const std::string& args) {
  static int calls = 0;
  const fs::path tmp = fs::temp_directory_path();
  const std::string tag = "maploc_gtsam_" + std::to_string(::getpid()) + "_" + std::to_string(calls++);
  const fs::path out = tmp / (tag + ".out"), err = tmp / (tag + ".err");
  const std::string cmd = Quote(python) + " " + Quote(script) + " " + args + " >" + Quote(out.string()) + " 2>" +
                          Quote(err.string());
  const int status = std::system(cmd.c_str());
  Output o;
  o.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  o.out = LastLine(out);
  o.err = LastLine(err);
  std::error_code ec;
  fs::remove(out, ec);
  fs::remove(err, ec);
  return o;
}

YAML::Node ParseJsonLine(const std::string& line, const std::string& what) {
  try {
    YAML::Node n = YAML::Load(line);  // a JSON object is a YAML flow mapping
    if (n.IsMap()) return n;
  } catch (const YAML::Exception&) {
  }
  throw Error("GTSAM anchor on " + what + ": expected one JSON line, got '" + line + "'");
}

}  // namespace

std::string DefaultAnchorPython() {
  const char* venv = std::getenv("MAPLOC_VENV");
  const std::string dir = venv && *venv ? std::string(venv) : std::string(MAPLOC_SOURCE_DIR) + "/.venv";
  return dir + "/bin/python";
}

GtsamAnchor::GtsamAnchor(std::string python)
    : python_(std::move(python)), script_(std::string(MAPLOC_SOURCE_DIR) + "/modules/graph/tools/gtsam_anchor.py") {
  const std::string pip = "install it with: " + python_ + " -m pip install gtsam==4.3.0";
  if (python_.find('/') != std::string::npos && !fs::exists(python_)) {
    throw Error("--anchor-gtsam: python '" + python_ + "' not found (pass --anchor-gtsam PYTHON, a Python where "
                "`pip install gtsam==4.3.0` was run)");
  }
  if (!fs::exists(script_)) throw Error("--anchor-gtsam: " + script_ + " not found");
  const Output o = RunScript(python_, script_, "--check");
  if (o.code == kExitNotFound || o.code == kExitNotExecutable) {
    throw Error("--anchor-gtsam: python '" + python_ + "' does not run (pass --anchor-gtsam PYTHON)");
  }
  if (o.code == kExitNoGtsam) throw Error("--anchor-gtsam: python module gtsam not found in " + python_ + "; " + pip);
  if (o.code != 0) throw Error("--anchor-gtsam: " + python_ + " " + script_ + " --check failed: " + o.err);
  const YAML::Node n = ParseJsonLine(o.out, "--check");
  version_ = n["gtsam"] ? n["gtsam"].as<std::string>() : "?";
}

GtsamRun GtsamAnchor::Run(const std::string& file, int repeats) const {
  const Output o = RunScript(python_, script_, "--repeats " + std::to_string(repeats) + " " + Quote(file));
  if (o.code != 0) {
    throw Error("GTSAM anchor on " + file + " failed (exit " + std::to_string(o.code) + "): " + o.err);
  }
  const YAML::Node n = ParseJsonLine(o.out, file);
  GtsamRun r;
  if (n["skipped"]) {
    r.skipped = n["skipped"].as<std::string>();
    return r;
  }
  try {
    r.time_ms = n["time_ms"].as<double>();
    r.iterations = n["iterations"].as<int>();
    r.chi2_initial = n["chi2_initial"].as<double>();
    r.chi2 = n["chi2"].as<double>();
  } catch (const YAML::Exception& e) {
    throw Error("GTSAM anchor on " + file + ": missing or bad field in '" + o.out + "' (" + e.what() + ")");
  }
  return r;
}

}  // namespace maploc::graph
