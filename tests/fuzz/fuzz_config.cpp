// Config parsing: YAML text through runtime::ConfigNode and runtime::ReadParams of real parameter
// structs (the map's nested MapParams with string lists and ranges, the graph solver's options
// with enums), then the strict check for unknown keys and the effective config. Any input either
// reads or is refused with maploc::Error; a config that reads prints an effective YAML that
// reads back to the same values.
#include <cstdint>
#include <string>

#include "fuzz_util.hpp"
#include "maploc/common/error.hpp"
#include "maploc/graph/solver.hpp"
#include "maploc/map/map.hpp"
#include "maploc/runtime/config.hpp"
#include "maploc/runtime/params.hpp"

namespace {

struct Parsed {
  maploc::map::MapParams map;
  maploc::graph::SolverOptions solver;
  std::string effective;
};

Parsed Read(const std::string& yaml, const char* name) {
  Parsed p;
  const auto root = maploc::runtime::ConfigNode::FromString(yaml, name);
  maploc::runtime::ReadParams(root.Child("map"), &p.map);
  maploc::runtime::ReadParams(root.Child("solver"), &p.solver);
  root.CheckAllUsed();
  p.effective = root.EffectiveYaml();
  return p;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string yaml(reinterpret_cast<const char*>(data), size);
  Parsed first;
  try {
    first = Read(yaml, "fuzz.yaml");
  } catch (const maploc::Error& e) {
    maploc::fuzz::CheckPrintable(e.what());
    return 0;  // refused with file, key and expectation: the expected outcome for most inputs
  }
  // The effective config is documented to be accepted back by --config with the same values.
  Parsed again;
  try {
    again = Read(first.effective, "effective.yaml");
  } catch (const maploc::Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    maploc::fuzz::Check(false, "the effective config reads back");
  }
  maploc::fuzz::Check(again.map.Hash() == first.map.Hash(), "the effective config holds the same map params");
  maploc::fuzz::Check(again.effective == first.effective, "the effective config is a fixed point");
  return 0;
}
