#include "maploc/runtime/runtime.hpp"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <csignal>
#include <cstring>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "maploc/common/error.hpp"
#include "maploc/common/time.hpp"
#include "maploc/config_t.hpp"
#include "maploc/runtime/registry.hpp"
#include "maploc/runtime/types.hpp"
#include "runtime_impl.hpp"

namespace maploc::runtime {

namespace {
std::string Upper(std::string s) {
  for (char& c : s) c = (c >= 'a' && c <= 'z') ? static_cast<char>(c - 'a' + 'A') : c;
  return s;
}
std::string EscapeRegex(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (std::strchr(".^$|()[]{}*+?\\", c) != nullptr) out += '\\';
    out += c;
  }
  return out;
}
// Every output channel of the module is one the log already holds (and it has at least one).
bool ProvidedByLog(Ports& ports, const std::vector<std::string>& log_channels) {
  if (log_channels.empty() || ports.outputs().empty()) return false;
  for (const auto& out : ports.outputs())
    if (std::find(log_channels.begin(), log_channels.end(), out->channel()) == log_channels.end()) return false;
  return true;
}

double NonNegative(const ConfigNode& c, const std::string& key, double def, const char* unit) {
  const double v = c.Get(key, def);
  if (!(v >= 0)) throw Error(c.Where(key) + ": expected >= 0 [" + unit + "], got " + std::to_string(v));
  return v;
}

/// `bus.watchdog` (global, with period_ms) or `modules.<m>.watchdog` (defaults: the global one).
WatchdogParams ReadWatchdog(const ConfigNode& c, const WatchdogParams& def, bool global) {
  WatchdogParams w = def;
  if (global) {
    w.period_ms = NonNegative(c, "period_ms", def.period_ms, "ms");
    if (!(w.period_ms > 0)) throw Error(c.Where("period_ms") + ": expected > 0 [ms]");
  }
  w.stall_ms = NonNegative(c, "stall_ms", def.stall_ms, "ms");
  w.stale_factor = c.Get("stale_factor", def.stale_factor);
  if (!(w.stale_factor >= 1)) throw Error(c.Where("stale_factor") + ": expected >= 1 [-]");
  w.stale_min_ms = NonNegative(c, "stale_min_ms", def.stale_min_ms, "ms");
  return w;
}

FaultParams ReadFault(const ConfigNode& c) {
  FaultParams f;
  f.stall_after_s = NonNegative(c, "stall_after_s", f.stall_after_s, "s");
  f.stall_for_s = NonNegative(c, "stall_for_s", f.stall_for_s, "s");
  return f;
}
}  // namespace

// ---- one module ----------------------------------------------------------------------------

void ModuleSlot::RunStep(const StepContext& ctx) {
  const int64_t t0 = SteadyNowNs();
  step_start_ns.store(t0);
  const StepStatus s = module->Step(ctx);
  if (!ctx.lockstep && fault.stall_for_s > 0 && !fault_done && t0 - run_start_ns >= fault.stall_after_s * 1e9) {
    fault_done = true;  // the injected stall: this step hangs, as a step stuck in a driver would
    std::this_thread::sleep_for(std::chrono::nanoseconds(static_cast<int64_t>(fault.stall_for_s * 1e9)));
  }
  const int64_t dt = SteadyNowNs() - t0;
  step_start_ns.store(0);
  step_period.Record(dt);
  step_total.Record(dt);
  ++steps;
  ++status_counts[static_cast<size_t>(s)];
  if (s == StepStatus::kEndOfData) ended.store(true);
}

void ModuleSlot::PrepareStats() {
  auto& m = stats->msg();
  m.module = name;
  m.period_ms = periodic() ? static_cast<float>(1000.0 / rate_hz) : 0.f;
  m.num_inputs = static_cast<int32_t>(ports->inputs().size());
  m.inputs.resize(ports->inputs().size());
  for (size_t i = 0; i < ports->inputs().size(); ++i) m.inputs[i].channel = ports->inputs()[i]->channel();
  m.counter_names.clear();
  for (int i = 0; i < kNumStepStatus; ++i)
    m.counter_names.push_back(std::string("status_") + StepStatusName(static_cast<StepStatus>(i)));
  for (const auto& c : ports->counters()) m.counter_names.push_back(c.first);
  m.counter_names.push_back("log_records_dropped");
  wd_counter_index = m.counter_names.size();
  m.counter_names.push_back("watchdog_state");  // 0 ok, 1 stale input, 2 stalled (watchdog.cpp)
  m.counter_names.push_back("stalled_ms");
  m.counter_names.push_back("stale_inputs");    // bit i: input i is stale
  m.num_counters = static_cast<int32_t>(m.counter_names.size());
  m.counter_values.assign(m.counter_names.size(), 0);
}

void ModuleSlot::FillInputStats(int64_t now_us) {
  auto& m = stats->msg();
  for (size_t i = 0; i < ports->inputs().size(); ++i) {
    const InputBase& in = *ports->inputs()[i];
    auto& s = m.inputs[i];
    s.received = in.received();
    s.dropped = in.dropped();
    s.seq_gaps = in.seq_gaps();
    s.decode_errors = in.decode_errors() + in.wrong_type();
    s.age_ms = in.last_utime() > 0 ? static_cast<float>((now_us - in.last_utime()) * 1e-3) : -1.f;
  }
}

void ModuleSlot::PublishStats(int64_t now_us) {
  std::lock_guard<std::mutex> lock(stats_mu);  // the watchdog thread publishes it too
  auto& m = stats->msg();
  m.utime = now_us;
  m.steps = steps;
  m.deadline_misses = deadline_misses;
  m.step_p50_ms = static_cast<float>(step_period.PercentileMs(50));
  m.step_p99_ms = static_cast<float>(step_period.PercentileMs(99));
  m.step_max_ms = static_cast<float>(step_period.max_ms());
  m.lateness_p99_ms = static_cast<float>(lateness_period.PercentileMs(99));
  m.lateness_max_ms = static_cast<float>(lateness_period.max_ms());
  m.latency_p50_ms = static_cast<float>(timing.latency_period.PercentileMs(50));
  m.latency_p99_ms = static_cast<float>(timing.latency_period.PercentileMs(99));
  m.latency_max_ms = static_cast<float>(timing.latency_period.max_ms());
  FillInputStats(now_us);
  size_t k = 0;
  for (int i = 0; i < kNumStepStatus; ++i) m.counter_values[k++] = status_counts[static_cast<size_t>(i)];
  for (const auto& c : ports->counters()) m.counter_values[k++] = *c.second;
  m.counter_values[k++] = ports->log().dropped();
  m.counter_values[k++] = wd_state.load();
  m.counter_values[k++] = wd_stalled_ms.load();
  m.counter_values[k++] = wd_stale_mask.load();
  stats->Publish();
  last_stats_ns.store(SteadyNowNs());
  step_period.Reset();
  lateness_period.Reset();
  timing.latency_period.Reset();
}

// ---- construction ----------------------------------------------------------------------------

Runtime::Runtime(const ConfigNode& cfg, bool replay, const std::vector<std::string>& log_channels)
    : impl_(std::make_unique<Impl>()) {
  Impl& I = *impl_;
  I.cfg = cfg;
  I.replay = replay;
  const ConfigNode bus = cfg.Child("bus");
  I.bus_url = bus.Get("url", std::string(kDefaultLiveUrl));
  I.stats_period_s = bus.Get("stats_period_s", 1.0);
  if (!(I.stats_period_s > 0)) throw Error(bus.Where("stats_period_s") + ": must be > 0 [s]");
  I.export_params = BusExportParams::Read(bus.Child("export"), I.bus_url);
  I.watchdog = ReadWatchdog(bus.Child("watchdog"), WatchdogParams(), true);
  const ConfigNode modules = cfg.Child("modules");
  for (const std::string& name : modules.Keys()) {
    const ConfigNode mc = modules.Child(name);
    auto slot = std::make_unique<ModuleSlot>();
    slot->name = name;
    slot->type = mc.Get("type", name);
    const bool enabled = mc.Get("enabled", true);
    try {
      slot->module = CreateModule(slot->type);
    } catch (const Error& e) {
      throw Error(mc.Where("type") + ": " + e.what());
    }
    if ((replay && slot->module->IsSource()) || !enabled) {
      mc.MarkAllKnown();  // the log replaces this driver, or it is off: its files need not exist
      continue;
    }
    slot->module->Configure(mc);
    slot->ports = std::make_unique<Ports>(name);
    slot->module->Connect(*slot->ports);
    slot->rate_hz = mc.Get("rate_hz", slot->ports->rate_hz());
    if (slot->rate_hz < 0) throw Error(mc.Where("rate_hz") + ": must be >= 0 [Hz] (0 = event-driven)");
    const double phase_ms = mc.Get("phase_ms", 0.0);
    if (!(phase_ms >= 0) || (slot->rate_hz > 0 && phase_ms >= 1000.0 / slot->rate_hz))
      throw Error(mc.Where("phase_ms") + ": expected 0 <= phase_ms < the period (" +
                  std::to_string(slot->rate_hz > 0 ? 1000.0 / slot->rate_hz : 0.0) + " ms), got " + std::to_string(phase_ms));
    slot->phase_us = static_cast<int64_t>(std::llround(phase_ms * 1000.0));
    const ConfigNode tc = mc.Child("thread");
    slot->thread.cpus = tc.Get("cpus", std::vector<int>{});
    slot->thread.policy = tc.Get("policy", std::string("other"));
    slot->thread.priority = tc.Get("priority", 0);
    if (slot->thread.policy != "other" && slot->thread.policy != "fifo" && slot->thread.policy != "rr")
      throw Error(tc.Where("policy") + ": expected other, fifo or rr, got '" + slot->thread.policy + "'");
    if (!slot->periodic() && slot->ports->inputs().empty())
      throw Error(mc.Where("rate_hz") + ": module '" + name + "' has no inputs, so it needs rate_hz > 0");
    slot->watchdog = ReadWatchdog(mc.Child("watchdog"), I.watchdog, false);
    if (mc.Has("fault")) slot->fault = ReadFault(mc.Child("fault"));
    slot->stats_channel = "STATS_" + Upper(name);
    if (ProvidedByLog(*slot->ports, log_channels)) {
      I.skipped_by_log.push_back(name);
      continue;
    }
    I.slots.push_back(std::move(slot));
  }
  cfg.CheckAllUsed();
}

Runtime::~Runtime() = default;

std::string Runtime::EffectiveYaml() const { return impl_->cfg.EffectiveYaml(); }

const std::vector<std::string>& Runtime::SkippedByLog() const { return impl_->skipped_by_log; }

std::vector<std::string> Runtime::ModuleNames() const {
  std::vector<std::string> names;
  for (const auto& s : impl_->slots) names.push_back(s->name);
  return names;
}

// ---- wiring ----------------------------------------------------------------------------

void Runtime::Impl::Wire(const RunOptions& opt) {
  bus = std::make_unique<Bus>(bus_url);
  for (auto& sp : slots) {
    ModuleSlot& s = *sp;
    s.timing.clock = clock.get();
    for (auto& in : s.ports->inputs()) {
      InputBase* raw = in.get();
      raw->mailbox().SetWake(&s.wake);
      bus->Subscribe(EscapeRegex(raw->channel()),
                     [raw](const std::string&, const uint8_t* d, size_t n, int64_t t) { raw->OnRaw(d, n, t); });
    }
    for (auto& out : s.ports->outputs()) out->Bind(bus.get(), &s.timing);
    s.stats = std::make_unique<Output<maploc::module_stats_t>>(s.stats_channel);
    s.stats->Bind(bus.get(), nullptr);
    s.PrepareStats();
  }
  if (export_params.enabled() && opt.mode == RunOptions::Mode::kLockstep)
    spdlog::info("bus.export: not used in lockstep (one thread, nothing runs beside it)");
  if (export_params.enabled() && opt.mode != RunOptions::Mode::kLockstep) {
    bus_export = std::make_unique<BusExport>(export_params);
    export_stats = std::make_unique<Output<maploc::module_stats_t>>("STATS_BUS_EXPORT");
    export_stats->Bind(bus.get(), nullptr);
    bus_export->Start(bus.get());
  }
  if (!opt.record_path.empty()) {
    recorder = std::make_unique<LogWriter>(opt.record_path);
    LogWriter* rec = recorder.get();
    const Clock* c = clock.get();
    const bool with_stats = record_stats;
    bus->Subscribe(".*", [rec, c, with_stats](const std::string& ch, const uint8_t* d, size_t n, int64_t) {
      if (!with_stats && ch.rfind("STATS_", 0) == 0) return;
      rec->Write(c->NowUs(), ch, d, n);
    });
  }
}

void Runtime::Impl::PublishConfig() {
  maploc::config_t m;
  m.utime = clock->NowUs();
  m.seq = 0;
  m.source_file = cfg.File();
  m.yaml = cfg.EffectiveYaml();
  m.version = "maploc 0.1.0";
  std::vector<uint8_t> buf(static_cast<size_t>(m.getEncodedSize()));
  m.encode(buf.data(), 0, static_cast<int>(buf.size()));
  bus->PublishRaw("CONFIG", buf.data(), buf.size());
}

void Runtime::Impl::DrainLogs() {
  LogRecord r;
  for (auto& s : slots) {
    while (s->ports->log().Pop(&r)) {
      const std::string text = fmt::format("[{}] {}", s->name, FormatLogRecord(r));
      switch (r.level) {
        case LogLevel::kDebug: spdlog::debug(text); break;
        case LogLevel::kInfo: spdlog::info(text); break;
        case LogLevel::kWarn: spdlog::warn(text); break;
        case LogLevel::kError: spdlog::error(text); break;
      }
    }
  }
}

void Runtime::Impl::Summarise(RunSummary* out, const LogReader* log) {
  std::ostringstream t;
  t << fmt::format("{:<12} {:>7} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>7}\n", "module", "steps", "step p50",
                   "step p99", "step max", "late p99", "e2e p99", "e2e max", "misses");
  for (auto& sp : slots) {
    ModuleSlot& s = *sp;
    t << fmt::format("{:<12} {:>7} {:>9.3f} {:>9.3f} {:>9.3f} {:>9.3f} {:>9.3f} {:>9.3f} {:>7}\n", s.name, s.steps,
                     s.step_total.PercentileMs(50), s.step_total.PercentileMs(99), s.step_total.max_ms(),
                     s.lateness_total.PercentileMs(99), s.timing.latency_total.PercentileMs(99),
                     s.timing.latency_total.max_ms(), s.deadline_misses);
    for (auto& in : s.ports->inputs()) {
      t << fmt::format("  <- {:<20} {} received {}, dropped {}, seq gaps {}, undecodable {}, wrong type {}\n",
                       in->channel(), in->mailbox().policy().Str(), in->received(), in->dropped(), in->seq_gaps(),
                       in->decode_errors(), in->wrong_type());
      out->decode_errors += in->decode_errors();
      out->wrong_type += in->wrong_type();
      if (out->problem.empty() && in->wrong_type() > 0)
        out->problem = fmt::format("channel {}: {} message(s) of {} where {} was expected (wrong fingerprint)",
                                   in->channel(), in->wrong_type(), DescribeFingerprint(in->foreign_fingerprint()),
                                   std::string("maploc.") + in->type_name());
      if (out->problem.empty() && in->decode_errors() > 0)
        out->problem = fmt::format("channel {}: {} message(s) could not be decoded as maploc.{}", in->channel(),
                                   in->decode_errors(), in->type_name());
    }
    for (auto& o : s.ports->outputs())
      t << fmt::format("  -> {:<20} published {}, errors {}\n", o->channel(), o->published(), o->publish_errors());
  }
  if (bus_export) t << bus_export->Summary();
  if (log != nullptr) {
    out->log_events = log->events();
    out->log_corrupted = log->corrupted();
    out->log_truncated = log->truncated();
    t << fmt::format("log {}: {} events replayed, {} damaged stretch(es) skipped{}\n", log->path(), log->events(),
                     log->corrupted(), log->truncated() ? ", TRUNCATED" : "");
    if (!log->first_problem().empty()) out->problem = log->first_problem();
  }
  out->table = t.str();
}

// ---- run -------------------------------------------------------------------------------------

int Runtime::Run(const RunOptions& options, std::atomic<bool>& stop) {
  summary_ = RunSummary();
  if (options.mode == RunOptions::Mode::kLockstep) return impl_->RunLockstep(options, stop, &summary_);
  return impl_->RunThreaded(options, stop, &summary_);
}

std::string ApplyThreadPlacement(const ThreadPlacement& p) {
  std::string warning;
  if (!p.cpus.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    for (int c : p.cpus) CPU_SET(c, &set);
    if (pthread_setaffinity_np(pthread_self(), sizeof(set), &set) != 0)
      warning += "cannot pin to the requested CPUs; ";
  }
  if (p.policy != "other") {
    sched_param sp{};
    sp.sched_priority = p.priority;
    const int pol = p.policy == "fifo" ? SCHED_FIFO : SCHED_RR;
    if (pthread_setschedparam(pthread_self(), pol, &sp) != 0)
      warning += "cannot set SCHED_" + std::string(p.policy == "fifo" ? "FIFO" : "RR") + " priority " +
                 std::to_string(p.priority) + " (needs CAP_SYS_NICE / rtprio limit); running SCHED_OTHER";
  }
  return warning;
}

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop.store(true); }
}  // namespace

std::atomic<bool>& InstallStopSignals() {
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  return g_stop;
}

}  // namespace maploc::runtime
