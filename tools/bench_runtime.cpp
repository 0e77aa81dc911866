// `maploc bench runtime`: per-hop latency of a 3-module pass-through chain (ping -> relay x 3)
// at 100 Hz, on memq:// and on udpm://. Each hop stamps the steady clock into bench_ping_t, so a
// hop's latency is publish-to-publish: bus delivery, mailbox, wake-up, decode, encode.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include <fmt/format.h>

#include "maploc/bench_ping_t.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/result.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/runtime.hpp"
#include "tools.hpp"

namespace maploc::tools {

namespace {
struct Args {
  int count = 500;
  int repeats = 3;
  double rate_hz = 100;
  std::string udpm_url = "udpm://239.255.76.67:7667?ttl=0";
  bool skip_udpm = false;
  std::string export_url;  // also measure memq:// with every channel exported here (bus.export)
};

struct HopResult {
  bool ok = false;
  std::string error;
  std::vector<double> hop_ms;  // every hop of every message
  int64_t sent = 0, received = 0;
};

HopResult Measure(const Args& a, const std::string& url, const std::string& export_url) {
  HopResult r;
  const std::string rec = (std::filesystem::temp_directory_path() /
                           fmt::format("maploc_bench_runtime_{}.lcm", ::getpid())).string();
  const std::string cfg = fmt::format(
      "bus: {{url: '{}'{}}}\nmodules:\n"
      "  ping: {{count: {}, rate_hz: {}, channel: BENCH_PING}}\n"
      "  hop1: {{type: relay, input: BENCH_PING, output: BENCH_HOP1, fifo: 16}}\n"
      "  hop2: {{type: relay, input: BENCH_HOP1, output: BENCH_HOP2, fifo: 16}}\n"
      "  hop3: {{type: relay, input: BENCH_HOP2, output: BENCH_HOP3, fifo: 16}}\n",
      url, export_url.empty() ? "" : ", export: {url: '" + export_url + "', channels: ['.*']}", a.count, a.rate_hz);
  try {
    runtime::Runtime rt(runtime::ConfigNode::FromString(cfg, "bench runtime"), false);
    runtime::RunOptions opt;
    opt.record_path = rec;
    opt.progress = false;
    std::atomic<bool> stop{false};
    rt.Run(opt, stop);
  } catch (const std::exception& e) {
    r.error = e.what();
    return r;
  }
  runtime::LogReader log(rec);
  runtime::LogEvent ev;
  bench_ping_t m;
  while (log.Next(&ev)) {
    if (ev.channel == "BENCH_PING") ++r.sent;
    if (ev.channel != "BENCH_HOP3" || m.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) < 0) continue;
    ++r.received;
    for (int h = 1; h <= 3; ++h) r.hop_ms.push_back((m.hop_utime[h] - m.hop_utime[h - 1]) * 1e-3);
  }
  std::filesystem::remove(rec);
  r.ok = !r.hop_ms.empty();
  if (!r.ok) r.error = "no message made it through the chain";
  return r;
}

int RunBench(const Args& a) {
  std::printf("bench runtime: ping -> relay -> relay -> relay, %d messages at %.0f Hz, per-hop latency [ms]\n",
              a.count, a.rate_hz);
  std::printf("(pin with `taskset -c 1 maploc bench runtime`; shared 2-core host: expect noisy tails)\n");
  std::printf("%-34s %8s %8s %8s %8s %8s %9s\n", "bus", "hops", "p50", "p90", "p99", "max", "delivered");
  JsonObject res;
  res.Add("count", a.count).Add("rate_hz", a.rate_hz);
  // Each bus is measured `repeats` times; the reported p50/p99 are the medians over repeats (a
  // shared host preempts single runs), max is the largest seen, and the spread of the p99s is
  // printed so the noise is visible.
  double memq_p99 = std::nan("");
  // memq://, then (--export) memq:// with every channel exported, then udpm://.
  std::vector<std::pair<std::string, std::string>> runs = {{"memq", "memq://"}};
  if (!a.export_url.empty()) runs.push_back({"memq_export", "memq://"});
  runs.push_back({"udpm", a.udpm_url});
  for (const auto& [key, url] : runs) {
    const std::string exp = key == "memq_export" ? a.export_url : "";
    const std::string label = exp.empty() ? url : url + " + export";
    if (key == "udpm" && a.skip_udpm) {
      res.Add("udpm_p99_ms", std::nan(""));
      continue;
    }
    std::vector<double> p50s, p99s, maxes;
    int64_t received = 0, sent = 0;
    std::string error;
    for (int rep = 0; rep < a.repeats; ++rep) {
      const HopResult r = Measure(a, url, exp);
      if (!r.ok) {
        error = r.error;
        break;
      }
      p50s.push_back(Percentile(r.hop_ms, 50));
      p99s.push_back(Percentile(r.hop_ms, 99));
      maxes.push_back(Percentile(r.hop_ms, 100));
      received += r.received;
      sent += r.sent;
      std::printf("%-34s %8zu %8.3f %8.3f %8.3f %8.3f %5lld/%lld  (repeat %d)\n", label.c_str(), r.hop_ms.size(),
                  p50s.back(), Percentile(r.hop_ms, 90), p99s.back(), maxes.back(),
                  static_cast<long long>(r.received), static_cast<long long>(r.sent), rep + 1);
    }
    if (!error.empty()) {
      std::printf("%-34s unavailable: %s\n", label.c_str(), error.c_str());
      res.Add(key + "_p50_ms", std::nan("")).Add(key + "_p99_ms", std::nan("")).Add(key + "_max_ms", std::nan(""));
      res.Add(key + "_error", error);
      continue;
    }
    const double p99 = Percentile(p99s, 50);
    if (key == "memq") memq_p99 = p99;
    std::printf("%-34s median p50 %.3f, median p99 %.3f (p99 over repeats %.3f..%.3f), max %.3f\n", label.c_str(),
                Percentile(p50s, 50), p99, Percentile(p99s, 0), Percentile(p99s, 100), Percentile(maxes, 100));
    res.Add(key + "_p50_ms", Percentile(p50s, 50)).Add(key + "_p99_ms", p99).Add(key + "_max_ms", Percentile(maxes, 100));
    res.Add(key + "_p99_min_ms", Percentile(p99s, 0)).Add(key + "_p99_max_ms", Percentile(p99s, 100));
    res.Add(key + "_delivered", static_cast<long long>(received)).Add(key + "_sent", static_cast<long long>(sent));
  }
  res.Add("repeats", a.repeats);
  // The runtime's budget: p99 per hop <= 0.2 ms on memq://.
  res.AddBool("memq_p99_target_met", memq_p99 <= 0.2);
  PrintResult(res);
  return 0;
}
}  // namespace

void RegisterBenchRuntime(cli::Cli& cli) {
  auto a = std::make_shared<Args>();
  CLI::App* c = cli.bench->add_subcommand(
      "runtime",
      "Per-hop latency of a 3-module pass-through chain at 100 Hz on memq:// and udpm:// (p50/p99/max).\n"
      "Example: taskset -c 1 maploc bench runtime --count 1000 --repeats 5");
  c->add_option("--count", a->count, "messages per bus and repeat")->check(cli::Positive());
  c->add_option("--repeats", a->repeats, "runs per bus (medians are reported)")->check(cli::Positive());
  c->add_option("--rate", a->rate_hz, "source rate [Hz]")->check(cli::Positive());
  c->add_option("--udpm-url", a->udpm_url, "multicast URL for the udpm:// run");
  c->add_flag("--skip-udpm", a->skip_udpm, "only memq:// (no multicast route on this host)");
  c->add_option("--export", a->export_url,
                "also measure memq:// with every channel re-published on this URL by bus.export "
                "(e.g. udpm://239.255.76.67:7667?ttl=0): what the export costs the modules");
  c->callback([a, &cli] { cli.exit_code = RunBench(*a); });
}

}  // namespace maploc::tools
