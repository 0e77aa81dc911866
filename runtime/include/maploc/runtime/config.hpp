#pragma once
#include "maploc/common/strings.hpp"
// Strict YAML configuration (STYLE.md practice 2, Drake's strict loading): a module reads its
// keys through ConfigNode, which records every key asked for; after every module has been
// configured, CheckAllUsed() rejects any key in the file that nobody asked for, naming the file,
// the line, the full key and the closest valid key. Every value read (default or from the file)
// is recorded in an "effective" tree printed by `maploc run --print-config` and published on
// CONFIG. Type mismatches throw maploc::Error naming file:line, the key and the expected type.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace maploc::runtime {

struct ConfigState;  // shared by all nodes of one document (config.cpp)

class ConfigNode {
 public:
  /// Parses a YAML file; throws maploc::Error when it is missing or not valid YAML.
  static ConfigNode LoadFile(const std::string& path);
  /// Parses YAML text; `source_name` is used in error messages in place of a file name.
  static ConfigNode FromString(const std::string& yaml, const std::string& source_name);
  /// An empty mapping (for tests and defaults).
  ConfigNode();

  // Optional scalars: the default is used (and recorded as effective) when the key is absent.
  double Get(const std::string& key, double default_value) const;
  int64_t Get(const std::string& key, int64_t default_value) const;
  int Get(const std::string& key, int default_value) const;
  bool Get(const std::string& key, bool default_value) const;
  std::string Get(const std::string& key, const std::string& default_value) const;
  std::string Get(const std::string& key, const char* default_value) const;
  std::vector<int> Get(const std::string& key, const std::vector<int>& default_value) const;
  std::vector<double> Get(const std::string& key, const std::vector<double>& default_value) const;
  std::vector<std::string> Get(const std::string& key, const std::vector<std::string>& default_value) const;
  /// A required string; throws naming the key when it is absent.
  std::string RequireString(const std::string& key) const;

  bool Has(const std::string& key) const;
  /// A nested mapping (an empty one when absent; throws when the key holds a non-mapping).
  ConfigNode Child(const std::string& key) const;
  /// Keys of this mapping in file order (marks them as known).
  std::vector<std::string> Keys() const;

  /// Marks every key below this node as known (a section deliberately not read, e.g. a source
  /// module that the log replaces in replay).
  void MarkAllKnown() const;
  /// Throws maploc::Error for the first key in the document nobody asked for.
  void CheckAllUsed() const;
  /// "<file>: <path>.<key>" for messages of callers that validate values themselves.
  std::string Where(const std::string& key) const;
  const std::string& File() const;
  /// The effective configuration (every value read, defaults included) as YAML.
  std::string EffectiveYaml() const;

 private:
  ConfigNode(std::shared_ptr<ConfigState> state, std::vector<std::string> path);
  std::shared_ptr<ConfigState> state_;
  std::vector<std::string> path_;  // keys from the document root to this mapping
};

/// Levenshtein distance (for "did you mean"): the one in modules/common.
using maploc::EditDistance;

}  // namespace maploc::runtime
