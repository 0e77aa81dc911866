// `maploc top`: a terminal monitor (works over SSH, no X): per channel rate, bandwidth, message
// count, sequence gaps and data age; per module (from STATS_<MODULE>) step and end-to-end latency
// percentiles, deadline misses, drops. Live from the bus, or over a recorded log.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <thread>

#include <fmt/format.h>

#include "maploc/common/error.hpp"
#include "maploc/common/time.hpp"
#include "maploc/module_stats_t.hpp"
#include "maploc/runtime/bus.hpp"
#include "maploc/runtime/histogram.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/message_header.hpp"
#include "maploc/runtime/runtime.hpp"
#include "maploc/runtime/types.hpp"
#include "tools.hpp"

namespace maploc::tools {

namespace {

struct ChannelStat {
  int64_t count = 0, bytes = 0, first_us = 0, last_us = 0, last_utime = 0, fingerprint = 0;
  int64_t undecodable = 0;
  runtime::SeqTracker seq;
  int64_t window_count = 0, window_bytes = 0;  // since the last live refresh
  double hz = 0, kbytes_s = 0;
};

struct ModuleStat {
  module_stats_t last;
  // Over the reports that had steps: medians of p50, worst p99 and max.
  std::vector<float> step_p50, latency_p50;
  float step_p99_ms = 0, step_max_ms = 0, latency_p99_ms = 0, latency_max_ms = 0;
  int64_t reports = 0;
  int64_t Counter(const std::string& name) const {
    for (size_t i = 0; i < last.counter_names.size() && i < last.counter_values.size(); ++i)
      if (last.counter_names[i] == name) return last.counter_values[i];
    return 0;
  }
  /// The watchdog's verdict of the newest report (runtime/src/watchdog.cpp).
  std::string State() const {
    const int64_t state = Counter("watchdog_state");
    if (state == 2) return fmt::format("STALLED {}ms", Counter("stalled_ms"));
    if (state == 1) {
      const int64_t mask = Counter("stale_inputs");
      std::string names;
      for (size_t i = 0; i < last.inputs.size() && i < 62; ++i)
        if (mask & (int64_t{1} << i)) names += (names.empty() ? "" : ",") + last.inputs[i].channel;
      return "STALE " + names;
    }
    return "ok";
  }
  static float Median(std::vector<float> v) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  }
};

class Monitor {
 public:
  void Observe(const std::string& channel, const uint8_t* data, size_t size, int64_t t_us) {
    if (channel == "LCM_SELF_TEST") return;  // udpm's start-up probe, not our traffic
    ChannelStat& c = channels_[channel];
    if (c.count == 0) c.first_us = t_us;
    ++c.count;
    ++c.window_count;
    c.bytes += static_cast<int64_t>(size);
    c.window_bytes += static_cast<int64_t>(size);
    c.last_us = t_us;
    runtime::MessageHeader h;
    if (!runtime::ParseMessageHeader(data, size, &h)) {
      ++c.undecodable;
      return;
    }
    c.fingerprint = h.fingerprint;
    c.seq.Observe(h.seq);
    c.last_utime = h.utime;
    if (channel.rfind("STATS_", 0) == 0 && h.fingerprint == module_stats_t::getHash()) {
      module_stats_t m;
      if (m.decode(data, 0, static_cast<int>(size)) < 0) {
        ++c.undecodable;
        return;
      }
      ModuleStat& s = modules_[m.module];
      if (s.reports == 0 || m.steps > s.last.steps) {  // a report with steps in its period
        s.step_p50.push_back(m.step_p50_ms);
        s.step_p99_ms = std::max(s.step_p99_ms, m.step_p99_ms);
        s.step_max_ms = std::max(s.step_max_ms, m.step_max_ms);
        if (m.latency_max_ms > 0) {
          s.latency_p50.push_back(m.latency_p50_ms);
          s.latency_p99_ms = std::max(s.latency_p99_ms, m.latency_p99_ms);
          s.latency_max_ms = std::max(s.latency_max_ms, m.latency_max_ms);
        }
      }
      ++s.reports;
      s.last = std::move(m);
    }
  }

  /// Live: rates over the window since the previous call.
  void Refresh(double window_s) {
    for (auto& [name, c] : channels_) {
      c.hz = c.window_count / window_s;
      c.kbytes_s = c.window_bytes / window_s / 1000.0;
      c.window_count = c.window_bytes = 0;
    }
  }
  /// Log: rates over the whole recording (first to last message of each channel).
  void RatesOverLog() {
    for (auto& [name, c] : channels_) {
      const double span_s = (c.last_us - c.first_us) * 1e-6;
      c.hz = c.count > 1 && span_s > 0 ? (c.count - 1) / span_s : 0;
      c.kbytes_s = span_s > 0 ? c.bytes / span_s / 1000.0 : 0;
    }
  }

  /// `now_us` < 0: ages are receive time - utime of the newest message (log mode).
  std::string Table(int64_t now_us, const std::string& title) const {
    std::string t = title + "\n";
    t += fmt::format("{:<18} {:<24} {:>7} {:>8} {:>10} {:>6} {:>9}\n", "channel", "type", "msgs", "Hz", "kB/s",
                     "gaps", "age ms");
    for (const auto& [name, c] : channels_) {
      std::string type = runtime::TypeNameOfFingerprint(c.fingerprint);
      if (type.empty()) type = "?";
      else type = type.substr(7);  // drop "maploc."
      const double age_ms = c.last_utime > 0 ? ((now_us >= 0 ? now_us : c.last_us) - c.last_utime) * 1e-3 : -1;
      t += fmt::format("{:<18} {:<24} {:>7} {:>8.2f} {:>10.1f} {:>6} {:>9.1f}\n", name, type, c.count, c.hz,
                       c.kbytes_s, c.seq.gaps, age_ms);
    }
    if (!modules_.empty()) {
      t += fmt::format("\n{:<12} {:>7} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>7} {:>6} {:>6} {:>6}  {}\n", "module",
                       "steps", "step p50", "step p99", "step max", "e2e p50", "e2e p99", "e2e max", "misses",
                       "drops", "gaps", "undec", "state");
      for (const auto& [name, s] : modules_) {
        int64_t drops = 0, gaps = 0, undec = 0;
        for (const auto& in : s.last.inputs) drops += in.dropped, gaps += in.seq_gaps, undec += in.decode_errors;
        drops += s.Counter("dropped");  // the bus export's queue (STATS_BUS_EXPORT)
        t += fmt::format("{:<12} {:>7} {:>8.3f} {:>8.3f} {:>8.3f} {:>8.3f} {:>8.3f} {:>8.3f} {:>7} {:>6} {:>6} {:>6}  {}\n",
                         name, s.last.steps, ModuleStat::Median(s.step_p50), s.step_p99_ms, s.step_max_ms,
                         ModuleStat::Median(s.latency_p50), s.latency_p99_ms, s.latency_max_ms, s.last.deadline_misses,
                         drops, gaps, undec, s.State());
      }
      t += "(ms over the 1 s STATS reports: p50 = median of the reports' p50, p99 and max = the worst report;\n"
           " state = the watchdog's verdict in the newest report: ok, STALLED <ms in the stuck step>, STALE <inputs>)\n";
    }
    return t;
  }

 private:
  std::map<std::string, ChannelStat> channels_;
  std::map<std::string, ModuleStat> modules_;
};

struct Args {
  std::string url, log;
  bool once = false;
  double window_s = 2.0;
};

int RunTop(const Args& a) {
  Monitor mon;
  if (!a.log.empty()) {
    runtime::LogReader r(a.log);
    runtime::LogEvent ev;
    while (r.Next(&ev)) mon.Observe(ev.channel, ev.data.data(), ev.data.size(), ev.timestamp_us);
    mon.RatesOverLog();
    std::printf("%s", mon.Table(-1, fmt::format("maploc top: log {} ({} events)", a.log, r.events())).c_str());
    if (!r.first_problem().empty()) throw Error(r.first_problem());
    return 0;
  }
  const std::string url = a.url.empty() ? std::string(runtime::kDefaultLiveUrl) : a.url;
  runtime::Bus bus(url);
  bus.Subscribe(".*", [&mon](const std::string& ch, const uint8_t* d, size_t n, int64_t t) { mon.Observe(ch, d, n, t); });
  std::atomic<bool>& stop = runtime::InstallStopSignals();
  const bool tty = isatty(STDOUT_FILENO) != 0;
  int64_t window_start = SteadyNowNs();
  while (!stop.load()) {
    bus.Handle(20);
    const double window_s = (SteadyNowNs() - window_start) * 1e-9;
    if (window_s < (a.once ? a.window_s : 1.0)) continue;
    mon.Refresh(window_s);
    window_start = SteadyNowNs();
    const std::string table = mon.Table(WallNowUs(), fmt::format("maploc top: {} (window {:.1f} s)", url, window_s));
    if (tty && !a.once) std::printf("\033[H\033[2J");
    std::printf("%s", table.c_str());
    std::fflush(stdout);
    if (a.once) break;
  }
  return 0;
}
}  // namespace

void RegisterTop(cli::Cli& cli) {
  auto a = std::make_shared<Args>();
  CLI::App* c = cli.root->add_subcommand(
      "top",
      "Terminal monitor: per channel Hz, bandwidth, messages, sequence gaps, data age; per module step and "
      "end-to-end latency p50/p99/max, deadline misses, drops (from STATS_*). Live (refreshes every second) "
      "or over a log.\n"
      "Example: maploc top --log out/demo_run.lcm --once      (or: maploc top --url udpm://239.255.76.67:7667?ttl=0)");
  auto* url = c->add_option("--url", a->url, "LCM URL to listen on (default: the live bus)");
  c->add_option("--log", a->log, "LCM log to summarise instead of listening")->excludes(url);
  c->add_flag("--once", a->once, "print one table and exit (live: after --window seconds)");
  c->add_option("--window", a->window_s, "live --once: seconds to listen before printing")->check(cli::Positive());
  c->callback([a, &cli] { cli.exit_code = RunTop(*a); });
}

}  // namespace maploc::tools
