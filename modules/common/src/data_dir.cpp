#include "maploc/common/data_dir.hpp"

#include <filesystem>

#include "maploc/common/error.hpp"

namespace maploc {
namespace fs = std::filesystem;

std::vector<std::string> DataDirCandidates(const std::string& project_root, const std::string& name) {
  const std::string suffix = name.empty() ? "" : "/" + name;
  return {project_root + "/../shared/data" + suffix, project_root + "/../../shared/data" + suffix};
}

std::string FindDataDir(const std::string& project_root, const std::string& name, const std::string& explicit_dir) {
  if (!explicit_dir.empty()) {
    if (!fs::exists(explicit_dir)) throw Error(explicit_dir + ": data folder does not exist");
    return explicit_dir;
  }
  const std::vector<std::string> tried = DataDirCandidates(project_root, name);
  for (const auto& t : tried)
    if (fs::exists(t)) return fs::weakly_canonical(t).string();
  std::string list;
  for (const auto& t : tried) list += (list.empty() ? "" : " and ") + t;
  throw Error("data set '" + name + "' not found (tried " + list + "); pass its path on the command line");
}

std::string DefaultDataDir(const std::string& project_root, const std::string& name) {
  const std::vector<std::string> candidates = DataDirCandidates(project_root, name);
  for (const auto& c : candidates)
    if (fs::exists(c)) return fs::weakly_canonical(c).string();
  return candidates.front();
}

std::string ResolveSharedDataPath(const std::string& project_root, const std::string& path) {
  const std::string kShared = "../shared/data/";
  if (path.rfind(kShared, 0) != 0 || fs::exists(path)) return path;
  return DefaultDataDir(project_root) + "/" + path.substr(kShared.size());
}

}  // namespace maploc
