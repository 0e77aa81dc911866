#pragma once
// Bounded mailboxes between the bus thread and a module (DESIGN §4). A mailbox holds raw encoded
// messages in preallocated slots; Pop() swaps the slot's buffer with the caller's, so buffers
// circulate and steady state allocates nothing (a buffer grows only when a bigger message
// arrives). Policies:
//   latest   : one slot; a new message overwrites an unread one (counted as dropped). For sensor
//              streams where only the newest sample matters.
//   fifo(N)  : N slots in arrival order; when full the incoming message is rejected (counted as
//              dropped), so what is delivered is a contiguous run (no reordering, no silent loss).
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

namespace maploc::runtime {

struct InputPolicy {
  enum class Kind { kLatest, kFifo };
  Kind kind = Kind::kLatest;
  int capacity = 1;  // slots [-]
  static InputPolicy Latest() { return {Kind::kLatest, 1}; }
  static InputPolicy Fifo(int n) { return {Kind::kFifo, n < 1 ? 1 : n}; }
  std::string Str() const { return kind == Kind::kLatest ? "latest" : "fifo(" + std::to_string(capacity) + ")"; }
};

/// Wakes an event-driven module's thread when any of its mailboxes receives a message.
class WakeSignal {
 public:
  void Notify() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      pending_ = true;
    }
    cv_.notify_one();
  }
  /// Waits until notified or until the steady-clock deadline; clears the flag. True if notified.
  bool WaitUntil(std::chrono::steady_clock::time_point deadline) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_until(lock, deadline, [this] { return pending_; });
    const bool was = pending_;
    pending_ = false;
    return was;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool pending_ = false;
};

class Mailbox {
 public:
  explicit Mailbox(InputPolicy policy) : policy_(policy), slots_(static_cast<size_t>(policy.capacity)) {}

  /// Bus side. Copies the bytes into a slot; returns false when a message was dropped.
  bool Push(const void* data, size_t size, int64_t recv_utime);
  /// Module side. Moves the oldest pending message into *buffer (swapping buffers); false if none.
  bool Pop(std::vector<uint8_t>* buffer, size_t* size, int64_t* recv_utime);
  size_t Pending() const {
    std::lock_guard<std::mutex> lock(mu_);
    return count_;
  }
  int64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  const InputPolicy& policy() const { return policy_; }
  void SetWake(WakeSignal* wake) { wake_ = wake; }

 private:
  struct Slot {
    std::vector<uint8_t> bytes;
    size_t size = 0;
    int64_t recv_utime = 0;
  };
  InputPolicy policy_;
  mutable std::mutex mu_;  // held only for a memcpy; never across a step
  std::vector<Slot> slots_;
  size_t head_ = 0;   // oldest
  size_t count_ = 0;  // pending
  std::atomic<int64_t> dropped_{0};
  WakeSignal* wake_ = nullptr;
};

}  // namespace maploc::runtime
