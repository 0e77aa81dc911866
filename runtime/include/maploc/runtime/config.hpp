#pragma once
// Strict YAML configuration (STYLE.md practice 2, Drake's strict loading): a module reads its
// keys through ConfigNode, which records every key asked for; after every module has been
// configured, CheckAllUsed() rejects any key in the file that nobody asked for, naming the file,
// the line, the full key and the closest valid key. Every value read (default or from the file)
// is recorded in an "effective" tree printed by `maploc run --print-config` and published on
// CONFIG. Type mismatches throw maploc::Error naming file:line, the key and the expected type.
// Values given on the command line (`--param PATH=VALUE`, ApplyOverrides) enter the same tree as
// if the file had them; errors about them name `--param` and the path instead of file:line.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "maploc/common/strings.hpp"

namespace maploc::runtime {

/// What the effective YAML says about a value read through ReadParams (runtime/params.hpp):
/// printed as a comment after the value, `key: 500  # default 1000 [-] particles while tracking`.
struct ParamDoc {
  std::string default_value;  // as text
  std::string unit;           // "-" for dimensionless; empty for enums, strings, sections
  std::string doc;            // one line
};

struct ConfigState;  // shared by all nodes of one document (config.cpp)

class ConfigNode {
 public:
  /// Parses a YAML file; throws maploc::Error when it is missing or not valid YAML.
  static ConfigNode LoadFile(const std::string& path);
  /// Parses YAML text; `source_name` is used in error messages in place of a file name.
  static ConfigNode FromString(const std::string& yaml, const std::string& source_name);
  /// An empty mapping (for tests and defaults).
  ConfigNode();
  /// An empty document with `PATH=VALUE` overrides applied (see ApplyOverrides).
  static ConfigNode FromOverrides(const std::vector<std::string>& overrides);

  /// Applies `PATH=VALUE` overrides (the `--param` of `maploc run`) to the document, as if the file
  /// had them: PATH is the dotted key (`mcl.road.num_particles=500` is `num_particles` under
  /// `mcl: road:`), VALUE is YAML (`3`, `0.5`, `true`, `name`, `[1, 2]`). Call it on the root node
  /// before any value is read. A later override of the same path wins. Throws maploc::Error naming
  /// `--param` for a malformed override or a path through a non-mapping; an unknown key is
  /// reported by CheckAllUsed like a key of the file (`--param PATH=VALUE: unknown key ...`).
  void ApplyOverrides(const std::vector<std::string>& overrides);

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
  /// Attaches default, unit and doc to `key` of this mapping (a value or a section), printed as a
  /// comment in EffectiveYaml. Used by ReadParams; plain Get values print without one.
  void Describe(const std::string& key, const ParamDoc& doc) const;
  /// The effective configuration (every value read, defaults included) as YAML that --config
  /// accepts back; values read through ReadParams carry `# default D [unit] doc`.
  std::string EffectiveYaml() const;

 private:
  ConfigNode(std::shared_ptr<ConfigState> state, std::vector<std::string> path);
  std::shared_ptr<ConfigState> state_;
  std::vector<std::string> path_;  // keys from the document root to this mapping
};

/// Levenshtein distance (for "did you mean"): the one in modules/common.
using maploc::EditDistance;

}  // namespace maploc::runtime
