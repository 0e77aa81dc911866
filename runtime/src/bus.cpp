#include "maploc/runtime/bus.hpp"

#include <lcm/lcm-cpp.hpp>

#include "maploc/common/error.hpp"

namespace maploc::runtime {

struct Bus::Sub {
  RawHandler handler;
  // A plain function, not a member function: LCM's pointer-to-member overload of subscribe()
  // (LCMMHUntypedSubscription::cb_func) is miscompiled by GCC 12.2 under
  // -fsanitize=address,undefined: the non-virtual branch of the member-pointer call reads the
  // handler object from a register that only the virtual branch sets (callee-saved garbage from
  // liblcm), so OnMessage ran with a bogus `this` and crashed. subscribeFunction() has no
  // member-pointer call and is equivalent.
  static void OnMessage(const lcm::ReceiveBuffer* rbuf, const std::string& channel, Sub* self) {
    self->handler(channel, static_cast<const uint8_t*>(rbuf->data), rbuf->data_size, rbuf->recv_utime);
  }
};

Bus::Bus(const std::string& url) : url_(url), lcm_(std::make_unique<lcm::LCM>(url)) {
  if (!lcm_->good()) {
    std::string hint;
    if (url.rfind("udpm://", 0) == 0)
      hint = " (no multicast route? try: ip link set lo multicast on; ip route add 224.0.0.0/4 dev lo)";
    throw Error("cannot open the LCM bus '" + url + "'" + hint);
  }
}

Bus::~Bus() = default;

int Bus::PublishRaw(const std::string& channel, const void* data, size_t size) {
  return lcm_->publish(channel, data, static_cast<unsigned int>(size));
}

void Bus::Subscribe(const std::string& channel_regex, RawHandler handler, int lcm_queue_capacity) {
  auto sub = std::make_unique<Sub>();
  sub->handler = std::move(handler);
  lcm::Subscription* s = lcm_->subscribeFunction(channel_regex, &Sub::OnMessage, sub.get());
  if (s != nullptr) s->setQueueCapacity(lcm_queue_capacity);
  subs_.push_back(std::move(sub));
}

int Bus::Handle(int timeout_ms) { return lcm_->handleTimeout(timeout_ms); }

}  // namespace maploc::runtime
