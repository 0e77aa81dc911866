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
