#pragma once
// "Did you mean ...?" support for strict configuration: the one edit distance of the project.
#include <string>
#include <vector>

namespace maploc {

/// Levenshtein distance (insertions, deletions, substitutions all cost 1).
int EditDistance(const std::string& a, const std::string& b);

/// The candidate closest to `key` by EditDistance (the first of equals); "" when none.
std::string ClosestName(const std::string& key, const std::vector<std::string>& candidates);

}  // namespace maploc
