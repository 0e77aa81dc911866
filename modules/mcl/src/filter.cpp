#include "maploc/mcl/filter.hpp"

#include <mutex>

#include "maploc/common/error.hpp"

namespace maploc::mcl {

const char* FilterStateName(FilterState state) {
  switch (state) {
    case FilterState::kNotInitialized: return "NOT_INITIALIZED";
    case FilterState::kInitializing: return "INITIALIZING";
    case FilterState::kOk: return "OK";
    case FilterState::kOffRoad: return "OFF_ROAD";
    case FilterState::kReinit: return "REINIT";
  }
  return "UNKNOWN";
}

namespace {
struct Registry {
  std::mutex mutex;
  std::map<std::string, FilterFactory> factories;
};
Registry& GetRegistry() {
  static Registry registry;
  return registry;
}
}  // namespace

void RegisterFilterFactory(const std::string& name, FilterFactory factory) {
  Registry& r = GetRegistry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.factories[name] = std::move(factory);
}

std::vector<std::string> FilterNames() {
  Registry& r = GetRegistry();
  std::lock_guard<std::mutex> lock(r.mutex);
  std::vector<std::string> names;
  for (const auto& kv : r.factories) names.push_back(kv.first);
  return names;
}

std::unique_ptr<LocalizationFilter> MakeFilter(const std::string& name, const FilterContext& ctx) {
  FilterFactory factory;
  {
    Registry& r = GetRegistry();
    std::lock_guard<std::mutex> lock(r.mutex);
    auto it = r.factories.find(name);
    if (it != r.factories.end()) factory = it->second;
  }
  if (!factory) {
    std::string known;
    for (const auto& n : FilterNames()) known += (known.empty() ? "" : ", ") + n;
    throw Error("unknown localization filter '" + name + "' (known: " +
                (known.empty() ? "none registered" : known) + ")");
  }
  return factory(ctx);
}

}  // namespace maploc::mcl
