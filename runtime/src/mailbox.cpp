#include "maploc/runtime/mailbox.hpp"

#include <cstring>

namespace maploc::runtime {

bool Mailbox::Push(const void* data, size_t size, int64_t recv_utime) {
  bool kept = true;
  {
    std::lock_guard<std::mutex> lock(mu_);
    const size_t cap = slots_.size();
    size_t index;
    if (count_ < cap) {
      index = (head_ + count_) % cap;
      ++count_;
    } else if (policy_.kind == InputPolicy::Kind::kLatest) {
      index = head_;  // overwrite the unread one (cap == 1)
      kept = false;
    } else {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return false;  // fifo full: reject the newcomer, keep the run contiguous
    }
    Slot& s = slots_[index];
    if (s.bytes.size() < size) s.bytes.resize(size);  // grows only for a bigger message
    if (size > 0) std::memcpy(s.bytes.data(), data, size);
    s.size = size;
    s.recv_utime = recv_utime;
  }
  if (!kept) dropped_.fetch_add(1, std::memory_order_relaxed);
  if (wake_ != nullptr) wake_->Notify();
  return kept;
}

bool Mailbox::Pop(std::vector<uint8_t>* buffer, size_t* size, int64_t* recv_utime) {
  std::lock_guard<std::mutex> lock(mu_);
  if (count_ == 0) return false;
  Slot& s = slots_[head_];
  buffer->swap(s.bytes);
  *size = s.size;
  *recv_utime = s.recv_utime;
  head_ = (head_ + 1) % slots_.size();
  --count_;
  return true;
}

}  // namespace maploc::runtime
