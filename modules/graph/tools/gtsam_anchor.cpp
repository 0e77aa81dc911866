#include "gtsam_anchor.hpp"


#include <cstdlib>
#include <vector>
#include <filesystem>
#include <string>
#include <utility>

#include <yaml-cpp/yaml.h>

#include "maploc/common/build_paths.hpp"
#include "maploc/common/error.hpp"
#include "maploc/runtime/subprocess.hpp"

namespace maploc::graph {
namespace {

namespace fs = std::filesystem;

constexpr int kExitNoGtsam = 3;  // gtsam_anchor.py: the module does not import
constexpr int kExitNotFound = 127;  // RunCaptured: no such program
constexpr int kExitNotExecutable = 126;

struct Output {
  int code = -1;         // exit status; -1 when signalled
  std::string out, err;  // last non-empty line of each
};

/// Runs `python script args...` with its stdout and stderr captured (the script's messages become
/// the one error line of the command, never extra output).
Output RunScript(const std::string& python, const std::string& script, std::vector<std::string> args) {
  args.insert(args.begin(), {python, script});
  const runtime::ProcessResult r = runtime::RunCaptured(args, 0.0);
  return Output{r.exit_code, runtime::LastLine(r.out), runtime::LastLine(r.err)};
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
  const Output o = RunScript(python_, script_, {"--check"});
  if (o.code == kExitNotFound || o.code == kExitNotExecutable) {
    throw Error("--anchor-gtsam: python '" + python_ + "' does not run (pass --anchor-gtsam PYTHON)");
  }
  if (o.code == kExitNoGtsam) throw Error("--anchor-gtsam: python module gtsam not found in " + python_ + "; " + pip);
  if (o.code != 0) throw Error("--anchor-gtsam: " + python_ + " " + script_ + " --check failed: " + o.err);
  const YAML::Node n = ParseJsonLine(o.out, "--check");
  version_ = n["gtsam"] ? n["gtsam"].as<std::string>() : "?";
}

GtsamRun GtsamAnchor::Run(const std::string& file, int repeats, bool lago, const std::string& ours) const {
  std::vector<std::string> args = {"--repeats", std::to_string(repeats), "--init", lago ? "lago" : "file"};
  if (!ours.empty()) args.insert(args.end(), {"--ours", ours});
  args.push_back(file);
  const Output o = RunScript(python_, script_, args);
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
    r.init = n["init"].as<std::string>();
    r.time_ms = n["time_ms"].as<double>();
    r.init_ms = n["init_ms"].as<double>();
    r.cpu_ms = n["cpu_ms"].as<double>();
    r.chi2_start = n["chi2_start"].as<double>();
    r.iterations = n["iterations"].as<int>();
    r.chi2_initial = n["chi2_initial"].as<double>();
    r.chi2 = n["chi2"].as<double>();
    r.chi2_gtsam_local = n["chi2_gtsam_local"].as<double>();
    if (n["ours_chi2_gtsam_local"]) r.ours_chi2_gtsam_local = n["ours_chi2_gtsam_local"].as<double>();
  } catch (const YAML::Exception& e) {
    throw Error("GTSAM anchor on " + file + ": missing or bad field in '" + o.out + "' (" + e.what() + ")");
  }
  return r;
}

}  // namespace maploc::graph
