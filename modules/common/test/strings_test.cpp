#include <catch2/catch.hpp>

#include "maploc/common/strings.hpp"

using namespace maploc;

TEST_CASE("closest name and edit distance for did-you-mean messages", "[common]") {
  REQUIRE(EditDistance("kitten", "sitting") == 3);
  REQUIRE(EditDistance("", "abc") == 3);
  REQUIRE(ClosestName("gate_chi", {"knn", "gate_chi2", "gate"}) == "gate_chi2");
  REQUIRE(ClosestName("x", {}).empty());
}

TEST_CASE("whole-string number parsing rejects trailing text", "[common]") {
  double v = -1.0;
  REQUIRE(ParseWholeDouble("2.5", &v));
  REQUIRE(v == 2.5);
  REQUIRE(ParseWholeDouble("-1e-3", &v));
  REQUIRE(v == -1e-3);
  v = 7.0;
  REQUIRE_FALSE(ParseWholeDouble("2.5m", &v));
  REQUIRE_FALSE(ParseWholeDouble("abc", &v));
  REQUIRE_FALSE(ParseWholeDouble("", &v));
  REQUIRE_FALSE(ParseWholeDouble("1e999", &v));  // out of range
  REQUIRE(v == 7.0);                             // untouched on failure
}

TEST_CASE("printable excerpts of file content keep ASCII and escape every other byte", "[common]") {
  CHECK(maploc::PrintableExcerpt("VERTEX_SE2") == "VERTEX_SE2");
  CHECK(maploc::PrintableExcerpt(std::string("a\x1b[2Jb\n\xff", 8)) == "a\\x1b[2Jb\\x0a\\xff");
  CHECK(maploc::PrintableExcerpt(std::string(40, 'x'), 32) == std::string(32, 'x') + "...");
  const std::string garbage = {'\0', '\x07', '\x9b', 'z'};
  const std::string e = maploc::PrintableExcerpt(garbage);
  CHECK(e == "\\x00\\x07\\x9bz");
  for (char c : e) CHECK((c >= 0x20 && c < 0x7f));
}

TEST_CASE("shortest text of a double reads back to the same double", "[common]") {
  CHECK(maploc::ShortestText(0.3) == "0.3");
  CHECK(maploc::ShortestText(1e-06) == "1e-06");
  for (double v : {0.1 + 0.2, 1.0 / 3.0, 3.141592653589793, -2.5e300}) CHECK(std::stod(maploc::ShortestText(v)) == v);
}
