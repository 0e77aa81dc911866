#include <catch2/catch.hpp>

#include "maploc/common/error.hpp"
#include "maploc/runtime/config.hpp"

using maploc::Error;
using maploc::runtime::ConfigNode;

namespace {
std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("config reads values and defaults", "[config]") {
  auto cfg = ConfigNode::FromString("modules:\n  camera:\n    rate_hz: 12.5\n    kitti: data/x\n", "t.yaml");
  auto cam = cfg.Child("modules").Child("camera");
  CHECK(cam.Get("rate_hz", 10.0) == Approx(12.5));
  CHECK(cam.Get("kitti", std::string()) == "data/x");
  CHECK(cam.Get("missing_int", 7) == 7);
  CHECK_NOTHROW(cfg.CheckAllUsed());
  const std::string eff = cfg.EffectiveYaml();
  CHECK(eff.find("missing_int: 7") != std::string::npos);  // defaults are part of the effective config
  CHECK(eff.find("rate_hz: 12.5") != std::string::npos);
}

TEST_CASE("config unknown key names file line key and closest key", "[config]") {
  auto cfg = ConfigNode::FromString("modules:\n  camera:\n    rat_hz: 10\n", "t.yaml");
  auto cam = cfg.Child("modules").Child("camera");
  cam.Get("rate_hz", 10.0);
  cam.Get("kitti", std::string());
  const std::string msg = ErrorOf([&] { cfg.CheckAllUsed(); });
  CHECK(msg.find("t.yaml:3") != std::string::npos);
  CHECK(msg.find("unknown key 'modules.camera.rat_hz'") != std::string::npos);
  CHECK(msg.find("did you mean 'modules.camera.rate_hz'") != std::string::npos);
}

TEST_CASE("config unknown nested section is rejected", "[config]") {
  auto cfg = ConfigNode::FromString("bus:\n  url: memq://\nbuss:\n  x: 1\n", "t.yaml");
  cfg.Child("bus").Get("url", std::string());
  const std::string msg = ErrorOf([&] { cfg.CheckAllUsed(); });
  CHECK(msg.find("unknown key 'buss'") != std::string::npos);
  CHECK(msg.find("did you mean 'bus'") != std::string::npos);
}

TEST_CASE("config type mismatch names key and expected type", "[config]") {
  auto cfg = ConfigNode::FromString("a:\n  rate_hz: fast\n", "t.yaml");
  const std::string msg = ErrorOf([&] { cfg.Child("a").Get("rate_hz", 1.0); });
  CHECK(msg.find("t.yaml:2: a.rate_hz: expected a number, got 'fast'") != std::string::npos);
}

TEST_CASE("config missing file and bad yaml are errors", "[config]") {
  CHECK(ErrorOf([] { ConfigNode::LoadFile("/nonexistent/x.yaml"); }).find("/nonexistent/x.yaml") != std::string::npos);
  CHECK(ErrorOf([] { ConfigNode::FromString("a: [1, 2", "bad.yaml"); }).find("bad.yaml: not valid YAML") !=
        std::string::npos);
  CHECK(ErrorOf([] { ConfigNode::FromString("- 1\n- 2\n", "list.yaml"); }).find("mapping") != std::string::npos);
}

TEST_CASE("config text that is not well-formed UTF-8 is refused with its line", "[config]") {
  // Each byte sequence is ill-formed by RFC 3629: a lone continuation byte, an overlong form of
  // '/' (C0 AF), an overlong 3-byte form (E0 80 AF), a surrogate (ED A0 80), an overlong 4-byte form
  // (F0 8C 90 93, which the fuzzer found read back as other text), above U+10FFFF (F4 90 80 80)
  // and a truncated sequence at the end.
  for (const std::string bad : {"\x80", "\xc0\xaf", "\xe0\x80\xaf", "\xed\xa0\x80", "\xf0\x8c\x90\x93",
                                "\xf4\x90\x80\x80", "\xe2\x82"}) {
    const std::string yaml = "a:\n  b: \"x" + bad + "\"\n";
    INFO("bytes " << bad.size());
    CHECK(ErrorOf([&] { ConfigNode::FromString(yaml, "u.yaml"); }).find("u.yaml:2: not UTF-8") != std::string::npos);
  }
  // Well-formed sequences of every length at the range edges pass: U+0080, U+0800, U+D7FF,
  // U+E000, U+10000, U+10FFFF.
  const std::string good = "a:\n  b: \"\xc2\x80 \xe0\xa0\x80 \xed\x9f\xbf \xee\x80\x80 \xf0\x90\x80\x80 \xf4\x8f\xbf\xbf\"\n";
  auto cfg = ConfigNode::FromString(good, "g.yaml");
  CHECK(cfg.Child("a").Get("b", std::string()).size() == 2 + 3 + 3 + 3 + 4 + 4 + 5);
}

TEST_CASE("config reading does not modify the document", "[config]") {
  // yaml-cpp node assignment aliases data; reading a nested key twice must give the same value.
  auto cfg = ConfigNode::FromString("a:\n  b:\n    c: 1\n    d: 2\n", "t.yaml");
  CHECK(cfg.Child("a").Child("b").Get("c", 0) == 1);
  CHECK(cfg.Child("a").Child("b").Get("d", 0) == 2);
  CHECK(cfg.Child("a").Child("b").Get("c", 0) == 1);
  CHECK_NOTHROW(cfg.CheckAllUsed());
}

TEST_CASE("edit distance", "[config]") {
  CHECK(maploc::runtime::EditDistance("rate_hz", "rate_hz") == 0);
  CHECK(maploc::runtime::EditDistance("rat_hz", "rate_hz") == 1);
  CHECK(maploc::runtime::EditDistance("", "abc") == 3);
  CHECK(maploc::runtime::EditDistance("kitten", "sitting") == 3);
}
