#include <catch2/catch.hpp>

#include <algorithm>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "maploc/bench_ping_t.hpp"
#include "maploc/common/error.hpp"
#include "maploc/ground_truth_t.hpp"
#include "maploc/runtime/log_dispatch.hpp"
#include "maploc/common/build_paths.hpp"

using maploc::bench_ping_t;
using maploc::ground_truth_t;
using maploc::runtime::LogDispatch;
using maploc::runtime::LogDispatchStats;
using maploc::runtime::LogEvent;
using maploc::runtime::LogReader;
using maploc::runtime::LogWriter;

namespace {
std::string TmpPath(const std::string& name) { return std::string(MAPLOC_BINARY_DIR) + "/tests/" + name; }

template <class Msg>
std::vector<uint8_t> Encode(Msg m) {
  std::vector<uint8_t> buf(static_cast<size_t>(m.getEncodedSize()));
  m.encode(buf.data(), 0, static_cast<int>(buf.size()));
  return buf;
}
std::vector<uint8_t> Ping(int seq) {
  bench_ping_t m{};
  m.utime = 1000 + seq;
  m.seq = seq;
  return Encode(m);
}
std::vector<uint8_t> Truth(int seq) {
  ground_truth_t m{};
  m.utime = 1000 + seq;
  m.seq = seq;
  m.x = 0.5 * seq;
  m.has_map_pose = true;
  return Encode(m);
}

// Event i (i = 0..n-1): even i on GROUND_TRUTH, odd i on PING, every fifth also a NOISE event
// nobody subscribes to. `bytes(i, channel, encoded)` may replace an event's bytes.
template <class Bytes>
void WriteMixedLog(const std::string& path, int n, Bytes bytes) {
  LogWriter w(path);
  for (int i = 0; i < n; ++i) {
    const std::string ch = i % 2 == 0 ? "GROUND_TRUTH" : "PING";
    const std::vector<uint8_t> d = bytes(i, i % 2 == 0 ? Truth(i) : Ping(i));
    w.Write(1000 + i, ch, d.data(), d.size());
    if (i % 5 == 0) w.Write(1000 + i, "NOISE", "xyz", 3);
  }
}

// Registers handlers on both channels and the raw one; `order` gets "G<seq>" / "P<seq>" in
// delivery order, `raw` every event's channel.
void Subscribe(LogDispatch* d, std::vector<std::string>* order, std::vector<std::string>* raw) {
  d->OnAny([raw](const LogEvent& ev) { raw->push_back(ev.channel); });
  d->On<ground_truth_t>("GROUND_TRUTH", [order](const ground_truth_t& m, const LogEvent& ev) {
    CHECK(ev.timestamp_us == m.utime);
    CHECK(m.x == 0.5 * m.seq);
    order->push_back("G" + std::to_string(m.seq));
  });
  d->On<bench_ping_t>("PING", [order](const bench_ping_t& m) { order->push_back("P" + std::to_string(m.seq)); });
}

std::vector<std::string> Expected(int n, const std::vector<int>& skipped) {
  std::vector<std::string> out;
  for (int i = 0; i < n; ++i) {
    if (std::find(skipped.begin(), skipped.end(), i) != skipped.end()) continue;
    out.push_back((i % 2 == 0 ? "G" : "P") + std::to_string(i));
  }
  return out;
}
}  // namespace

TEST_CASE("log dispatch hands typed messages of two channels to their handlers in file order", "[log][dispatch]") {
  const std::string p = TmpPath("dispatch_order.lcm");
  WriteMixedLog(p, 12, [](int, std::vector<uint8_t> d) { return d; });
  LogDispatch d;
  std::vector<std::string> order, raw;
  Subscribe(&d, &order, &raw);
  const LogDispatchStats s = d.Run(p);
  CHECK(order == Expected(12, {}));
  // 12 typed events + NOISE after events 0, 5 and 10; the raw handler sees all of them.
  CHECK(s.events == 15);
  REQUIRE(raw.size() == 15);
  CHECK(raw[1] == "NOISE");
  CHECK(s.delivered == 12);
  CHECK(s.total_decode_errors() == 0);
  CHECK(s.clean());
  CHECK(s.first_problem.empty());
}

TEST_CASE("log dispatch counts undecodable events on their channel and delivers the rest in order", "[log][dispatch]") {
  const std::string p = TmpPath("dispatch_garbage.lcm");
  WriteMixedLog(p, 12, [](int i, std::vector<uint8_t> d) {
    // Event 5 (PING): garbage, its LCM fingerprint is wrong, the decoder fails.
    if (i == 5) return std::vector<uint8_t>{0xde, 0xad, 0xbe, 0xef, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
    // Event 8 (GROUND_TRUTH): a valid message followed by 3 stray bytes: decodes short.
    if (i == 8) d.insert(d.end(), {1, 2, 3});
    return d;
  });
  LogDispatch d;
  std::vector<std::string> order, raw;
  Subscribe(&d, &order, &raw);
  const LogDispatchStats s = d.Run(p);
  CHECK(order == Expected(12, {5, 8}));
  CHECK(s.events == 15);  // both events are well formed for the reader
  CHECK(s.delivered == 10);
  CHECK(s.decode_errors.at("PING") == 1);
  CHECK(s.decode_errors.at("GROUND_TRUTH") == 1);
  CHECK(s.total_decode_errors() == 2);
  CHECK(s.corrupted == 0);
  CHECK_FALSE(s.truncated);
  CHECK_FALSE(s.clean());
  // The first problem is event 5's (the writer numbers events in order, NOISE included: 5 + 2).
  CHECK_THAT(s.first_problem, Catch::Contains(p) && Catch::Contains("event 6 on PING") &&
                                  Catch::Contains("the decoder rejects its 16 bytes"));
  CHECK_THAT(s.Summary(), Catch::Contains("2 decode error(s) (GROUND_TRUTH 1, PING 1)"));
}

TEST_CASE("log dispatch on a log cut inside an event delivers the earlier events and reports truncation", "[log][dispatch]") {
  const std::string p = TmpPath("dispatch_trunc.lcm");
  WriteMixedLog(p, 12, [](int, std::vector<uint8_t> d) { return d; });
  // Cut the file in the middle of the 9th event (typed event 7, PING): header read, data short.
  LogReader scan(p);
  LogEvent ev;
  int64_t cut = -1;
  while (scan.Next(&ev))
    if (ev.channel == "PING" && ev.timestamp_us == 1007) cut = ev.file_offset + 28 + 4 + 5;
  REQUIRE(cut > 0);
  std::vector<char> bytes;
  {
    std::ifstream in(p, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  REQUIRE(static_cast<int64_t>(bytes.size()) > cut);
  bytes.resize(static_cast<size_t>(cut));
  {
    std::ofstream out(p, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  LogDispatch d;
  std::vector<std::string> order, raw;
  Subscribe(&d, &order, &raw);
  const LogDispatchStats s = d.Run(p);
  CHECK(order == Expected(7, {}));  // typed events 0..6
  CHECK(s.truncated);
  CHECK(s.total_decode_errors() == 0);
  CHECK_FALSE(s.clean());
  CHECK_THAT(s.first_problem, Catch::Contains("truncated"));
  CHECK_THAT(s.Summary(), Catch::Contains(p) && Catch::Contains("truncated"));
}

TEST_CASE("log dispatch on a missing file throws an error naming the path", "[log][dispatch]") {
  LogDispatch d;
  d.On<bench_ping_t>("PING", [](const bench_ping_t&) {});
  CHECK_THROWS_AS(d.Run("/nonexistent/dispatch.lcm"), maploc::Error);
  CHECK_THROWS_WITH(d.Run("/nonexistent/dispatch.lcm"), Catch::Contains("/nonexistent/dispatch.lcm"));
}
