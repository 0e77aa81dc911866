#include "maploc/runtime/module.hpp"

#include <algorithm>
#include <cstdio>
#include <map>
#include <mutex>

#include "maploc/common/error.hpp"
#include "maploc/common/time.hpp"
#include "maploc/runtime/config.hpp"
#include "maploc/runtime/message_header.hpp"
#include "maploc/runtime/registry.hpp"

namespace maploc::runtime {

const char* StepStatusName(StepStatus s) {
  switch (s) {
    case StepStatus::kOk: return "ok";
    case StepStatus::kIdle: return "idle";
    case StepStatus::kDegraded: return "degraded";
    case StepStatus::kError: return "error";
    case StepStatus::kEndOfData: return "end_of_data";
  }
  return "?";
}

InputBase::InputBase(std::string channel, InputPolicy policy, const char* type_name, int64_t fingerprint)
    : channel_(std::move(channel)), type_name_(type_name), fingerprint_(fingerprint), mailbox_(policy) {}

void InputBase::OnRaw(const uint8_t* data, size_t size, int64_t recv_utime) {
  received_.fetch_add(1, std::memory_order_relaxed);
  MessageHeader h;
  if (!ParseMessageHeader(data, size, &h)) {
    decode_errors_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  if (h.fingerprint != fingerprint_) {
    // Another type on our channel (or a changed .lcm): never hand it to the module.
    wrong_type_.fetch_add(1, std::memory_order_relaxed);
    int64_t expected = 0;
    foreign_fingerprint_.compare_exchange_strong(expected, h.fingerprint);
    return;
  }
  const int64_t gaps_before = seq_.gaps;
  seq_.Observe(h.seq);
  if (seq_.gaps != gaps_before) seq_gaps_.fetch_add(seq_.gaps - gaps_before, std::memory_order_relaxed);
  last_utime_.store(h.utime, std::memory_order_relaxed);
  TrackArrival();
  mailbox_.Push(data, size, recv_utime);
}

void InputBase::TrackArrival() {
  // Exponential average of the inter-arrival time; one long gap (a stall being reported) counts
  // as at most 4 intervals, so the expected period recovers quickly when the stream returns.
  const int64_t now = SteadyNowNs();
  const int64_t prev = last_arrival_ns_.load(std::memory_order_relaxed);
  last_arrival_ns_.store(now, std::memory_order_relaxed);
  if (prev == 0) return;
  const int64_t dt = now - prev;
  const int64_t interval = arrival_interval_ns_.load(std::memory_order_relaxed);
  const int64_t next = interval == 0 ? dt : (9 * interval + std::min(dt, 4 * interval)) / 10;
  arrival_interval_ns_.store(std::max<int64_t>(next, 1), std::memory_order_relaxed);
}

bool InputBase::PopRaw() { return mailbox_.Pop(&scratch_, &scratch_size_, &scratch_recv_utime_); }

bool OutputBase::Send(int64_t source_utime, size_t size) noexcept {
  if (bus_ == nullptr || bus_->PublishRaw(channel_, buffer_.data(), size) != 0) {
    ++publish_errors_;
    return false;
  }
  ++published_;
  if (timing_ != nullptr && timing_->clock != nullptr && source_utime > 0) {
    const int64_t latency_ns = (timing_->clock->NowUs() - source_utime) * 1000;
    timing_->latency_period.Record(latency_ns);
    timing_->latency_total.Record(latency_ns);
  }
  return true;
}

int64_t* Ports::AddCounter(const std::string& name) {
  counters_.emplace_back(name, std::make_unique<int64_t>(0));
  return counters_.back().second.get();
}

std::string FormatLogRecord(const LogRecord& r) {
  char buf[512];
  std::snprintf(buf, sizeof(buf), r.format, r.a, r.b, r.c);
  return buf;
}

// ---- registry ----------------------------------------------------------------------------

namespace {
struct Entry {
  std::string summary;
  ModuleFactory factory;
};
std::map<std::string, Entry>& Registry() {
  static std::map<std::string, Entry> registry;
  return registry;
}
std::mutex& RegistryMutex() {
  static std::mutex mu;
  return mu;
}
}  // namespace

void RegisterModule(const std::string& type, const std::string& summary, ModuleFactory factory) {
  std::lock_guard<std::mutex> lock(RegistryMutex());
  Registry()[type] = Entry{summary, std::move(factory)};
}

bool IsModuleRegistered(const std::string& type) {
  std::lock_guard<std::mutex> lock(RegistryMutex());
  return Registry().count(type) > 0;
}

std::unique_ptr<Module> CreateModule(const std::string& type) {
  ModuleFactory factory;
  {
    std::lock_guard<std::mutex> lock(RegistryMutex());
    auto it = Registry().find(type);
    if (it == Registry().end()) {
      std::string best;
      int best_d = 1 << 30;
      std::string all;
      for (const auto& [name, e] : Registry()) {
        const int d = EditDistance(type, name);
        if (d < best_d) best_d = d, best = name;
        all += (all.empty() ? "" : ", ") + name;
      }
      throw Error("unknown module type '" + type + "'" +
                  (best.empty() ? std::string(" (no module types are registered)")
                                : " (did you mean '" + best + "'? registered: " + all + ")"));
    }
    factory = it->second.factory;
  }
  return factory();
}

std::vector<std::string> RegisteredModules() {
  std::lock_guard<std::mutex> lock(RegistryMutex());
  std::vector<std::string> out;
  for (const auto& [name, e] : Registry()) out.push_back(name + ": " + e.summary);
  return out;
}

}  // namespace maploc::runtime
