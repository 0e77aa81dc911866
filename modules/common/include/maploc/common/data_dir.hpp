#pragma once
// The one lookup of the project's data folder: data sets live in `shared/data/` next to the
// checkout (<root>/../shared/data), or two levels up for a git worktree one level deeper
// (<root>/../../shared/data). The project root is an argument, so this code stays free of the
// build: adapters, tools and tests pass MAPLOC_SOURCE_DIR (build_paths.hpp).
#include <string>
#include <vector>

namespace maploc {

/// The places a data set may be, in the order they are tried: <root>/../shared/data/<name>, then
/// <root>/../../shared/data/<name>. `name` may be a file or folder below the data folder, or
/// empty for the data folder itself.
std::vector<std::string> DataDirCandidates(const std::string& project_root, const std::string& name);

/// `explicit_dir` when it is not empty (it must exist), else the first existing candidate,
/// weakly canonical. Throws maploc::Error naming every path tried.
std::string FindDataDir(const std::string& project_root, const std::string& name,
                        const std::string& explicit_dir = "");

/// FindDataDir without the error, for the default of a command-line option: when no candidate
/// exists, the first one (the command then reports the missing path when it opens it).
std::string DefaultDataDir(const std::string& project_root, const std::string& name = "");

/// A configured path "../shared/data/<rel>" that does not exist from the working directory means
/// <rel> in the project's data folder, wherever the checkout is: DefaultDataDir(root) + "/" + rel.
/// Every other path comes back unchanged.
std::string ResolveSharedDataPath(const std::string& project_root, const std::string& path);

}  // namespace maploc
