#pragma once
// Typed reading of an LCM log for the offline tools (`maploc eval`, `eval-run`, `landmarks
// eval`, ...): register a handler per channel and message type, then Run() reads the file once,
// in file order, with LogReader (damaged stretches skipped and counted, truncation reported) and
// decodes each event for its handlers. An event whose bytes do not decode to exactly its data
// size is a decode error: counted on its channel, its handler not called, the run goes on.
//
//   runtime::LogDispatch d;
//   d.On<ground_truth_t>("GROUND_TRUTH", [&](const ground_truth_t& m, const runtime::LogEvent& ev) {...});
//   d.OnAny([&](const runtime::LogEvent& ev) {...});      // every well-formed event, raw
//   const runtime::LogDispatchStats s = d.Run(path);      // throws maploc::Error: missing / not a log
//   if (!s.clean()) std::fprintf(stderr, "%s\n", s.Summary().c_str());
//
// Order per event: the OnAny handlers, then the channel's typed handlers, each in registration
// order. A handler may register no further handlers while Run() is going.
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <type_traits>
#include <unordered_map>
#include <utility>
#include <vector>

#include "maploc/runtime/lcm_log.hpp"

namespace maploc::runtime {

/// Decodes an LCM message from an event's bytes. Returns LCM's decode result: the number of
/// bytes consumed (== ev.data.size() when the event is well formed) or a negative value.
template <class Msg>
int DecodeEvent(const LogEvent& ev, Msg* msg) {
  return msg->decode(ev.data.data(), 0, static_cast<int>(ev.data.size()));
}

struct LogDispatchStats {
  std::string path;
  int64_t events = 0;     // well-formed events read, every channel
  int64_t delivered = 0;  // events decoded and handed to a typed handler
  std::map<std::string, int64_t> decode_errors;  // per channel: events whose bytes did not decode
  int64_t corrupted = 0;  // damaged stretches the reader skipped (LogReader::corrupted)
  bool truncated = false; // the file ends inside an event
  std::string first_problem;  // the first problem in file order ("" when clean): where and what

  int64_t total_decode_errors() const;
  bool clean() const { return corrupted == 0 && !truncated && total_decode_errors() == 0; }
  /// One line: "log P: N events, K damaged stretch(es) skipped, truncated, E decode error(s)
  /// (CH n, ...); first problem: ..." (only the parts that apply).
  std::string Summary() const;
};

class LogDispatch {
 public:
  /// `handler(const Msg&, const LogEvent&)` or `handler(const Msg&)` for every event on
  /// `channel` that decodes as Msg.
  template <class Msg, class F>
  LogDispatch& On(const std::string& channel, F&& handler) {
    auto typed = [h = std::forward<F>(handler)](const LogEvent& ev) mutable -> int {
      Msg m{};
      const int n = DecodeEvent(ev, &m);
      if (n < 0 || static_cast<size_t>(n) != ev.data.size()) return n;
      if constexpr (std::is_invocable_v<F&, const Msg&, const LogEvent&>) {
        h(static_cast<const Msg&>(m), ev);
      } else {
        h(static_cast<const Msg&>(m));
      }
      return n;
    };
    typed_[channel].push_back(std::move(typed));
    return *this;
  }

  /// `handler(const LogEvent&)` for every well-formed event, before its typed handlers.
  LogDispatch& OnAny(std::function<void(const LogEvent&)> handler) {
    any_.push_back(std::move(handler));
    return *this;
  }

  /// Reads the whole log. Throws maploc::Error naming the file when it is missing, empty or not
  /// an LCM log; damage inside the file is counted in the result, never thrown.
  LogDispatchStats Run(const std::string& path);

 private:
  // Decodes and, when the decode is exact, calls the handler; returns LCM's decode result.
  using Typed = std::function<int(const LogEvent&)>;
  std::unordered_map<std::string, std::vector<Typed>> typed_;
  std::vector<std::function<void(const LogEvent&)>> any_;
};

/// The channels a log holds, in order of first appearance (one pass, nothing decoded). Throws
/// maploc::Error naming the log when it cannot be read.
std::vector<std::string> LogChannels(const std::string& path);

}  // namespace maploc::runtime
