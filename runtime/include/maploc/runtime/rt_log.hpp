#pragma once
// Logging from real-time threads (DESIGN §4): a module's thread never formats or writes a log
// line. It copies a fixed-size record (a format string literal and up to three numbers) into a
// preallocated single-producer ring; the runtime's logging thread drains the rings and formats
// them through spdlog. A full ring drops the record and counts it.
#include <array>
#include <atomic>
#include <cstdint>
#include <string>

namespace maploc::runtime {

enum class LogLevel : uint8_t { kDebug, kInfo, kWarn, kError };

struct LogRecord {
  LogLevel level = LogLevel::kInfo;
  int64_t utime = 0;
  const char* format = "";  // printf-style with up to three %g (or %.Nf): must be a string literal
  double a = 0, b = 0, c = 0;
};

/// One producer (the module's thread), one consumer (the logging thread); lock-free.
class RtLog {
 public:
  static constexpr size_t kCapacity = 256;
  explicit RtLog(std::string source = "") : source_(std::move(source)) {}
  void Log(LogLevel level, int64_t utime, const char* format, double a = 0, double b = 0, double c = 0) {
    const size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) >= kCapacity) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    ring_[head % kCapacity] = LogRecord{level, utime, format, a, b, c};
    head_.store(head + 1, std::memory_order_release);
  }
  void Warn(int64_t utime, const char* format, double a = 0, double b = 0, double c = 0) {
    Log(LogLevel::kWarn, utime, format, a, b, c);
  }
  void Info(int64_t utime, const char* format, double a = 0, double b = 0, double c = 0) {
    Log(LogLevel::kInfo, utime, format, a, b, c);
  }
  /// Consumer side: pops one record; false when empty.
  bool Pop(LogRecord* out) {
    const size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return false;
    *out = ring_[tail % kCapacity];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }
  int64_t dropped() const { return dropped_.load(); }
  const std::string& source() const { return source_; }

 private:
  std::string source_;
  std::array<LogRecord, kCapacity> ring_{};
  std::atomic<size_t> head_{0};
  std::atomic<size_t> tail_{0};
  std::atomic<int64_t> dropped_{0};
};

/// Formats a record (logging thread only).
std::string FormatLogRecord(const LogRecord& r);

}  // namespace maploc::runtime
