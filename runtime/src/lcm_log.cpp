#include "maploc/runtime/lcm_log.hpp"

#include <cerrno>
#include <cstring>

#include "maploc/common/error.hpp"

namespace maploc::runtime {

namespace {
constexpr uint32_t kSync = 0xEDA1DA01u;
constexpr int64_t kHeaderBytes = 28;
constexpr int32_t kMaxChannelBytes = 256;        // LCM allows 63; be lenient with other writers
constexpr int64_t kMaxDataBytes = int64_t{1} << 28;  // LCM_MAX_MESSAGE_SIZE

uint32_t Be32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3];
}
int64_t Be64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | p[i];
  return static_cast<int64_t>(v);
}
void PutBe32(uint8_t* p, uint32_t v) {
  for (int i = 3; i >= 0; --i, v >>= 8) p[i] = static_cast<uint8_t>(v & 0xff);
}
void PutBe64(uint8_t* p, uint64_t v) {
  for (int i = 7; i >= 0; --i, v >>= 8) p[i] = static_cast<uint8_t>(v & 0xff);
}

/// Offset of the next sync word at or after `from`, or -1.
int64_t FindSync(std::FILE* f, int64_t from, int64_t size) {
  uint8_t buf[1 << 16];
  int64_t pos = from;
  while (pos + 4 <= size) {
    std::fseek(f, pos, SEEK_SET);
    const size_t n = std::fread(buf, 1, sizeof(buf), f);
    if (n < 4) return -1;
    for (size_t i = 0; i + 4 <= n; ++i)
      if (Be32(buf + i) == kSync) return pos + static_cast<int64_t>(i);
    pos += static_cast<int64_t>(n) - 3;
  }
  return -1;
}
}  // namespace

LogReader::LogReader(const std::string& path) : path_(path) {
  f_ = std::fopen(path.c_str(), "rb");
  if (f_ == nullptr) throw Error("log " + path + " cannot be opened: " + std::strerror(errno));
  std::fseek(f_, 0, SEEK_END);
  file_size_ = std::ftell(f_);
  std::fseek(f_, 0, SEEK_SET);
  if (file_size_ == 0) {
    std::fclose(f_);
    throw Error("log " + path + " is empty");
  }
  uint8_t head[4] = {0, 0, 0, 0};
  if (std::fread(head, 1, 4, f_) < 4 || Be32(head) != kSync) {
    std::fclose(f_);
    throw Error("log " + path + " is not an LCM log (no sync word 0xEDA1DA01 at byte 0)");
  }
  std::fseek(f_, 0, SEEK_SET);
}

LogReader::~LogReader() {
  if (f_ != nullptr) std::fclose(f_);
}

void LogReader::Rewind() {
  offset_ = 0;
  std::fseek(f_, 0, SEEK_SET);
}

void LogReader::Problem(const std::string& what) {
  if (first_problem_.empty()) first_problem_ = "log " + path_ + ": " + what;
}

bool LogReader::Next(LogEvent* ev) {
  while (offset_ < file_size_) {
    const int64_t start = offset_;
    auto skip_damaged = [&](const std::string& why) {
      ++corrupted_;
      Problem("damaged event at byte " + std::to_string(start) + " (" + why + "), skipped");
      const int64_t next = FindSync(f_, start + 1, file_size_);
      offset_ = next < 0 ? file_size_ : next;
    };
    uint8_t h[kHeaderBytes];
    std::fseek(f_, start, SEEK_SET);
    const size_t got = std::fread(h, 1, kHeaderBytes, f_);
    if (static_cast<int64_t>(got) < kHeaderBytes) {
      if (got >= 4 && Be32(h) == kSync) {
        truncated_ = true;
        Problem("truncated: event header at byte " + std::to_string(start) + " is cut short (file ends at " +
                std::to_string(file_size_) + ")");
        offset_ = file_size_;
        return false;
      }
      skip_damaged("trailing bytes");
      continue;
    }
    if (Be32(h) != kSync) {
      skip_damaged("no sync word");
      continue;
    }
    const int64_t eventnum = Be64(h + 4);
    const int64_t timestamp = Be64(h + 12);
    const int32_t chlen = static_cast<int32_t>(Be32(h + 20));
    const int32_t datalen = static_cast<int32_t>(Be32(h + 24));
    if (chlen <= 0 || chlen > kMaxChannelBytes || datalen < 0 || datalen > kMaxDataBytes) {
      skip_damaged("implausible channel/data length " + std::to_string(chlen) + "/" + std::to_string(datalen));
      continue;
    }
    const int64_t end = start + kHeaderBytes + chlen + datalen;
    if (end > file_size_) {
      // Either the last event was cut off, or the lengths are damaged and another event follows.
      if (FindSync(f_, start + 4, file_size_) < 0) {
        truncated_ = true;
        Problem("truncated: event " + std::to_string(events_) + " at byte " + std::to_string(start) + " needs " +
                std::to_string(end - start) + " bytes, only " + std::to_string(file_size_ - start) + " left");
        offset_ = file_size_;
        return false;
      }
      skip_damaged("lengths run past the end of the file");
      continue;
    }
    ev->channel.resize(static_cast<size_t>(chlen));
    std::fseek(f_, start + kHeaderBytes, SEEK_SET);
    bool ok = std::fread(&ev->channel[0], 1, static_cast<size_t>(chlen), f_) == static_cast<size_t>(chlen);
    for (char c : ev->channel) ok = ok && c >= 0x21 && c <= 0x7e;
    if (!ok) {
      skip_damaged("channel name is not printable");
      continue;
    }
    ev->data.resize(static_cast<size_t>(datalen));
    if (datalen > 0 && std::fread(ev->data.data(), 1, static_cast<size_t>(datalen), f_) != static_cast<size_t>(datalen)) {
      skip_damaged("read error");
      continue;
    }
    ev->eventnum = eventnum;
    ev->timestamp_us = timestamp;
    ev->file_offset = start;
    offset_ = end;
    ++events_;
    return true;
  }
  return false;
}

LogWriter::LogWriter(const std::string& path) : path_(path) {
  f_ = std::fopen(path.c_str(), "wb");
  if (f_ == nullptr) throw Error("log " + path + " cannot be written: " + std::strerror(errno));
}

LogWriter::~LogWriter() {
  if (f_ != nullptr) std::fclose(f_);
}

void LogWriter::Write(int64_t timestamp_us, const std::string& channel, const void* data, size_t size) {
  uint8_t h[kHeaderBytes];
  PutBe32(h, kSync);
  PutBe64(h + 4, static_cast<uint64_t>(next_eventnum_++));
  PutBe64(h + 12, static_cast<uint64_t>(timestamp_us));
  PutBe32(h + 20, static_cast<uint32_t>(channel.size()));
  PutBe32(h + 24, static_cast<uint32_t>(size));
  std::fwrite(h, 1, sizeof(h), f_);
  std::fwrite(channel.data(), 1, channel.size(), f_);
  if (size > 0) std::fwrite(data, 1, size, f_);
}

void LogWriter::Flush() { std::fflush(f_); }

}  // namespace maploc::runtime
