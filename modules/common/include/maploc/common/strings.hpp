#pragma once
// Strict configuration support: "did you mean ...?" (the one edit distance of the project) and
// whole-string number parsing.
#include <string>
#include <vector>

namespace maploc {

/// Levenshtein distance (insertions, deletions, substitutions all cost 1).
int EditDistance(const std::string& a, const std::string& b);

/// The candidate closest to `key` by EditDistance (the first of equals); "" when none.
std::string ClosestName(const std::string& key, const std::vector<std::string>& candidates);

/// Strict number parse for parameter overrides: true when the whole of `text` is one number
/// (std::stod syntax, no trailing characters), stored in *value.
bool ParseWholeDouble(const std::string& text, double* value);

/// The shortest decimal text that reads back to exactly `v` (0.3, not 0.29999999999999999).
std::string ShortestText(double v);

/// `text` as it may be quoted in an error message about a file's content: printable ASCII kept,
/// every other byte written \xNN, cut to `max_chars` characters of the original with "..." after,
/// so a binary or garbage file never sends raw bytes (terminal control codes) to the terminal.
std::string PrintableExcerpt(const std::string& text, size_t max_chars = 32);

}  // namespace maploc
