#include "maploc/runtime/config.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "maploc/common/error.hpp"

namespace maploc::runtime {

struct ConfigState {
  std::string file;
  YAML::Node root;
  YAML::Node effective;
  std::map<std::string, std::set<std::string>> known;  // mapping path -> keys asked for
  std::map<std::string, ParamDoc> docs;                 // dotted key -> what ReadParams knows of it
  std::map<std::string, std::string> overrides;         // dotted key -> "PATH=VALUE" of --param
};

namespace {

std::string JoinPath(const std::vector<std::string>& path, const std::string& key = "") {
  std::string s;
  for (const auto& p : path) s += (s.empty() ? "" : ".") + p;
  if (!key.empty()) s += (s.empty() ? "" : ".") + key;
  return s;
}

// yaml-cpp's Node assignment rebinds shared data (n = n[k] corrupts the tree), so lookups recurse
// through const references and copies only.
YAML::Node Lookup(const YAML::Node& n, const std::vector<std::string>& path, size_t i = 0) {
  if (i == path.size()) return n;
  if (!n.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
  const YAML::Node child = n[path[i]];
  if (!child) return YAML::Node(YAML::NodeType::Undefined);
  return Lookup(child, path, i + 1);
}

void SetIn(YAML::Node node, const std::vector<std::string>& path, size_t i, const std::string& key,
           const YAML::Node& value) {
  if (i == path.size()) {
    node[key] = value;
    return;
  }
  SetIn(node[path[i]], path, i + 1, key, value);
}

void SetEffective(YAML::Node& effective, const std::vector<std::string>& path, const std::string& key,
                  const YAML::Node& value) {
  SetIn(effective, path, 0, key, value);
}

}  // namespace


ConfigNode::ConfigNode() : state_(std::make_shared<ConfigState>()) {
  state_->file = "<empty config>";
  state_->root = YAML::Node(YAML::NodeType::Map);
  state_->effective = YAML::Node(YAML::NodeType::Map);
}

ConfigNode::ConfigNode(std::shared_ptr<ConfigState> state, std::vector<std::string> path)
    : state_(std::move(state)), path_(std::move(path)) {}

namespace {
// Every mapping key is a plain scalar (the strict checks compare keys as text): a complex key
// (`? [a, b]: 1`, `? : 1`) is an error naming the file and the line, not yaml-cpp's "bad
// conversion" thrown later from CheckAllUsed.
void RequireScalarKeys(const YAML::Node& n, const std::string& source) {
  if (!n.IsMap()) return;
  for (const auto& kv : n) {
    if (!kv.first.IsScalar()) {
      const int line = kv.first.Mark().line >= 0 ? kv.first.Mark().line : kv.second.Mark().line;
      throw Error(source + (line >= 0 ? ":" + std::to_string(line + 1) : std::string()) +
                  ": a key must be a plain name, not " +
                  (kv.first.IsNull() ? "empty" : kv.first.IsMap() ? "a mapping" : "a sequence"));
    }
    RequireScalarKeys(kv.second, source);
  }
}
}  // namespace

namespace {
// YAML text is Unicode: bytes that are not UTF-8 would be read, but --print-config would write
// them back as other characters. Well-formed UTF-8 (RFC 3629, Unicode table 3-7): no overlong
// forms (C0, C1, E0 80-9F, F0 80-8F), no surrogates (ED A0-BF), nothing above U+10FFFF (F4 90-BF,
// F5-FF). Returns the 1-based line of the first invalid sequence, 0 if none.
int FirstNonUtf8Line(const std::string& text) {
  int line = 1;
  for (size_t i = 0; i < text.size();) {
    const auto c = static_cast<unsigned char>(text[i]);
    size_t n = 0;
    unsigned char lo = 0x80, hi = 0xbf;  // allowed range of the second byte
    if (c < 0x80) n = 1;
    else if (c >= 0xc2 && c <= 0xdf) n = 2;
    else if (c >= 0xe0 && c <= 0xef) n = 3, lo = c == 0xe0 ? 0xa0 : 0x80, hi = c == 0xed ? 0x9f : 0xbf;
    else if (c >= 0xf0 && c <= 0xf4) n = 4, lo = c == 0xf0 ? 0x90 : 0x80, hi = c == 0xf4 ? 0x8f : 0xbf;
    if (n == 0 || i + n > text.size()) return line;
    for (size_t k = 1; k < n; ++k) {
      const auto b = static_cast<unsigned char>(text[i + k]);
      if (k == 1 ? (b < lo || b > hi) : (b >> 6) != 0x2) return line;
    }
    if (c == '\n') ++line;
    i += n;
  }
  return 0;
}
}  // namespace

ConfigNode ConfigNode::FromString(const std::string& yaml, const std::string& source_name) {
  auto state = std::make_shared<ConfigState>();
  state->file = source_name;
  if (const int line = FirstNonUtf8Line(yaml))
    throw Error(source_name + ":" + std::to_string(line) + ": not UTF-8 text (a YAML config is Unicode)");
  try {
    state->root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    // yaml-cpp quotes the offending character raw (e.g. an unknown escape): escape it.
    throw Error(source_name + ": not valid YAML: " + PrintableExcerpt(e.what(), 240));
  }
  if (state->root.IsNull()) state->root = YAML::Node(YAML::NodeType::Map);
  if (!state->root.IsMap()) throw Error(source_name + ": expected a YAML mapping at the top level");
  RequireScalarKeys(state->root, source_name);
  state->effective = YAML::Node(YAML::NodeType::Map);
  return ConfigNode(state, {});
}

ConfigNode ConfigNode::LoadFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error("config file " + path + " cannot be opened (missing or unreadable)");
  std::stringstream ss;
  ss << in.rdbuf();
  return FromString(ss.str(), path);
}

const std::string& ConfigNode::File() const { return state_->file; }

namespace {
std::vector<std::string> SplitPath(const std::string& dotted) {
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    const size_t dot = dotted.find('.', start);
    parts.push_back(dotted.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
    if (dot == std::string::npos) return parts;
    start = dot + 1;
  }
}

// One `--param PATH=VALUE` into the document root, creating the mappings on the way.
void ApplyOverride(ConfigState& s, const std::string& text) {
  const size_t eq = text.find('=');
  const std::string dotted = eq == std::string::npos ? "" : text.substr(0, eq);
  const std::vector<std::string> path = SplitPath(dotted);
  bool empty_part = false;
  for (const auto& p : path) empty_part = empty_part || p.empty();
  if (eq == std::string::npos || empty_part || eq + 1 == text.size())
    throw Error("--param " + text + ": expected PATH=VALUE with a dotted key path (e.g. mcl.road.num_particles=500)");
  YAML::Node value;
  try {
    value = YAML::Load(text.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    throw Error("--param " + text + ": the value is not valid YAML: " + PrintableExcerpt(e.what(), 240));
  }
  RequireScalarKeys(value, "--param " + text);
  std::vector<std::string> parent(path.begin(), path.end() - 1);
  for (size_t i = 0; i < parent.size(); ++i) {
    const std::vector<std::string> prefix(parent.begin(), parent.begin() + static_cast<std::ptrdiff_t>(i) + 1);
    const YAML::Node n = Lookup(s.root, prefix);
    if (n && !n.IsNull() && !n.IsMap())
      throw Error("--param " + text + ": " + JoinPath(prefix) + " is not a mapping in " + s.file);
  }
  SetIn(s.root, parent, 0, path.back(), value);
  s.overrides[dotted] = text;
}
}  // namespace

void ConfigNode::ApplyOverrides(const std::vector<std::string>& overrides) {
  for (const auto& text : overrides) ApplyOverride(*state_, text);
}

ConfigNode ConfigNode::FromOverrides(const std::vector<std::string>& overrides) {
  ConfigNode n;
  n.state_->file = "<--param>";
  n.ApplyOverrides(overrides);
  return n;
}

void ConfigNode::Describe(const std::string& key, const ParamDoc& doc) const {
  state_->docs[JoinPath(path_, key)] = doc;
}

std::string ConfigNode::Where(const std::string& key) const {
  const auto o = state_->overrides.find(JoinPath(path_, key));
  if (o != state_->overrides.end()) return "--param " + JoinPath(path_, key);
  const YAML::Node n = Lookup(state_->root, path_);
  std::string line;
  if (n.IsMap() && n[key]) line = ":" + std::to_string(n[key].Mark().line + 1);
  return state_->file + line + ": " + JoinPath(path_, key);
}

bool ConfigNode::Has(const std::string& key) const {
  state_->known[JoinPath(path_)].insert(key);
  const YAML::Node n = Lookup(state_->root, path_);
  return n.IsMap() && n[key] && !n[key].IsNull();
}

namespace {
template <class T>
T GetAs(const ConfigState& s, const std::vector<std::string>& path, const std::string& key, const T& def,
        const char* expected, bool* found, const std::string& where) {
  const YAML::Node n = Lookup(s.root, path);
  *found = false;
  if (!n.IsMap() || !n[key] || n[key].IsNull()) return def;
  *found = true;
  try {
    return n[key].as<T>();
  } catch (const YAML::Exception&) {
    std::string got = n[key].IsScalar() ? "'" + PrintableExcerpt(n[key].Scalar()) + "'" : "a non-scalar";
    throw Error(where + ": expected " + expected + ", got " + got);
  }
}
}  // namespace

namespace {
// The effective value as YAML: a finite double as its shortest text that reads back to the same
// double (0.3, not yaml-cpp's 0.29999999999999999); everything else as yaml-cpp writes it.
template <typename T>
YAML::Node EffectiveScalar(T v) {
  if constexpr (std::is_same_v<T, double>) {
    if (std::isfinite(v)) return YAML::Node(ShortestText(v));
  }
  return YAML::Node(v);
}
}  // namespace

#define MAPLOC_CONFIG_GET(TYPE, EXPECTED)                                                       \
  TYPE ConfigNode::Get(const std::string& key, TYPE default_value) const {                      \
    state_->known[JoinPath(path_)].insert(key);                                                  \
    bool found = false;                                                                          \
    TYPE v = GetAs<TYPE>(*state_, path_, key, default_value, EXPECTED, &found, Where(key));      \
    SetEffective(state_->effective, path_, key, EffectiveScalar(v));                             \
    return v;                                                                                    \
  }
MAPLOC_CONFIG_GET(double, "a number")
MAPLOC_CONFIG_GET(int64_t, "an integer")
MAPLOC_CONFIG_GET(int, "an integer")
MAPLOC_CONFIG_GET(bool, "true or false")
#undef MAPLOC_CONFIG_GET

std::string ConfigNode::Get(const std::string& key, const std::string& default_value) const {
  state_->known[JoinPath(path_)].insert(key);
  bool found = false;
  std::string v = GetAs<std::string>(*state_, path_, key, default_value, "a string", &found, Where(key));
  SetEffective(state_->effective, path_, key, YAML::Node(v));
  return v;
}
std::string ConfigNode::Get(const std::string& key, const char* default_value) const {
  return Get(key, std::string(default_value));
}

namespace {
template <typename T>
std::vector<T> GetList(const ConfigState& s, const std::vector<std::string>& path, const std::string& key,
                       const std::vector<T>& def, const char* expected, const std::string& where, YAML::Node* list) {
  bool found = false;
  std::vector<T> v = GetAs<std::vector<T>>(s, path, key, def, expected, &found, where);
  *list = YAML::Node(YAML::NodeType::Sequence);
  for (const T& x : v) list->push_back(EffectiveScalar(x));
  list->SetStyle(YAML::EmitterStyle::Flow);
  return v;
}
}  // namespace

#define MAPLOC_CONFIG_GET_LIST(TYPE, EXPECTED)                                                          \
  std::vector<TYPE> ConfigNode::Get(const std::string& key, const std::vector<TYPE>& default_value) const { \
    state_->known[JoinPath(path_)].insert(key);                                                          \
    YAML::Node list;                                                                                     \
    std::vector<TYPE> v = GetList<TYPE>(*state_, path_, key, default_value, EXPECTED, Where(key), &list); \
    SetEffective(state_->effective, path_, key, list);                                                   \
    return v;                                                                                            \
  }
MAPLOC_CONFIG_GET_LIST(int, "a list of integers")
MAPLOC_CONFIG_GET_LIST(double, "a list of numbers")
MAPLOC_CONFIG_GET_LIST(std::string, "a list of strings")
#undef MAPLOC_CONFIG_GET_LIST

std::string ConfigNode::RequireString(const std::string& key) const {
  if (!Has(key)) throw Error(state_->file + ": " + JoinPath(path_, key) + ": required key is missing");
  return Get(key, std::string());
}

ConfigNode ConfigNode::Child(const std::string& key) const {
  state_->known[JoinPath(path_)].insert(key);
  const YAML::Node n = Lookup(state_->root, path_);
  if (n.IsMap() && n[key] && !n[key].IsNull() && !n[key].IsMap())
    throw Error(Where(key) + ": expected a mapping of keys");
  std::vector<std::string> p = path_;
  p.push_back(key);
  return ConfigNode(state_, p);
}

std::vector<std::string> ConfigNode::Keys() const {
  std::vector<std::string> keys;
  const YAML::Node n = Lookup(state_->root, path_);
  if (!n.IsMap()) return keys;
  for (const auto& kv : n) keys.push_back(kv.first.as<std::string>());
  return keys;
}

namespace {
// The first --param that set `dotted` or a key below it ("" when none did).
std::string OverrideBelow(const ConfigState& s, const std::string& dotted) {
  for (const auto& [path, text] : s.overrides)
    if (path == dotted || path.rfind(dotted + ".", 0) == 0) return text;
  return "";
}

void CheckNode(const ConfigState& s, const YAML::Node& n, std::vector<std::string>& path) {
  if (!n.IsMap()) return;
  const std::string here = JoinPath(path);
  auto it = s.known.find(here);
  for (const auto& kv : n) {
    const std::string key = kv.first.as<std::string>();
    const bool known = it != s.known.end() && it->second.count(key) > 0;
    if (!known) {
      const std::string param = OverrideBelow(s, JoinPath(path, key));
      std::string msg = (param.empty() ? s.file + ":" + std::to_string(kv.first.Mark().line + 1)
                                       : "--param " + param) +
                        ": unknown key '" + PrintableExcerpt(JoinPath(path, key), 120) + "'";
      std::string best;
      int best_d = 1 << 30;
      if (it != s.known.end()) {
        for (const auto& cand : it->second) {
          const int d = EditDistance(key, cand);
          if (d < best_d) best_d = d, best = cand;
        }
      }
      if (!best.empty()) msg += " (did you mean '" + JoinPath(path, best) + "'?)";
      else msg += " (this section takes no keys)";
      throw Error(msg);
    }
    path.push_back(key);
    CheckNode(s, kv.second, path);
    path.pop_back();
  }
}
}  // namespace

namespace {
void MarkKnown(ConfigState& s, const YAML::Node& n, std::vector<std::string>& path) {
  if (!n.IsMap()) return;
  for (const auto& kv : n) {
    const std::string key = kv.first.as<std::string>();
    s.known[JoinPath(path)].insert(key);
    path.push_back(key);
    MarkKnown(s, kv.second, path);
    path.pop_back();
  }
}
}  // namespace

void ConfigNode::MarkAllKnown() const {
  std::vector<std::string> path = path_;
  MarkKnown(*state_, Lookup(state_->root, path_), path);
}

void ConfigNode::CheckAllUsed() const {
  std::vector<std::string> path;
  CheckNode(*state_, state_->root, path);
}

namespace {
std::string DocComment(const ParamDoc& d, bool value) {
  std::string c;
  if (value) c = "default " + (d.default_value.empty() ? std::string("\"\"") : d.default_value);
  if (!d.unit.empty()) c += (c.empty() ? "[" : " [") + d.unit + "]";
  if (!d.doc.empty()) c += (c.empty() ? "" : " ") + d.doc;
  return c;
}

// The effective tree in the order the keys were read, each documented key followed by its comment.
void EmitEffective(YAML::Emitter& out, const ConfigState& s, const YAML::Node& n, std::vector<std::string>& path) {
  out << YAML::BeginMap;
  for (const auto& kv : n) {
    const std::string key = kv.first.as<std::string>();
    path.push_back(key);
    const auto doc = s.docs.find(JoinPath(path));
    out << YAML::Key << key << YAML::Value;
    if (kv.second.IsMap()) {
      if (doc != s.docs.end()) out << YAML::Comment(DocComment(doc->second, false));
      EmitEffective(out, s, kv.second, path);
    } else {
      out << kv.second;
      if (doc != s.docs.end()) out << YAML::Comment(DocComment(doc->second, true));
    }
    path.pop_back();
  }
  out << YAML::EndMap;
}
}  // namespace

std::string ConfigNode::EffectiveYaml() const {
  YAML::Emitter out;
  if (state_->docs.empty()) {
    out << state_->effective;  // exactly as before for configs read without ReadParams
  } else {
    std::vector<std::string> path;
    EmitEffective(out, *state_, state_->effective, path);
  }
  return std::string(out.c_str()) + "\n";
}

}  // namespace maploc::runtime
