#include "maploc/runtime/bus_export.hpp"

#include <fmt/format.h>

#include "maploc/common/error.hpp"
#include "maploc/runtime/bus.hpp"

namespace maploc::runtime {

BusExportParams BusExportParams::Read(const ConfigNode& c, const std::string& bus_url) {
  BusExportParams p;
  p.url = c.Get("url", p.url);
  p.channels = c.Get("channels", p.channels);
  p.queue = c.Get("queue", p.queue);
  const ConfigNode d = c.Child("decimate");
  for (const std::string& ch : d.Keys()) {
    const int n = d.Get(ch, 1);
    if (n < 1) throw Error(d.Where(ch) + ": expected >= 1 (export every N-th message), got " + std::to_string(n));
    p.decimate[ch] = n;
  }
  if (p.queue < 1) throw Error(c.Where("queue") + ": expected >= 1 [messages], got " + std::to_string(p.queue));
  if (!p.enabled()) return p;
  if (p.url == bus_url)
    throw Error(c.Where("url") + ": '" + p.url + "' is the bus itself (bus.url): export to another URL");
  for (const std::string& re : p.channels) {
    try {
      std::regex test(re);
    } catch (const std::regex_error& e) {
      throw Error(c.Where("channels") + ": '" + re + "' is not a valid regular expression: " + e.what());
    }
  }
  return p;
}

namespace {
std::string JoinAlternatives(const std::vector<std::string>& res) {
  std::string all;
  for (const auto& re : res) all += (all.empty() ? "(" : "|(") + re + ")";
  return all.empty() ? std::string("(?!)") : all;  // no channel: matches nothing
}
}  // namespace

BusExport::BusExport(const BusExportParams& p)
    : p_(p), out_(std::make_unique<Bus>(p.url)), match_(JoinAlternatives(p.channels)),
      slots_(static_cast<size_t>(p.queue)) {
  for (const auto& [ch, n] : p_.decimate) decimate_seen_[ch] = 0;
}

BusExport::~BusExport() { Stop(); }

void BusExport::Start(Bus* bus) {
  // One subscription for everything; the decision per channel is cached (the only allocation is
  // the first message of a new channel name).
  auto decision = std::make_shared<std::map<std::string, bool>>();
  bus->Subscribe(".*", [this, decision](const std::string& ch, const uint8_t* d, size_t n, int64_t) {
    auto it = decision->find(ch);
    if (it == decision->end())
      it = decision->emplace(ch, decimate_seen_.count(ch) > 0 || std::regex_match(ch, match_)).first;
    if (it->second) OnMessage(ch, d, n);
  });
  thread_ = std::thread([this] { Loop(); });
}

void BusExport::OnMessage(const std::string& channel, const uint8_t* data, size_t size) {
  matched_.fetch_add(1, std::memory_order_relaxed);
  auto dec = p_.decimate.find(channel);
  if (dec != p_.decimate.end() && (decimate_seen_[channel]++ % dec->second) != 0) {
    decimated_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (count_ == slots_.size()) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    Slot& s = slots_[(head_ + count_) % slots_.size()];
    s.channel.assign(channel);  // reuses the slot's capacity
    if (s.bytes.size() < size) s.bytes.resize(size);
    std::copy(data, data + size, s.bytes.begin());
    s.size = size;
    ++count_;
  }
  cv_.notify_one();
}

void BusExport::Loop() {
  Slot mine;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [this] { return stop_ || count_ > 0; });
      if (count_ == 0) return;  // stopping and nothing left
      Slot& s = slots_[head_];
      std::swap(mine.channel, s.channel);
      std::swap(mine.bytes, s.bytes);
      mine.size = s.size;
      head_ = (head_ + 1) % slots_.size();
      --count_;
    }
    if (out_->PublishRaw(mine.channel, mine.bytes.data(), mine.size) == 0)
      exported_.fetch_add(1, std::memory_order_relaxed);
    else
      errors_.fetch_add(1, std::memory_order_relaxed);
  }
}

void BusExport::Stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_one();
  if (thread_.joinable()) thread_.join();
}

BusExportCounts BusExport::counts() const {
  BusExportCounts c;
  c.matched = matched_.load();
  c.decimated = decimated_.load();
  c.exported = exported_.load();
  c.dropped = dropped_.load();
  c.errors = errors_.load();
  return c;
}

std::string BusExport::Summary() const {
  const BusExportCounts c = counts();
  return fmt::format("export {}: {} messages matched, {} exported, {} decimated, {} dropped (queue full), {} errors\n",
                     p_.url, c.matched, c.exported, c.decimated, c.dropped, c.errors);
}

}  // namespace maploc::runtime
