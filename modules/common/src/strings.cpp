#include "maploc/common/strings.hpp"

#include <algorithm>
#include <charconv>
#include <stdexcept>
#include <string>

namespace maploc {

int EditDistance(const std::string& a, const std::string& b) {
  std::vector<int> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = static_cast<int>(j);
  for (size_t i = 1; i <= a.size(); ++i) {
    int diag = row[0];
    row[0] = static_cast<int>(i);
    for (size_t j = 1; j <= b.size(); ++j) {
      const int up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::string ClosestName(const std::string& key, const std::vector<std::string>& candidates) {
  std::string best;
  int best_d = -1;
  for (const std::string& c : candidates) {
    const int d = EditDistance(key, c);
    if (best_d < 0 || d < best_d) {
      best_d = d;
      best = c;
    }
  }
  return best;
}

bool ParseWholeDouble(const std::string& text, double* value) {
  try {
    size_t pos = 0;
    const double d = std::stod(text, &pos);
    if (pos != text.size()) return false;
    *value = d;
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

std::string ShortestText(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

std::string PrintableExcerpt(const std::string& text, size_t max_chars) {
  static const char kHex[] = "0123456789abcdef";
  std::string out;
  for (size_t i = 0; i < text.size() && i < max_chars; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 0xf];
    }
  }
  if (text.size() > max_chars) out += "...";
  return out;
}

}  // namespace maploc
