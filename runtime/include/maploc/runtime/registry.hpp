#pragma once
// Module types by name, so `maploc run --config F` instantiates `modules: {<name>: {type: T}}`.
// A module registers its factory from its Register<Name>Cli(), which main() calls before parsing
// the command line (no static-initialisation tricks):
//   runtime::RegisterModule("vo", "stereo visual odometry", [] { return std::make_unique<VoNode>(); });
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "maploc/runtime/module.hpp"

namespace maploc::runtime {

using ModuleFactory = std::function<std::unique_ptr<Module>()>;

/// Registers (or replaces) a module type.
void RegisterModule(const std::string& type, const std::string& summary, ModuleFactory factory);
/// Creates a module; throws maploc::Error naming the closest registered type when unknown.
std::unique_ptr<Module> CreateModule(const std::string& type);
bool IsModuleRegistered(const std::string& type);
/// "type: summary" lines, sorted.
std::vector<std::string> RegisteredModules();

}  // namespace maploc::runtime
