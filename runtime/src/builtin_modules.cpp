// Two tiny modules the runtime ships for benchmarks, tests and as templates:
//   ping   periodic source of bench_ping_t (stops after `count` messages)
//   relay  event-driven pass-through of bench_ping_t, stamping its hop time
#include <memory>

#include "maploc/bench_ping_t.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/time.hpp"
#include "maploc/runtime/builtin_modules.hpp"
#include "maploc/runtime/registry.hpp"

namespace maploc::runtime {

namespace {

/// Hop times use the steady clock [us]: per-hop latency is a difference of two of them.
int64_t HopNowUs() { return SteadyNowUs(); }

class PingModule : public Module {
 public:
  void Configure(const ConfigNode& cfg) override {
    channel_ = cfg.Get("channel", std::string("PING"));
    count_ = cfg.Get("count", int64_t{0});
    if (count_ < 0) throw Error(cfg.Where("count") + ": must be >= 0 (0 = unlimited)");
  }
  void Connect(Ports& ports) override {
    out_ = ports.AddOutput<maploc::bench_ping_t>(channel_);
    ports.SetPeriodic(100.0);
  }
  StepStatus Step(const StepContext& ctx) noexcept override {
    if (count_ > 0 && sent_ >= count_) return StepStatus::kEndOfData;
    auto& m = out_->msg();
    m.utime = ctx.now_us;
    m.hop = 0;
    for (auto& t : m.hop_utime) t = 0;
    m.hop_utime[0] = ctx.lockstep ? ctx.now_us : HopNowUs();
    out_->Publish();
    ++sent_;
    return StepStatus::kOk;
  }
  bool IsSource() const override { return true; }

 private:
  std::string channel_;
  int64_t count_ = 0, sent_ = 0;
  Output<maploc::bench_ping_t>* out_ = nullptr;
};

class RelayModule : public Module {
 public:
  void Configure(const ConfigNode& cfg) override {
    input_ = cfg.Get("input", std::string("PING"));
    output_ = cfg.Get("output", std::string("PING_OUT"));
    fifo_ = cfg.Get("fifo", 0);
    if (fifo_ < 0) throw Error(cfg.Where("fifo") + ": must be >= 0 (0 = latest mailbox)");
  }
  void Connect(Ports& ports) override {
    in_ = ports.AddInput<maploc::bench_ping_t>(input_, fifo_ > 0 ? InputPolicy::Fifo(fifo_) : InputPolicy::Latest());
    out_ = ports.AddOutput<maploc::bench_ping_t>(output_);
    overflow_ = ports.AddCounter("hop_overflow");
  }
  StepStatus Step(const StepContext& ctx) noexcept override {
    if (!in_->Take()) return StepStatus::kIdle;
    auto& m = out_->msg();
    m = in_->msg();  // same sizes every time: no allocation
    if (m.hop + 1 >= 8) {
      ++*overflow_;
      return StepStatus::kError;
    }
    ++m.hop;
    m.hop_utime[m.hop] = ctx.lockstep ? ctx.now_us : HopNowUs();
    out_->Publish();
    return StepStatus::kOk;
  }

 private:
  std::string input_, output_;
  int fifo_ = 0;
  Input<maploc::bench_ping_t>* in_ = nullptr;
  Output<maploc::bench_ping_t>* out_ = nullptr;
  int64_t* overflow_ = nullptr;
};

}  // namespace

void RegisterBuiltinModules() {
  RegisterModule("ping", "periodic bench_ping_t source (keys: channel, count, rate_hz)",
                 [] { return std::make_unique<PingModule>(); });
  RegisterModule("relay", "bench_ping_t pass-through (keys: input, output, fifo)",
                 [] { return std::make_unique<RelayModule>(); });
}

}  // namespace maploc::runtime
