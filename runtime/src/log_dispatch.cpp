#include "maploc/runtime/log_dispatch.hpp"

#include <algorithm>

namespace maploc::runtime {

int64_t LogDispatchStats::total_decode_errors() const {
  int64_t n = 0;
  for (const auto& [channel, count] : decode_errors) n += count;
  return n;
}

std::string LogDispatchStats::Summary() const {
  std::string s = "log " + path + ": " + std::to_string(events) + " events";
  if (corrupted > 0) s += ", " + std::to_string(corrupted) + " damaged stretch(es) skipped";
  if (truncated) s += ", truncated";
  const int64_t bad = total_decode_errors();
  if (bad > 0) {
    s += ", " + std::to_string(bad) + " decode error(s) (";
    bool first = true;
    for (const auto& [channel, count] : decode_errors) {
      if (count == 0) continue;
      s += (first ? "" : ", ") + channel + " " + std::to_string(count);
      first = false;
    }
    s += ")";
  }
  if (!first_problem.empty()) s += "; first problem: " + first_problem;
  return s;
}

LogDispatchStats LogDispatch::Run(const std::string& path) {
  LogReader reader(path);  // throws maploc::Error naming the path
  LogDispatchStats st;
  st.path = path;
  LogEvent ev;
  while (true) {
    const bool got = reader.Next(&ev);
    // The reader's problems come before the event it returns, so this keeps the file order.
    if (st.first_problem.empty() && !reader.first_problem().empty()) st.first_problem = reader.first_problem();
    if (!got) break;
    ++st.events;
    for (auto& h : any_) h(ev);
    const auto it = typed_.find(ev.channel);
    if (it == typed_.end()) continue;
    bool decoded = true;
    int bad_n = 0;
    for (auto& h : it->second) {
      const int n = h(ev);
      if (n < 0 || static_cast<size_t>(n) != ev.data.size()) {
        decoded = false;
        bad_n = n;
      }
    }
    if (decoded) {
      ++st.delivered;
      continue;
    }
    ++st.decode_errors[ev.channel];
    if (st.first_problem.empty()) {
      st.first_problem = "log " + path + ": event " + std::to_string(ev.eventnum) + " on " + ev.channel +
                         " at byte " + std::to_string(ev.file_offset) + " does not decode (" +
                         (bad_n < 0 ? std::string("the decoder rejects its ")
                                    : "the message ends after " + std::to_string(bad_n) + " of its ") +
                         std::to_string(ev.data.size()) + " bytes)";
    }
  }
  st.corrupted = reader.corrupted();
  st.truncated = reader.truncated();
  return st;
}

std::vector<std::string> LogChannels(const std::string& path) {
  std::vector<std::string> channels;
  LogDispatch log;
  log.OnAny([&](const LogEvent& ev) {
    if (std::find(channels.begin(), channels.end(), ev.channel) == channels.end()) channels.push_back(ev.channel);
  });
  log.Run(path);
  return channels;
}

}  // namespace maploc::runtime
