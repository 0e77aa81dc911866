#pragma once
// Benchmark output: every `maploc bench ...` prints a human table and, as its last line,
// `RESULT {json}` for machines. Percentile() is the one percentile definition of the project
// (nearest rank on a sorted copy), used by benchmarks; the runtime's histograms approximate it.
#include <string>
#include <utility>
#include <vector>

namespace maploc {

/// Nearest-rank percentile (q in [0, 100]) of the values; NaN for an empty input.
double Percentile(std::vector<double> values, double q);

/// A flat JSON object built in insertion order: numbers, strings, booleans, raw JSON values.
class JsonObject {
 public:
  JsonObject& Add(const std::string& key, double value);
  JsonObject& Add(const std::string& key, long long value);
  JsonObject& Add(const std::string& key, int value) { return Add(key, static_cast<long long>(value)); }
  JsonObject& Add(const std::string& key, const std::string& value);
  JsonObject& Add(const std::string& key, const char* value) { return Add(key, std::string(value)); }
  JsonObject& AddBool(const std::string& key, bool value);
  JsonObject& AddRaw(const std::string& key, const std::string& json);  // nested object / list
  std::string Str() const;

 private:
  std::vector<std::pair<std::string, std::string>> fields_;
};

/// Joins already-serialised JSON values into a list.
std::string JsonList(const std::vector<std::string>& items);

/// Prints `RESULT <json>` on stdout and flushes.
void PrintResult(const JsonObject& result);

}  // namespace maploc
