#pragma once
// Helpers shared by the placerec commands (file and folder handling stays out of the core).
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "maploc/runtime/cli.hpp"

namespace maploc::placerec {

/// `explicit_dir` when given, else the first existing `<project>/../shared/data/<name>` (the
/// worktree layout puts the project one level deeper, so `../../shared` is tried too). Throws
/// maploc::Error listing the paths tried.
std::string ResolveDataDir(const std::string& explicit_dir, const std::string& name);
/// Image files (.jpg .jpeg .png .pgm .ppm .bmp) of a folder, sorted by name; throws when none.
std::vector<std::string> ListImages(const std::string& dir);
/// cv::imread as BGR (grey images are expanded); throws naming the file.
cv::Mat ReadImage(const std::string& path, bool grey = false);

std::string RunScaling(int max_nodes);
void RegisterPlacerecBench(cli::Cli& cli);
void RegisterPlacedbCli(cli::Cli& cli);

}  // namespace maploc::placerec
