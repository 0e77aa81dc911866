#pragma once
// The bus: one lcm::LCM instance per process, raw bytes in and out (typed decode/encode happens
// in the ports, into persistent objects). Subscriptions deliver to handlers on the thread that
// calls Handle() (the runtime's bus thread, or the lockstep loop).
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "maploc/runtime/module.hpp"

namespace lcm {
class LCM;
}

namespace maploc::runtime {

constexpr const char* kDefaultLiveUrl = "udpm://239.255.76.67:7667?ttl=0";

class Bus : public Publisher {
 public:
  using RawHandler = std::function<void(const std::string& channel, const uint8_t* data, size_t size,
                                        int64_t recv_utime)>;
  /// Opens the LCM provider; throws maploc::Error with the URL and the likely cause.
  explicit Bus(const std::string& url);
  ~Bus() override;
  int PublishRaw(const std::string& channel, const void* data, size_t size) override;
  /// `channel_regex` is an LCM channel regex (".*" for all). LCM's own queue is sized large so
  /// that dropping is done (and counted) by our mailboxes, not silently by LCM.
  void Subscribe(const std::string& channel_regex, RawHandler handler, int lcm_queue_capacity = 1000);
  /// Dispatches at most one message; waits up to timeout_ms (0: poll). >0 handled, 0 none, <0 error.
  int Handle(int timeout_ms);
  const std::string& url() const { return url_; }

 private:
  struct Sub;
  std::string url_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::vector<std::unique_ptr<Sub>> subs_;
};

}  // namespace maploc::runtime
