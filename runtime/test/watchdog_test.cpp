// The watchdog through the threaded runtime: a relay whose step hangs for 3 s (the `fault.stall_*`
// injection) is reported STALLED on its own STATS channel by the watchdog thread, the module
// downstream of it reports its input STALE, and both report ok again after the stall. Times are
// the recording's (the recorder stamps each message when the bus delivers it).
#include <catch2/catch.hpp>

#include <algorithm>
#include <vector>

#include "maploc/bench_ping_t.hpp"
#include "maploc/common/build_paths.hpp"
#include "maploc/module_stats_t.hpp"
#include "maploc/runtime/builtin_modules.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/runtime.hpp"

using namespace maploc::runtime;

namespace {
// ping 100 Hz for 6 s -> hop (its step hangs 1.5 s after the start, for 3 s) -> hop2.
constexpr const char* kStallChain = R"(
bus: {url: "memq://", stats_period_s: 1.0, watchdog: {period_ms: 50, stall_ms: 300, stale_factor: 5, stale_min_ms: 200}}
modules:
  ping: {count: 600, rate_hz: 100}
  hop: {type: relay, input: PING, output: PING_OUT, fifo: 8, fault: {stall_after_s: 1.5, stall_for_s: 3.0}}
  hop2: {type: relay, input: PING_OUT, output: PING_OUT2, fifo: 8}
)";
constexpr double kStallMs = 300, kPeriodMs = 50, kStallForMs = 3000, kStatsPeriodMs = 1000;

struct Report {
  int64_t t_us;
  int64_t state, stalled_ms, stale_mask;
};

int64_t CounterOf(const maploc::module_stats_t& m, const std::string& name) {
  for (size_t i = 0; i < m.counter_names.size(); ++i)
    if (m.counter_names[i] == name) return m.counter_values[i];
  FAIL("no counter " << name);
  return -1;
}
}  // namespace

TEST_CASE("a module stalled for 3 s is reported within 1 s and recovers", "[watchdog]") {
  RegisterBuiltinModules();
  Runtime rt(ConfigNode::FromString(kStallChain, "stall.yaml"), false);
  RunOptions opt;
  opt.mode = RunOptions::Mode::kLive;
  opt.record_path = std::string(MAPLOC_BINARY_DIR) + "/tests/watchdog_stall.lcm";
  opt.progress = false;
  std::atomic<bool> stop{false};
  REQUIRE(rt.Run(opt, stop) == 0);

  std::vector<int64_t> out_t;
  std::vector<Report> hop, hop2;
  LogEvent ev;
  for (LogReader r(opt.record_path); r.Next(&ev);) {
    if (ev.channel == "PING_OUT") out_t.push_back(ev.timestamp_us);
    if (ev.channel != "STATS_HOP" && ev.channel != "STATS_HOP2") continue;
    maploc::module_stats_t m;
    REQUIRE(m.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) >= 0);
    Report rep{ev.timestamp_us, CounterOf(m, "watchdog_state"), CounterOf(m, "stalled_ms"),
               CounterOf(m, "stale_inputs")};
    (ev.channel == "STATS_HOP" ? hop : hop2).push_back(rep);
  }
  // The stall: the longest silence of the relay's output (its last message before the hang was
  // published by the very step that hung).
  REQUIRE(out_t.size() > 10);
  size_t gap_at = 0;
  for (size_t i = 1; i < out_t.size(); ++i)
    if (out_t[i] - out_t[i - 1] > out_t[gap_at + 1] - out_t[gap_at]) gap_at = i - 1;
  const int64_t stall_begin = out_t[gap_at], stall_end = out_t[gap_at + 1];
  INFO("stall from " << stall_begin << " to " << stall_end << " us");
  // The stamps are delivery times: the last message before the hang may reach the recorder late
  // on a loaded machine (2996 ms seen under ASan), which shortens the gap by that delay; two
  // watchdog periods bound it, as for stalled_ms below.
  REQUIRE((stall_end - stall_begin) / 1000.0 >= kStallForMs - 2 * kPeriodMs);

  auto first_after = [](const std::vector<Report>& v, int64_t t, auto pred) -> const Report* {
    for (const auto& r : v)
      if (r.t_us >= t && pred(r)) return &r;
    return nullptr;
  };
  // Reported STALLED no sooner than stall_ms and within 1 s (the watchdog looks every period_ms).
  const Report* stalled = first_after(hop, stall_begin, [](const Report& r) { return r.state == 2; });
  REQUIRE(stalled != nullptr);
  const double report_ms = (stalled->t_us - stall_begin) / 1000.0;
  INFO("STALLED reported after " << report_ms << " ms, stalled_ms " << stalled->stalled_ms);
  CHECK(report_ms >= kStallMs - kPeriodMs);
  CHECK(report_ms <= 1000.0);
  // stalled_ms says how long the step has hung: the report's delay, to a watchdog period.
  CHECK(std::abs(stalled->stalled_ms - report_ms) <= 2 * kPeriodMs);
  // While it hangs, the watchdog keeps reporting once per stats period (the module cannot).
  int during = 0;
  for (const auto& r : hop) during += r.t_us > stall_begin && r.t_us < stall_end && r.state == 2;
  CHECK(during >= static_cast<int>((kStallForMs - 1000.0) / kStatsPeriodMs));
  // Recovery: reported ok within 1 s of the step returning.
  const Report* back = first_after(hop, stall_end - 1000 * static_cast<int64_t>(kPeriodMs),
                                   [](const Report& r) { return r.state == 0; });
  REQUIRE(back != nullptr);
  INFO("ok again " << (back->t_us - stall_end) / 1000.0 << " ms after the stall ended");
  CHECK(back->t_us - stall_end <= 1000000);

  // Downstream: hop2's input went silent (100 Hz stream: stale after max(5 x 10 ms, 200 ms)).
  const Report* stale = first_after(hop2, stall_begin, [](const Report& r) { return r.state == 1; });
  REQUIRE(stale != nullptr);
  CHECK(stale->stale_mask == 1);  // its one input, PING_OUT
  CHECK(stale->t_us - stall_begin <= 1000000);
  const Report* fresh = first_after(hop2, stall_end, [](const Report& r) { return r.state == 0; });
  REQUIRE(fresh != nullptr);
  CHECK(fresh->t_us - stall_end <= 1000000);
  // Nothing crashed and the run's own summary saw the fifo drops of the hung relay.
  CHECK(rt.summary().table.find("PING ") != std::string::npos);
  WARN("measured: STALLED reported " << report_ms << " ms after the hang, ok again "
                                      << (back->t_us - stall_end) / 1000.0 << " ms after it; downstream STALE after "
                                      << (stale->t_us - stall_begin) / 1000.0 << " ms, fresh again after "
                                      << (fresh->t_us - stall_end) / 1000.0 << " ms; " << during
                                      << " STALLED reports during the " << (stall_end - stall_begin) / 1000.0
                                      << " ms stall");
}

TEST_CASE("watchdog and export keys are strict", "[watchdog]") {
  RegisterBuiltinModules();
  CHECK_THROWS_WITH(Runtime(ConfigNode::FromString("bus: {watchdog: {stall_m: 3}}\nmodules:\n  hop: {type: relay}\n",
                                                   "t.yaml"),
                            false),
                    Catch::Contains("unknown key 'bus.watchdog.stall_m'"));
  CHECK_THROWS_WITH(Runtime(ConfigNode::FromString("bus: {watchdog: {stale_factor: 0.5}}\nmodules:\n  hop: {type: relay}\n",
                                                   "t.yaml"),
                            false),
                    Catch::Contains("bus.watchdog.stale_factor") && Catch::Contains(">= 1"));
  CHECK_THROWS_WITH(Runtime(ConfigNode::FromString(
                                "bus: {url: 'memq://', export: {url: 'memq://'}}\nmodules:\n  hop: {type: relay}\n", "t.yaml"),
                            false),
                    Catch::Contains("bus.export.url") && Catch::Contains("is the bus itself"));
  CHECK_THROWS_WITH(Runtime(ConfigNode::FromString("bus: {url: 'memq://', export: {url: 'udpm://239.255.76.67:7667?ttl=0', channels: ['(']}}\n"
                                                   "modules:\n  hop: {type: relay}\n",
                                                   "t.yaml"),
                            false),
                    Catch::Contains("bus.export.channels") && Catch::Contains("not a valid regular expression"));
  CHECK_THROWS_WITH(Runtime(ConfigNode::FromString("bus: {export: {decimate: {PARTICLES: 0}}}\nmodules:\n  hop: {type: relay}\n",
                                                   "t.yaml"),
                            false),
                    Catch::Contains("bus.export.decimate.PARTICLES") && Catch::Contains(">= 1"));
}
