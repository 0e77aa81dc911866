#pragma once
// LCM log files (lcm-proj/lcm docs/content/log-file-format.md): a sequence of events, each a
// 28-byte big-endian header (sync 0xEDA1DA01, event number, timestamp [us], channel length,
// data length), the channel name and the message bytes. Our reader is written for damaged logs:
// an event whose header is implausible is skipped by scanning to the next sync word and counted,
// a log cut short is reported as truncated; neither crashes nor hangs. Files written here are
// read by lcm-logplayer and vice versa.
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace maploc::runtime {

struct LogEvent {
  int64_t eventnum = 0;
  int64_t timestamp_us = 0;  // receive time when recorded by lcm-logger; capture time from kitti2lcm
  std::string channel;
  std::vector<uint8_t> data;
  int64_t file_offset = 0;   // byte offset of the event's header
};

class LogReader {
 public:
  /// Throws maploc::Error when the file is missing, empty or does not start like an LCM log.
  explicit LogReader(const std::string& path);
  ~LogReader();
  LogReader(const LogReader&) = delete;
  LogReader& operator=(const LogReader&) = delete;

  /// The next well-formed event (false at the end of the file or when it is truncated).
  bool Next(LogEvent* ev);
  /// Back to the first event (counters are kept).
  void Rewind();

  const std::string& path() const { return path_; }
  int64_t file_size() const { return file_size_; }
  int64_t offset() const { return offset_; }
  int64_t events() const { return events_; }
  int64_t corrupted() const { return corrupted_; }  // damaged stretches skipped
  bool truncated() const { return truncated_; }
  /// One line describing the first problem ("" if none): where and what.
  const std::string& first_problem() const { return first_problem_; }

 private:
  void Problem(const std::string& what);
  std::string path_;
  std::FILE* f_ = nullptr;
  int64_t file_size_ = 0;
  int64_t offset_ = 0;
  int64_t events_ = 0;
  int64_t corrupted_ = 0;
  bool truncated_ = false;
  std::string first_problem_;
};

class LogWriter {
 public:
  /// Creates (truncates) the file; throws maploc::Error naming it when it cannot be written.
  explicit LogWriter(const std::string& path);
  ~LogWriter();
  LogWriter(const LogWriter&) = delete;
  LogWriter& operator=(const LogWriter&) = delete;
  void Write(int64_t timestamp_us, const std::string& channel, const void* data, size_t size);
  void Flush();
  int64_t events() const { return next_eventnum_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::FILE* f_ = nullptr;
  int64_t next_eventnum_ = 0;
};

}  // namespace maploc::runtime
