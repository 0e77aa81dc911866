// `maploc bench load`: the rig replayed in real time through the whole chain in one `maploc run`
// runtime (runtime::Runtime, live executors, wall clock, memq://): 6 x 1024x768 panoramas at 2 Hz
// and a 1280x1024 stereo pair at 10 Hz (x --rate), VO, place recognition, mcl on the OSM map and
// the graph. A probe module (this file) collects every STATS_<MODULE> report and the latency of
// every POSE_MCL (bus receive time - utime, utime = capture time of the newest VO frame); a thread
// samples the process's RSS and the machine's load average.
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numeric>
#include <thread>

#include <fmt/format.h>

#include "bench_load.hpp"
#include "maploc/common/build_paths.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/result.hpp"
#include "maploc/common/time.hpp"
#include "maploc/module_stats_t.hpp"
#include "maploc/place_match_t.hpp"
#include "maploc/pose_mcl_t.hpp"
#include "maploc/vo_delta_t.hpp"
#include "maploc/runtime/lcm_log.hpp"
#include "maploc/runtime/registry.hpp"
#include "maploc/runtime/runtime.hpp"
#include "tools.hpp"

namespace maploc::tools {

namespace {
namespace fs = std::filesystem;
using namespace maploc::runtime;

const std::vector<std::string> kModules = {"camera", "pano", "vo", "placerec", "mcl", "graph"};

struct Args {
  int rate = 1;
  double seconds = 60, warmup_s = 10;
  std::string kitti = "data/kitti_06", osm = "data/kitti_06/kitti_06.osm", work, stats_log;
  std::vector<std::string> params;
  bool keep = false;
};

/// One STATS_<MODULE> report, the fields the table needs (no strings: recorded without allocating).
struct StatsSample {
  int64_t t_us = 0, steps = 0, misses = 0, dropped = 0, received = 0;
  float step_p50 = 0, step_p99 = 0, step_max = 0, lateness_p99 = 0, latency_p99 = 0, latency_max = 0;
};

/// One POSE_MCL: capture -> bus, split at the VO_DELTA it used (-1 when that one was not seen).
struct LatencySample {
  int64_t t_us = 0;
  double ms = 0;        // capture -> POSE_MCL
  double vo_ms = -1;    // capture -> VO_DELTA on the bus
  double wait_ms = -1;  // VO_DELTA on the bus -> the filter's step starts (mailbox, the period's wait)
  double step_ms = 0;   // the filter's step (pose_mcl_t.step_ms)
};

/// What the probe records; written by the probe's thread while the runtime runs, read after.
struct Recording {
  std::vector<std::vector<StatsSample>> stats;  // [module in kModules]
  std::vector<module_stats_t> last;             // the last full report of each module (counters)
  std::vector<LatencySample> latency;           // every POSE_MCL
  int64_t latency_overflow = 0, place_matches = 0, place_confident = 0;
  std::unique_ptr<LogWriter> stats_log;         // STATS_* and POSE_MCL for `maploc top --log`
};
Recording* g_recording = nullptr;  // the probe's sink; set by RunLoad around the run

class ProbeModule : public Module {
 public:
  void Configure(const ConfigNode&) override {}
  void Connect(Ports& ports) override {
    for (const auto& m : kModules) {
      std::string ch = "STATS_" + m;
      std::transform(ch.begin(), ch.end(), ch.begin(), ::toupper);
      stats_.push_back(ports.AddInput<module_stats_t>(ch, InputPolicy::Fifo(16)));
      channels_.push_back(ch);
    }
    pose_ = ports.AddInput<pose_mcl_t>("POSE_MCL", InputPolicy::Fifo(256));
    vo_ = ports.AddInput<vo_delta_t>("VO_DELTA", InputPolicy::Fifo(256));
    place_ = ports.AddInput<place_match_t>("PLACE_MATCH", InputPolicy::Fifo(64));
    buf_.reserve(1 << 16);
  }
  StepStatus Step(const StepContext& ctx) noexcept override {
    Recording& r = *g_recording;
    for (size_t m = 0; m < stats_.size(); ++m)
      while (stats_[m]->Take()) {
        const module_stats_t& s = stats_[m]->msg();
        StatsSample x;
        x.t_us = ctx.now_us;
        x.steps = s.steps;
        x.misses = s.deadline_misses;
        for (const auto& in : s.inputs) {
          x.dropped += in.dropped;
          x.received += in.received;
        }
        x.step_p50 = s.step_p50_ms, x.step_p99 = s.step_p99_ms, x.step_max = s.step_max_ms;
        x.lateness_p99 = s.lateness_p99_ms, x.latency_p99 = s.latency_p99_ms, x.latency_max = s.latency_max_ms;
        if (r.stats[m].size() < r.stats[m].capacity()) r.stats[m].push_back(x);
        r.last[m] = s;
        Log(channels_[m], s);
      }
    while (vo_->Take()) vo_seen_[static_cast<size_t>(vo_->msg().seq) % vo_seen_.size()] = {vo_->msg().utime, vo_->recv_utime()};
    while (pose_->Take()) {
      const pose_mcl_t& p = pose_->msg();
      LatencySample x{pose_->recv_utime(), (pose_->recv_utime() - p.utime) * 1e-3, -1, -1, p.step_ms};
      for (const auto& v : vo_seen_)
        if (v[0] == p.utime) {
          x.vo_ms = (v[1] - p.utime) * 1e-3;
          x.wait_ms = (pose_->recv_utime() - v[1]) * 1e-3 - p.step_ms;
        }
      if (r.latency.size() < r.latency.capacity())
        r.latency.push_back(x);
      else
        ++r.latency_overflow;
      Log("POSE_MCL", p);
    }
    while (place_->Take()) {
      ++r.place_matches;
      if (place_->msg().node_id >= 0) ++r.place_confident;
    }
    return StepStatus::kOk;
  }

 private:
  template <class T>
  void Log(const std::string& channel, const T& m) {
    if (!g_recording->stats_log) return;
    buf_.resize(static_cast<size_t>(m.getEncodedSize()));
    m.encode(buf_.data(), 0, static_cast<int>(buf_.size()));
    g_recording->stats_log->Write(WallNowUs(), channel, buf_.data(), buf_.size());
  }
  std::vector<Input<module_stats_t>*> stats_;
  std::vector<std::string> channels_;
  Input<pose_mcl_t>* pose_ = nullptr;
  Input<vo_delta_t>* vo_ = nullptr;
  std::array<std::array<int64_t, 2>, 64> vo_seen_{};  // (utime, bus receive time) of recent VO_DELTAs
  Input<place_match_t>* place_ = nullptr;
  std::vector<uint8_t> buf_;
};

double RssMb() {
  std::ifstream f("/proc/self/statm");
  long long pages_total = 0, pages_rss = 0;
  f >> pages_total >> pages_rss;
  return static_cast<double>(pages_rss) * static_cast<double>(::sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

double LoadAverage1() {
  std::ifstream f("/proc/loadavg");
  double l = 0;
  f >> l;
  return l;
}

struct Sampled {
  std::vector<double> t_s, rss_mb, load;
};

/// RSS and load average every 0.5 s until `done`.
void Sample(const std::atomic<bool>& done, int64_t t0_us, Sampled* s) {
  while (!done.load()) {
    s->t_s.push_back((WallNowUs() - t0_us) * 1e-6);
    s->rss_mb.push_back(RssMb());
    s->load.push_back(LoadAverage1());
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
}

std::string ProjectPath(const std::string& p) {
  return fs::path(p).is_absolute() || fs::exists(p) ? p : (fs::path(MAPLOC_SOURCE_DIR) / p).string();
}

std::string MakeConfig(const Args& a, const load::PreparedData& d) {
  return fmt::format(
      "bus: {{url: 'memq://', stats_period_s: 1.0}}\n"
      "modules:\n"
      "  camera: {{log: '{}', loop: true, rate_hz: {}, stamp: clock, ground_truth_channel: ''}}\n"
      "  pano: {{type: pano_camera, log: '{}', loop: true, rate_hz: {}, stamp: clock, ground_truth_channel: '',"
      " gnss_channel: ''}}\n"
      "  vo: {{calib: '{}'}}\n"
      "  placerec: {{input_type: pano, database: '{}'}}\n"
      "  mcl: {{osm: '{}', filter: road, phase_ms: 50}}\n"
      "  graph: {{optimize_hz: 2}}\n"
      "  load_probe: {{type: bench_load_probe}}\n",
      d.stereo_log, 10 * a.rate, d.pano_log, 2 * a.rate, d.calib, d.database, ProjectPath(a.osm));
}

float Median(std::vector<float> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct ModuleRow {
  int64_t steps = 0, misses = 0, dropped = 0, received = 0;
  float step_p50 = 0, step_p99_median = 0, step_p99_worst = 0, step_max = 0, lateness_p99_worst = 0;
  float latency_p99_median = 0, latency_p99_worst = 0;
};

/// Over the reports after the warm-up (counts: since start, the last report's).
ModuleRow Summarise(const std::vector<StatsSample>& v, int64_t measure_from_us) {
  ModuleRow r;
  std::vector<float> p50, p99, lat99;
  for (const auto& s : v) {
    r.steps = s.steps, r.misses = s.misses, r.dropped = s.dropped, r.received = s.received;
    if (s.t_us < measure_from_us) continue;
    p50.push_back(s.step_p50);
    p99.push_back(s.step_p99);
    if (s.latency_p99 > 0) lat99.push_back(s.latency_p99);
    r.step_p99_worst = std::max(r.step_p99_worst, s.step_p99);
    r.step_max = std::max(r.step_max, s.step_max);
    r.lateness_p99_worst = std::max(r.lateness_p99_worst, s.lateness_p99);
    r.latency_p99_worst = std::max(r.latency_p99_worst, s.latency_p99);
  }
  r.step_p50 = Median(p50);
  r.step_p99_median = Median(p99);
  r.latency_p99_median = Median(lat99);
  return r;
}

int64_t Counter(const module_stats_t& s, const std::string& name) {
  for (int i = 0; i < s.num_counters; ++i)
    if (s.counter_names[i] == name) return s.counter_values[i];
  return -1;
}

void PrintTable(const Recording& rec, int64_t measure_from_us, JsonObject* res, int64_t* misses, int64_t* drops) {
  std::printf("\n%-9s %7s %8s %8s %9s %8s %9s %8s %9s %7s %6s %9s\n", "module", "steps", "step p50", "p99 med",
              "p99 worst", "max", "late p99", "e2e p99", "e2e worst", "misses", "drops", "received");
  for (size_t m = 0; m < kModules.size(); ++m) {
    const ModuleRow r = Summarise(rec.stats[m], measure_from_us);
    std::printf("%-9s %7lld %8.2f %8.2f %9.2f %8.2f %9.2f %8.2f %9.2f %7lld %6lld %9lld\n", kModules[m].c_str(),
                static_cast<long long>(r.steps), r.step_p50, r.step_p99_median, r.step_p99_worst, r.step_max,
                r.lateness_p99_worst, r.latency_p99_median, r.latency_p99_worst, static_cast<long long>(r.misses),
                static_cast<long long>(r.dropped), static_cast<long long>(r.received));
    *misses += r.misses;
    *drops += r.dropped;
    const std::string& k = kModules[m];
    res->Add("step_p99_ms_" + k, static_cast<double>(r.step_p99_worst));
    res->Add("step_p99_median_ms_" + k, static_cast<double>(r.step_p99_median));
    res->Add("steps_" + k, static_cast<long long>(r.steps));
    res->Add("deadline_misses_" + k, static_cast<long long>(r.misses));
    res->Add("drops_" + k, static_cast<long long>(r.dropped));
    if (k == "vo") res->Add("vo_stats_e2e_p99_median_ms", static_cast<double>(r.latency_p99_median));
    if (k == "mcl") {
      res->Add("mcl_stats_e2e_p99_worst_ms", static_cast<double>(r.latency_p99_worst));
      res->Add("mcl_stats_e2e_p99_median_ms", static_cast<double>(r.latency_p99_median));
    }
  }
  std::printf("(step and e2e [ms] over the 1 s STATS reports after the warm-up: p50 = median of the reports' p50,\n"
              " p99 med / worst = median / largest report p99, late = wake-up lateness (largest report p99), e2e =\n"
              " publish time - capture time of the source sample (median / largest report p99); misses, drops,\n"
              " received: totals since start, all inputs of the module)\n");
  const module_stats_t& vo = rec.last[2];
  const module_stats_t& mcl = rec.last[4];
  std::printf("vo lost %lld, degraded %lld; mcl reinits %lld, measurement updates %lld; PLACE_MATCH %lld (%lld confident)\n",
              static_cast<long long>(Counter(vo, "lost")), static_cast<long long>(Counter(vo, "degraded")),
              static_cast<long long>(Counter(mcl, "reinits")), static_cast<long long>(Counter(mcl, "measurement_updates")),
              static_cast<long long>(rec.place_matches), static_cast<long long>(rec.place_confident));
  res->Add("vo_lost", static_cast<long long>(Counter(vo, "lost")));
  res->Add("mcl_reinits", static_cast<long long>(Counter(mcl, "reinits")));
  res->Add("place_matches", static_cast<long long>(rec.place_matches));
  res->Add("place_confident", static_cast<long long>(rec.place_confident));
}

/// RSS at the end of the warm-up (every buffer sized by then) and at the end.
void AddRss(const Sampled& s, double warmup_s, JsonObject* res, bool* within) {
  double start = 0, end = 0, peak = 0, first = s.rss_mb.empty() ? 0 : s.rss_mb.front();
  for (size_t i = 0; i < s.t_s.size(); ++i) {
    if (s.t_s[i] <= warmup_s) start = s.rss_mb[i];
    end = s.rss_mb[i];
    peak = std::max(peak, s.rss_mb[i]);
  }
  *within = std::abs(end - start) <= 0.10 * start + 20.0;
  std::printf("RSS: %.1f MB at the run's start, %.1f MB after the warm-up (start), %.1f MB at the end, peak %.1f MB "
              "(bound: end within 10 %% + 20 MB of start: %s)\n",
              first, start, end, peak, *within ? "yes" : "NO");
  res->Add("rss_run_start_mb", first).Add("rss_start_mb", start).Add("rss_end_mb", end).Add("rss_max_mb", peak);
  res->AddBool("rss_within_bound", *within);
  std::vector<double> load = s.load;
  const double mean = load.empty() ? 0 : std::accumulate(load.begin(), load.end(), 0.0) / load.size();
  std::printf("load average (1 min) during the run: start %.2f, end %.2f, mean %.2f, max %.2f (2 cores, shared)\n",
              load.empty() ? 0 : load.front(), load.empty() ? 0 : load.back(), mean,
              load.empty() ? 0 : *std::max_element(load.begin(), load.end()));
  res->Add("loadavg_start", load.empty() ? 0 : load.front()).Add("loadavg_mean", mean);
  res->Add("loadavg_end", load.empty() ? 0 : load.back());
}

void AddLatency(const Recording& rec, int64_t measure_from_us, JsonObject* res, double* p99) {
  std::vector<double> ms;
  for (const auto& s : rec.latency)
    if (s.t_us >= measure_from_us) ms.push_back(s.ms);
  const auto over = std::count_if(ms.begin(), ms.end(), [](double x) { return x > 100.0; });
  *p99 = ms.empty() ? std::nan("") : Percentile(ms, 99);
  std::printf("stereo capture -> POSE_MCL (bus receive time - utime, every POSE_MCL after the warm-up): %zu poses, "
              "p50 %.1f, p90 %.1f, p99 %.1f, max %.1f ms; %lld over 100 ms\n",
              ms.size(), ms.empty() ? 0 : Percentile(ms, 50), ms.empty() ? 0 : Percentile(ms, 90), *p99,
              ms.empty() ? 0 : Percentile(ms, 100), static_cast<long long>(over));
  res->Add("p99_latency_ms", *p99).Add("p50_latency_ms", ms.empty() ? std::nan("") : Percentile(ms, 50));
  res->Add("max_latency_ms", ms.empty() ? std::nan("") : Percentile(ms, 100));
  res->Add("latency_samples", static_cast<long long>(ms.size())).Add("latency_over_100ms", static_cast<long long>(over));
  std::vector<double> vo, wait, step;
  for (const auto& s : rec.latency)
    if (s.t_us >= measure_from_us && s.vo_ms >= 0) {
      vo.push_back(s.vo_ms);
      wait.push_back(s.wait_ms);
      step.push_back(s.step_ms);
    }
  if (vo.empty()) return;
  std::printf("  split at the VO_DELTA used (%zu poses): capture -> VO_DELTA p50 %.1f / p99 %.1f ms; VO_DELTA -> filter "
              "step (waiting for the filter's period) p50 %.1f / p99 %.1f ms; filter step p50 %.1f / p99 %.1f ms\n",
              vo.size(), Percentile(vo, 50), Percentile(vo, 99), Percentile(wait, 50), Percentile(wait, 99),
              Percentile(step, 50), Percentile(step, 99));
  res->Add("vo_p99_ms", Percentile(vo, 99)).Add("mcl_wait_p50_ms", Percentile(wait, 50));
  res->Add("mcl_wait_p99_ms", Percentile(wait, 99)).Add("mcl_step_p99_ms", Percentile(step, 99));
}

int RunLoad(const Args& a) {
  if (a.rate != 1 && a.rate != 2) throw Error("--rate: expected 1 or 2, got " + std::to_string(a.rate));
  const std::string work = a.work.empty()
      ? (fs::temp_directory_path() / fmt::format("maploc_bench_load_{}", ::getpid())).string() : a.work;
  std::printf("bench load: rate x%d (stereo %d Hz 1280x1024, panorama %d Hz 6 x 1024x768), %.0f s + %.0f s warm-up\n",
              a.rate, 10 * a.rate, 2 * a.rate, a.seconds, a.warmup_s);
  std::printf("frames: UPSCALED from the real KITTI images of %s (stereo bilinear to 1280x1024; the six cameras are\n"
              "crops of the left image, a stand-in for a Ladybug2 head, not a panoramic recording); work folder %s\n",
              a.kitti.c_str(), work.c_str());
  const auto t_prep = std::chrono::steady_clock::now();
  load::DataOptions o{ProjectPath(a.kitti), ProjectPath(a.osm), work};
  const load::PreparedData d = load::PrepareLoadData(o);
  for (const auto& s : d.steps) std::printf("  %s\n", s.c_str());
  std::printf("prepared in %.1f s; the loop: %d stereo frames (%.1f s), forward then backward\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t_prep).count(), d.loop_frames,
              d.loop_frames / (10.0 * a.rate));
  if (!IsModuleRegistered("bench_load_probe"))
    RegisterModule("bench_load_probe", "maploc bench load: records STATS_* and POSE_MCL latency",
                   [] { return std::make_unique<ProbeModule>(); });
  ConfigNode cfg = ConfigNode::FromString(MakeConfig(a, d), "bench load");
  cfg.ApplyOverrides(a.params);
  Recording rec;
  const size_t reports = static_cast<size_t>(a.seconds + a.warmup_s) + 64;
  rec.stats.assign(kModules.size(), {});
  for (auto& v : rec.stats) v.reserve(reports);
  rec.last.resize(kModules.size());
  rec.latency.reserve(reports * 10 * static_cast<size_t>(a.rate) * 2);
  if (!a.stats_log.empty()) rec.stats_log = std::make_unique<LogWriter>(a.stats_log);
  g_recording = &rec;
  Runtime rt(cfg, false);
  RunOptions opt;
  opt.duration_s = a.seconds + a.warmup_s;
  opt.progress = false;
  opt.quiet = true;
  std::atomic<bool> done{false};
  Sampled sampled;
  const int64_t t0 = WallNowUs();
  std::thread sampler(Sample, std::cref(done), t0, &sampled);
  const int code = rt.Run(opt, InstallStopSignals());
  done = true;
  sampler.join();
  g_recording = nullptr;
  if (rec.stats_log) rec.stats_log->Flush();
  const int64_t measure_from = t0 + static_cast<int64_t>(a.warmup_s * 1e6);
  JsonObject res;
  res.Add("rate", a.rate).Add("seconds", a.seconds).Add("warmup_s", a.warmup_s);
  res.Add("frames", "KITTI 06 upscaled: stereo 1280x1024, 6 x 1024x768 stand-in crops");
  int64_t misses = 0, drops = 0;
  PrintTable(rec, measure_from, &res, &misses, &drops);
  double p99 = 0;
  AddLatency(rec, measure_from, &res, &p99);
  bool rss_ok = false;
  AddRss(sampled, a.warmup_s, &res, &rss_ok);
  res.Add("deadline_misses", static_cast<long long>(misses)).Add("drops", static_cast<long long>(drops));
  res.Add("runtime_exit_code", code);
  res.AddBool("targets_met", misses == 0 && p99 <= 100.0 && rss_ok);
  if (!a.stats_log.empty()) std::printf("STATS_* and POSE_MCL recorded: maploc top --log %s\n", a.stats_log.c_str());
  if (!a.keep && a.work.empty()) fs::remove_all(work);  // a --work folder is the caller's, kept for reuse
  PrintResult(res);
  return code;
}
}  // namespace

void RegisterBenchLoad(cli::Cli& cli) {
  auto a = std::make_shared<Args>();
  CLI::App* c = cli.bench->add_subcommand(
      "load",
      "The rig replayed in real time through the whole chain (camera, pano_camera, vo, placerec, mcl, graph) in one\n"
      "runtime: 6 x 1024x768 panoramas at 2 Hz and a 1280x1024 stereo pair at 10 Hz (x --rate), frames upscaled from\n"
      "the real KITTI images, looped for --seconds. Prints per-module step times, deadline misses, drops, the stereo\n"
      "capture -> POSE_MCL latency, RSS and the load average.\n"
      "Example: maploc bench load --rate 1 --seconds 300");
  c->add_option("--rate", a->rate, "1 = nominal rates, 2 = both sensor rates doubled")->capture_default_str();
  c->add_option("--seconds", a->seconds, "measured run time after the warm-up [s]")->check(cli::Positive())->capture_default_str();
  c->add_option("--warmup", a->warmup_s, "warm-up excluded from latencies and the RSS start [s]")->check(cli::NonNegative())->capture_default_str();
  c->add_option("--kitti", a->kitti, "KITTI odometry folder with gps.csv (the frames)")->capture_default_str();
  c->add_option("--osm", a->osm, "OSM extract of the drive (mcl's map, the database's frame)")->capture_default_str();
  c->add_option("--work", a->work, "folder for the prepared data, kept and reused by the next run (default: a temporary folder)");
  c->add_flag("--keep", a->keep, "keep the temporary folder");
  c->add_option("--stats-log", a->stats_log, "record STATS_* and POSE_MCL here (view with `maploc top --log`)");
  c->add_option("--param", a->params, "PATH=VALUE override of the generated config (e.g. modules.mcl.rate_hz=0)");
  c->callback([a, &cli] { cli.exit_code = RunLoad(*a); });
}

}  // namespace maploc::tools
