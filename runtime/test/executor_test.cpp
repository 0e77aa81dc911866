#include <catch2/catch.hpp>

#include <fstream>
#include <map>
#include <regex>

#include "maploc/bench_ping_t.hpp"
#include "maploc/common/error.hpp"
#include "maploc/runtime/builtin_modules.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/registry.hpp"
#include "maploc/runtime/runtime.hpp"
#include "maploc/common/build_paths.hpp"

using namespace maploc::runtime;

namespace {
std::string TmpPath(const std::string& name) { return std::string(MAPLOC_BINARY_DIR) + "/tests/" + name; }

std::vector<uint8_t> ReadAll(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

const char* kChain =
    "bus: {url: 'memq://'}\n"
    "modules:\n"
    "  ping: {count: 30, rate_hz: 100}\n"
    "  hop1: {type: relay, input: PING, output: HOP1, fifo: 4}\n"
    "  hop2: {type: relay, input: HOP1, output: HOP2, fifo: 4}\n";

struct Counts {
  std::map<std::string, int> per_channel;
  std::vector<int32_t> hop2_seqs;
};
Counts CountLog(const std::string& path) {
  Counts c;
  LogReader r(path);
  LogEvent ev;
  while (r.Next(&ev)) {
    ++c.per_channel[ev.channel];
    if (ev.channel == "HOP2") {
      maploc::bench_ping_t m;
      REQUIRE(m.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) > 0);
      CHECK(m.hop == 2);
      c.hop2_seqs.push_back(m.seq);
    }
  }
  return c;
}
}  // namespace

TEST_CASE("lockstep chain output is bit-identical across runs", "[executor]") {
  RegisterBuiltinModules();
  std::atomic<bool> stop{false};
  std::vector<uint8_t> bytes[2];
  for (int run = 0; run < 2; ++run) {
    Runtime rt(ConfigNode::FromString(kChain, "chain.yaml"), false);
    RunOptions opt;
    opt.mode = RunOptions::Mode::kLockstep;
    opt.record_path = TmpPath("lockstep_" + std::to_string(run) + ".lcm");
    opt.progress = false;
    REQUIRE(rt.Run(opt, stop) == 0);
    bytes[run] = ReadAll(opt.record_path);
  }
  REQUIRE(!bytes[0].empty());
  CHECK(bytes[0] == bytes[1]);
  const Counts c = CountLog(TmpPath("lockstep_0.lcm"));
  CHECK(c.per_channel.at("PING") == 30);
  CHECK(c.per_channel.at("HOP1") == 30);
  CHECK(c.per_channel.at("HOP2") == 30);
  CHECK(c.per_channel.at("CONFIG") == 1);
  CHECK(c.per_channel.count("STATS_PING") == 0);  // wall-clock stats are not part of lockstep output
  for (size_t i = 0; i < c.hop2_seqs.size(); ++i) CHECK(c.hop2_seqs[i] == static_cast<int32_t>(i));
}

TEST_CASE("lockstep replay of a recorded log reproduces the downstream messages", "[executor]") {
  RegisterBuiltinModules();
  std::atomic<bool> stop{false};
  // Record ping -> hop1 -> hop2, then replay it with the ping source replaced by the log: hop1
  // and hop2 must republish exactly what was recorded (the PING input is the same).
  {
    Runtime rt(ConfigNode::FromString(kChain, "chain.yaml"), false);
    RunOptions opt;
    opt.mode = RunOptions::Mode::kLockstep;
    opt.record_path = TmpPath("src.lcm");
    opt.progress = false;
    REQUIRE(rt.Run(opt, stop) == 0);
  }
  const std::string replay_cfg =
      "bus: {url: 'memq://'}\nmodules:\n  ping: {count: 30}\n"
      "  hop1: {type: relay, input: PING, output: HOP1_R, fifo: 4}\n";
  Runtime rt(ConfigNode::FromString(replay_cfg, "replay.yaml"), true);
  REQUIRE(rt.ModuleNames() == std::vector<std::string>{"hop1"});  // the source is replaced by the log
  RunOptions opt;
  opt.mode = RunOptions::Mode::kLockstep;
  opt.replay_log = TmpPath("src.lcm");
  opt.record_path = TmpPath("replayed.lcm");
  opt.progress = false;
  REQUIRE(rt.Run(opt, stop) == 0);
  std::vector<std::vector<uint8_t>> orig, again;
  LogEvent ev;
  for (LogReader r(TmpPath("src.lcm")); r.Next(&ev);)
    if (ev.channel == "HOP1") orig.push_back(ev.data);
  for (LogReader r(TmpPath("replayed.lcm")); r.Next(&ev);)
    if (ev.channel == "HOP1_R") again.push_back(ev.data);
  REQUIRE(orig.size() == 30);
  CHECK(orig == again);  // lockstep hop stamps use log time, so the bytes match
}

TEST_CASE("a module whose outputs the replayed log holds gives way to the log", "[executor]") {
  RegisterBuiltinModules();
  std::atomic<bool> stop{false};
  {
    Runtime rt(ConfigNode::FromString(kChain, "chain.yaml"), false);
    RunOptions opt;
    opt.mode = RunOptions::Mode::kLockstep;
    opt.record_path = TmpPath("provided_src.lcm");
    opt.progress = false;
    REQUIRE(rt.Run(opt, stop) == 0);
  }
  // hop1 publishes only HOP1, which the log holds: it is configured, not run; hop2 takes the
  // log's HOP1. A disabled module is not even configured (its bad key would otherwise stop it).
  const std::string cfg =
      "bus: {url: 'memq://'}\nmodules:\n  ping: {count: 30}\n"
      "  hop1: {type: relay, input: PING, output: HOP1, fifo: 4}\n"
      "  hop2: {type: relay, input: HOP1, output: HOP2_R, fifo: 4}\n"
      "  off: {type: relay, enabled: false, fifo: -3}\n";
  Runtime rt(ConfigNode::FromString(cfg, "provided.yaml"), true, {"CONFIG", "PING", "HOP1", "HOP2"});
  CHECK(rt.ModuleNames() == std::vector<std::string>{"hop2"});
  CHECK(rt.SkippedByLog() == std::vector<std::string>{"hop1"});
  RunOptions opt;
  opt.mode = RunOptions::Mode::kLockstep;
  opt.replay_log = TmpPath("provided_src.lcm");
  opt.record_path = TmpPath("provided_out.lcm");
  opt.progress = false;
  REQUIRE(rt.Run(opt, stop) == 0);
  const Counts c = CountLog(TmpPath("provided_out.lcm"));
  CHECK(c.per_channel.at("HOP1") == 30);  // the log's, once: hop1 did not republish
  CHECK(c.per_channel.at("HOP2_R") == 30);
}

TEST_CASE("threaded run on memq delivers every message with zero gaps", "[executor]") {
  RegisterBuiltinModules();
  std::atomic<bool> stop{false};
  // fifo(32) holds all 30 messages, so the count cannot depend on how the threads are scheduled.
  const std::string chain = std::regex_replace(std::string(kChain), std::regex("fifo: 4"), "fifo: 32");
  Runtime rt(ConfigNode::FromString(chain, "chain.yaml"), false);
  RunOptions opt;
  opt.mode = RunOptions::Mode::kLive;
  opt.record_path = TmpPath("threaded.lcm");
  opt.progress = false;
  REQUIRE(rt.Run(opt, stop) == 0);
  const Counts c = CountLog(opt.record_path);
  CHECK(c.per_channel.at("PING") == 30);
  CHECK(c.per_channel.at("HOP2") == 30);  // nothing dropped, nothing left in a mailbox at shutdown
  CHECK(c.per_channel.at("STATS_HOP1") >= 1);  // final stats at least
  CHECK(rt.summary().table.find("seq gaps 0") != std::string::npos);
}

TEST_CASE("unknown module type names the closest registered type", "[executor]") {
  RegisterBuiltinModules();
  CHECK_THROWS_WITH(Runtime(ConfigNode::FromString("modules:\n  x: {type: rely}\n", "t.yaml"), false),
                    Catch::Contains("unknown module type 'rely'") && Catch::Contains("did you mean 'relay'"));
}

TEST_CASE("unknown module key is rejected at start-up", "[executor]") {
  RegisterBuiltinModules();
  CHECK_THROWS_WITH(Runtime(ConfigNode::FromString("modules:\n  hop: {type: relay, inptu: A}\n", "t.yaml"), false),
                    Catch::Contains("unknown key 'modules.hop.inptu'") &&
                        Catch::Contains("did you mean 'modules.hop.input'"));
}

TEST_CASE("a channel carrying another type is counted and reported", "[executor]") {
  RegisterBuiltinModules();
  // A log whose PING channel carries a config_t: the relay must never see it.
  const std::string log = TmpPath("wrongtype.lcm");
  {
    LogWriter w(log);
    for (int i = 0; i < 5; ++i) {
      std::vector<uint8_t> junk(40, static_cast<uint8_t>(i));  // fingerprint 0x0000.. / 0x0101..
      w.Write(1000 + i * 1000, "PING", junk.data(), junk.size());
    }
  }
  Runtime rt(ConfigNode::FromString("bus: {url: 'memq://'}\nmodules:\n  hop: {type: relay}\n", "t.yaml"), true);
  RunOptions opt;
  opt.mode = RunOptions::Mode::kLockstep;
  opt.replay_log = log;
  opt.progress = false;
  std::atomic<bool> stop{false};
  CHECK(rt.Run(opt, stop) == 1);
  CHECK(rt.summary().wrong_type == 5);
  CHECK_THAT(rt.summary().problem, Catch::Contains("channel PING") && Catch::Contains("unknown type") &&
                                       Catch::Contains("maploc.bench_ping_t was expected"));
}
