#include <catch2/catch.hpp>

#include <cstdio>
#include <fstream>
#include <random>

#include <lcm/lcm-cpp.hpp>

#include "maploc/bench_ping_t.hpp"
#include "maploc/common/error.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/common/build_paths.hpp"

using maploc::runtime::LogEvent;
using maploc::runtime::LogReader;
using maploc::runtime::LogWriter;

namespace {
std::string TmpPath(const std::string& name) { return std::string(MAPLOC_BINARY_DIR) + "/tests/" + name; }

std::vector<uint8_t> Ping(int seq) {
  maploc::bench_ping_t m{};
  m.utime = 1000000 + seq * 100000;
  m.seq = seq;
  m.hop = 0;
  std::vector<uint8_t> buf(static_cast<size_t>(m.getEncodedSize()));
  m.encode(buf.data(), 0, static_cast<int>(buf.size()));
  return buf;
}

void WriteLog(const std::string& path, int n) {
  LogWriter w(path);
  for (int i = 0; i < n; ++i) {
    const auto b = Ping(i);
    w.Write(1000000 + i * 100000, i % 2 ? "PING" : "PONG", b.data(), b.size());
  }
}

std::vector<uint8_t> ReadAll(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
void WriteAll(const std::string& p, const std::vector<uint8_t>& d) {
  std::ofstream out(p, std::ios::binary);
  out.write(reinterpret_cast<const char*>(d.data()), static_cast<std::streamsize>(d.size()));
}
}  // namespace

TEST_CASE("log round trip through our writer and reader", "[log]") {
  const std::string p = TmpPath("roundtrip.lcm");
  WriteLog(p, 25);
  LogReader r(p);
  LogEvent ev;
  int n = 0;
  while (r.Next(&ev)) {
    CHECK(ev.eventnum == n);
    CHECK(ev.timestamp_us == 1000000 + n * 100000);
    CHECK(ev.channel == (n % 2 ? "PING" : "PONG"));
    maploc::bench_ping_t m;
    REQUIRE(m.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) > 0);
    CHECK(m.seq == n);
    ++n;
  }
  CHECK(n == 25);
  CHECK(r.corrupted() == 0);
  CHECK_FALSE(r.truncated());
}

TEST_CASE("log written by us is read by LCM's own reader", "[log]") {
  const std::string p = TmpPath("lcm_compat.lcm");
  WriteLog(p, 10);
  lcm::LogFile f(p, "r");
  REQUIRE(f.good());
  int n = 0;
  while (const lcm::LogEvent* ev = f.readNextEvent()) {
    CHECK(ev->eventnum == n);
    ++n;
  }
  CHECK(n == 10);
}

TEST_CASE("missing empty and non-log files are clear errors", "[log]") {
  CHECK_THROWS_WITH(LogReader("/nonexistent/a.lcm"), Catch::Contains("/nonexistent/a.lcm cannot be opened"));
  const std::string empty = TmpPath("empty.lcm");
  WriteAll(empty, {});
  CHECK_THROWS_WITH(LogReader(empty), Catch::Contains("is empty"));
  const std::string junk = TmpPath("junk.lcm");
  WriteAll(junk, {'h', 'e', 'l', 'l', 'o', '\n'});
  CHECK_THROWS_WITH(LogReader(junk), Catch::Contains("is not an LCM log"));
}

TEST_CASE("truncated log replays the complete events and reports truncation", "[log]") {
  const std::string p = TmpPath("trunc.lcm");
  WriteLog(p, 10);
  auto d = ReadAll(p);
  d.resize(d.size() - 7);  // cut into the last event's data
  WriteAll(p, d);
  LogReader r(p);
  LogEvent ev;
  int n = 0;
  while (r.Next(&ev)) ++n;
  CHECK(n == 9);
  CHECK(r.truncated());
  CHECK_THAT(r.first_problem(), Catch::Contains("truncated"));
}

TEST_CASE("corrupted event in the middle is skipped and counted and the rest replays", "[log]") {
  const std::string p = TmpPath("corrupt.lcm");
  WriteLog(p, 20);
  auto d = ReadAll(p);
  // Find the header of event 10 and overwrite 40 bytes from there with random bytes.
  LogReader scan(p);
  LogEvent ev;
  int64_t off10 = -1;
  while (scan.Next(&ev))
    if (ev.eventnum == 10) off10 = ev.file_offset;
  REQUIRE(off10 > 0);
  std::mt19937 rng(7);
  for (int i = 0; i < 40; ++i) d[static_cast<size_t>(off10 + i)] = static_cast<uint8_t>(rng() & 0xff);
  d[static_cast<size_t>(off10)] = 0x00;  // make sure the sync word is broken
  WriteAll(p, d);

  LogReader r(p);
  std::vector<int64_t> seen;
  while (r.Next(&ev)) seen.push_back(ev.eventnum);
  CHECK(r.corrupted() == 1);
  CHECK_FALSE(r.truncated());
  REQUIRE(seen.size() == 19);
  CHECK(seen[9] == 9);
  CHECK(seen[10] == 11);  // event 10 lost, 11..19 still there
  CHECK(seen.back() == 19);
  CHECK_THAT(r.first_problem(), Catch::Contains("damaged event at byte " + std::to_string(off10)));
}
