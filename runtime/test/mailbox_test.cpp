#include <catch2/catch.hpp>

#include <cstring>
#include <string>
#include <thread>

#include "maploc/runtime/mailbox.hpp"

using maploc::runtime::InputPolicy;
using maploc::runtime::Mailbox;

namespace {
void PushStr(Mailbox& m, const std::string& s) { m.Push(s.data(), s.size(), 0); }
std::string PopStr(Mailbox& m) {
  std::vector<uint8_t> buf;
  size_t n = 0;
  int64_t t = 0;
  if (!m.Pop(&buf, &n, &t)) return "<none>";
  return std::string(reinterpret_cast<const char*>(buf.data()), n);
}
}  // namespace

TEST_CASE("latest mailbox keeps the newest and counts overwrites", "[mailbox]") {
  Mailbox m(InputPolicy::Latest());
  PushStr(m, "a");
  PushStr(m, "bb");
  PushStr(m, "c");
  CHECK(m.dropped() == 2);  // a and bb were never read
  CHECK(m.Pending() == 1);
  CHECK(PopStr(m) == "c");
  CHECK(PopStr(m) == "<none>");
  PushStr(m, "d");
  CHECK(PopStr(m) == "d");
  CHECK(m.dropped() == 2);  // read before the next arrival: no drop
}

TEST_CASE("fifo mailbox keeps order and rejects when full", "[mailbox]") {
  Mailbox m(InputPolicy::Fifo(3));
  for (const char* s : {"1", "2", "3", "4", "5"}) PushStr(m, s);
  CHECK(m.dropped() == 2);
  CHECK(PopStr(m) == "1");
  CHECK(PopStr(m) == "2");
  PushStr(m, "6");
  CHECK(PopStr(m) == "3");
  CHECK(PopStr(m) == "6");  // 4 and 5 were rejected, the run stays contiguous
  CHECK(PopStr(m) == "<none>");
}

TEST_CASE("mailbox buffers circulate without loss of content", "[mailbox]") {
  // Big then small then big messages through swapped buffers must come out byte-exact.
  Mailbox m(InputPolicy::Fifo(2));
  std::vector<uint8_t> buf;
  for (int round = 0; round < 50; ++round) {
    const std::string s(static_cast<size_t>((round * 37) % 500 + 1), static_cast<char>('a' + round % 26));
    PushStr(m, s);
    CHECK(PopStr(m) == s);
  }
}

TEST_CASE("mailbox counts every message under concurrent producer", "[mailbox]") {
  Mailbox m(InputPolicy::Fifo(8));
  constexpr int kN = 20000;
  std::thread producer([&] {
    for (int i = 0; i < kN; ++i) m.Push(&i, sizeof(i), i);
  });
  int64_t popped = 0, last = -1;
  bool ordered = true;
  std::vector<uint8_t> buf;
  size_t n;
  int64_t t;
  auto drain = [&] {
    while (m.Pop(&buf, &n, &t)) {
      int v;
      std::memcpy(&v, buf.data(), sizeof(v));
      ordered = ordered && v > last;
      last = v;
      ++popped;
    }
  };
  while (popped + m.dropped() < kN) drain();
  producer.join();
  drain();
  CHECK(ordered);
  CHECK(popped + m.dropped() == kN);  // nothing lost silently
}
