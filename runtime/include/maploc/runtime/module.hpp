#pragma once
// The module contract (DESIGN §4). A module is a class with four calls:
//   Configure(cfg)  read its strict YAML section; may allocate; throws maploc::Error naming the key
//   Connect(ports)  declare inputs (channel, type, mailbox policy), outputs (channel, type),
//                   its schedule (periodic at a rate, or event-driven) and status counters
//   Step(ctx)       one unit of work at ctx.now_us; noexcept, no allocation in steady state,
//                   no blocking I/O; returns a StepStatus (counted in STATS_<MODULE>)
//   Finish()        after the last step (off the real-time path): flush, summarise
// The runtime owns threads, the bus, the clock, mailboxes and statistics. Messages are decoded
// into one persistent object per input and encoded into one preallocated buffer per output
// (LCM's typed API allocates per message); every output stamps `seq` per channel and every input
// counts sequence gaps. See runtime/README.md for a complete minimal module.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "maploc/runtime/clock.hpp"
#include "maploc/runtime/config.hpp"
#include "maploc/runtime/histogram.hpp"
#include "maploc/runtime/mailbox.hpp"
#include "maploc/runtime/rt_log.hpp"

namespace maploc::runtime {

enum class StepStatus : uint8_t {
  kOk = 0,         // did its work
  kIdle,           // nothing to do (no input yet)
  kDegraded,       // produced output of reduced quality (details in module counters)
  kError,          // could not produce output this step (details in module counters)
  kEndOfData,      // a source module has nothing more to publish: the run may end
};
constexpr int kNumStepStatus = 5;
const char* StepStatusName(StepStatus s);

struct StepContext {
  int64_t now_us = 0;          // clock time at wake-up [us since epoch] (log time in replay)
  int64_t deadline_us = 0;     // the deadline this step serves (periodic), else now_us
  int64_t missed_periods = 0;  // deadlines skipped since the previous step (periodic)
  bool lockstep = false;       // stepped by the lockstep executor (deterministic)
};

/// Where outputs go: the runtime's bus (or a test double).
class Publisher {
 public:
  virtual ~Publisher() = default;
  /// Publishes encoded bytes; returns 0 on success (never throws).
  virtual int PublishRaw(const std::string& channel, const void* data, size_t size) = 0;
};

/// Timing shared by a module's ports (written by the module's thread only).
struct ModuleTiming {
  const Clock* clock = nullptr;
  Histogram latency_period;  // publish time - source utime, since the last STATS report
  Histogram latency_total;
};

// ---- inputs ------------------------------------------------------------------------------

class InputBase {
 public:
  InputBase(std::string channel, InputPolicy policy, const char* type_name, int64_t fingerprint);
  virtual ~InputBase() = default;
  const std::string& channel() const { return channel_; }
  const char* type_name() const { return type_name_; }
  int64_t fingerprint() const { return fingerprint_; }
  Mailbox& mailbox() { return mailbox_; }
  const Mailbox& mailbox() const { return mailbox_; }

  /// Bus thread: checks the fingerprint, tracks seq and utime, queues the bytes.
  void OnRaw(const uint8_t* data, size_t size, int64_t recv_utime);

  int64_t received() const { return received_.load(std::memory_order_relaxed); }
  int64_t dropped() const { return mailbox_.dropped(); }
  int64_t seq_gaps() const { return seq_gaps_.load(std::memory_order_relaxed); }
  int64_t decode_errors() const { return decode_errors_.load(std::memory_order_relaxed); }
  int64_t wrong_type() const { return wrong_type_.load(std::memory_order_relaxed); }
  int64_t last_utime() const { return last_utime_.load(std::memory_order_relaxed); }
  /// Fingerprint of the first message of another type seen on this channel (0 if none).
  int64_t foreign_fingerprint() const { return foreign_fingerprint_.load(); }
  bool Pending() const { return mailbox_.Pending() > 0; }
  /// Steady time of the newest valid message [ns since an arbitrary epoch] (0: none yet) and the
  /// smoothed interval between messages [ns] (0: fewer than two): the watchdog's staleness test.
  int64_t last_arrival_ns() const { return last_arrival_ns_.load(std::memory_order_relaxed); }
  int64_t arrival_interval_ns() const { return arrival_interval_ns_.load(std::memory_order_relaxed); }

 protected:
  /// Module thread: pops the next raw message into scratch_; false if none.
  bool PopRaw();
  void CountDecodeError() { decode_errors_.fetch_add(1, std::memory_order_relaxed); }
  void TrackArrival();  // bus thread
  std::vector<uint8_t> scratch_;
  size_t scratch_size_ = 0;
  int64_t scratch_recv_utime_ = 0;

 private:
  std::string channel_;
  const char* type_name_;
  int64_t fingerprint_;
  Mailbox mailbox_;
  SeqTracker seq_;  // bus thread only
  std::atomic<int64_t> received_{0}, seq_gaps_{0}, decode_errors_{0}, wrong_type_{0}, last_utime_{0};
  std::atomic<int64_t> foreign_fingerprint_{0};
  std::atomic<int64_t> last_arrival_ns_{0}, arrival_interval_ns_{0};
};

/// A typed input: Take() decodes the next message (latest: the newest) into msg().
template <class T>
class Input : public InputBase {
 public:
  Input(std::string channel, InputPolicy policy)
      : InputBase(std::move(channel), policy, T::getTypeName(), T::getHash()) {}
  /// True when a message was decoded into msg(); undecodable messages are counted and skipped.
  bool Take() noexcept {
    while (PopRaw()) {
      if (msg_.decode(scratch_.data(), 0, static_cast<int>(scratch_size_)) >= 0) return true;
      CountDecodeError();
    }
    return false;
  }
  const T& msg() const { return msg_; }
  int64_t recv_utime() const { return scratch_recv_utime_; }

 private:
  T msg_;
};

// ---- outputs -----------------------------------------------------------------------------

class OutputBase {
 public:
  OutputBase(std::string channel, const char* type_name) : channel_(std::move(channel)), type_name_(type_name) {}
  virtual ~OutputBase() = default;
  const std::string& channel() const { return channel_; }
  const char* type_name() const { return type_name_; }
  int64_t published() const { return published_; }
  int64_t publish_errors() const { return publish_errors_; }
  void Bind(Publisher* bus, ModuleTiming* timing) { bus_ = bus, timing_ = timing; }

 protected:
  bool Send(int64_t source_utime, size_t size) noexcept;
  std::string channel_;
  const char* type_name_;
  std::vector<uint8_t> buffer_;
  int32_t next_seq_ = 0;
  int64_t published_ = 0, publish_errors_ = 0;
  Publisher* bus_ = nullptr;
  ModuleTiming* timing_ = nullptr;
};

/// A typed output: fill msg() (keep `utime` = the source sample's capture time), then Publish().
template <class T>
class Output : public OutputBase {
 public:
  explicit Output(std::string channel) : OutputBase(std::move(channel), T::getTypeName()) {}
  T& msg() { return msg_; }
  /// Stamps seq, encodes into the preallocated buffer (grown only for a bigger message), sends.
  bool Publish() noexcept {
    msg_.seq = next_seq_++;
    const int size = msg_.getEncodedSize();
    if (buffer_.size() < static_cast<size_t>(size)) buffer_.resize(static_cast<size_t>(size));
    if (msg_.encode(buffer_.data(), 0, size) < 0) {
      ++publish_errors_;
      return false;
    }
    return Send(msg_.utime, static_cast<size_t>(size));
  }

 private:
  T msg_;
};

// ---- ports -------------------------------------------------------------------------------

/// What a module declares in Connect(). Pointers returned stay valid for the module's lifetime.
class Ports {
 public:
  explicit Ports(std::string module_name) : module_name_(std::move(module_name)), log_(module_name_) {}
  template <class T>
  Input<T>* AddInput(const std::string& channel, InputPolicy policy) {
    auto p = std::make_unique<Input<T>>(channel, policy);
    Input<T>* raw = p.get();
    inputs_.push_back(std::move(p));
    return raw;
  }
  template <class T>
  Output<T>* AddOutput(const std::string& channel) {
    auto p = std::make_unique<Output<T>>(channel);
    Output<T>* raw = p.get();
    outputs_.push_back(std::move(p));
    return raw;
  }
  /// Periodic at `rate_hz` on absolute deadlines (config key `rate_hz` overrides).
  void SetPeriodic(double rate_hz) { rate_hz_ = rate_hz; }
  /// Stepped whenever an input has a pending message (the default).
  void SetEventDriven() { rate_hz_ = 0; }
  /// A named counter reported in STATS_<MODULE> (the module increments it from Step).
  int64_t* AddCounter(const std::string& name);
  /// The module's real-time log (fixed-size records, formatted on the logging thread).
  RtLog& log() { return log_; }
  const std::string& module_name() const { return module_name_; }

  // Runtime side.
  double rate_hz() const { return rate_hz_; }
  std::vector<std::unique_ptr<InputBase>>& inputs() { return inputs_; }
  std::vector<std::unique_ptr<OutputBase>>& outputs() { return outputs_; }
  const std::vector<std::pair<std::string, std::unique_ptr<int64_t>>>& counters() const { return counters_; }

 private:
  std::string module_name_;
  double rate_hz_ = 0;
  std::vector<std::unique_ptr<InputBase>> inputs_;
  std::vector<std::unique_ptr<OutputBase>> outputs_;
  std::vector<std::pair<std::string, std::unique_ptr<int64_t>>> counters_;
  RtLog log_;
};

// ---- the module --------------------------------------------------------------------------

class Module {
 public:
  virtual ~Module() = default;
  virtual void Configure(const ConfigNode& cfg) = 0;
  virtual void Connect(Ports& ports) = 0;
  virtual StepStatus Step(const StepContext& ctx) noexcept = 0;
  virtual void Finish() {}
  /// A source (sensor driver) is replaced by the log in replay modes and is not instantiated.
  virtual bool IsSource() const { return false; }
};

}  // namespace maploc::runtime
