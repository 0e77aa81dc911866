// Steady-state allocation check of the message path (DESIGN §4: Step does not allocate): an
// output encodes into its preallocated buffer, the mailbox copies into a slot, the input decodes
// into its persistent message. After a warm-up, a publish -> deliver -> take cycle of same-sized
// stereo frames must not call operator new at all. (LCM's own providers allocate internally;
// this covers what the runtime controls.)
#include <catch2/catch.hpp>

#include <atomic>
#include <cstdlib>
#include <new>

#include "maploc/runtime/module.hpp"
#include "maploc/stereo_frame_t.hpp"

#include "maploc/testing/count_new.hpp"

using maploc::testing::g_allocs;
using maploc::testing::g_counting;

namespace {
using namespace maploc::runtime;

/// Delivers published bytes straight to one input, as the bus thread would.
class Loopback : public Publisher {
 public:
  InputBase* input = nullptr;
  int PublishRaw(const std::string&, const void* data, size_t size) override {
    input->OnRaw(static_cast<const uint8_t*>(data), size, 0);
    return 0;
  }
};
}  // namespace

TEST_CASE("publish deliver take cycle does not allocate in steady state", "[alloc]") {
  for (InputPolicy policy : {InputPolicy::Latest(), InputPolicy::Fifo(4)}) {
    Ports ports("alloc");
    auto* in = ports.AddInput<maploc::stereo_frame_t>("CAMERA_STEREO", policy);
    auto* out = ports.AddOutput<maploc::stereo_frame_t>("CAMERA_STEREO");
    Loopback bus;
    bus.input = in;
    ManualClock clock(1000);
    ModuleTiming timing;
    timing.clock = &clock;
    out->Bind(&bus, &timing);
    auto& m = out->msg();
    m.left.width = m.right.width = 320;
    m.left.height = m.right.height = 240;
    m.left.size = m.right.size = 320 * 240;
    m.left.data.assign(320 * 240, 1);
    m.right.data.assign(320 * 240, 2);
    long sum = 0;
    bool ok = true;  // no Catch macros inside the counted loop: they may allocate themselves
    auto cycle = [&](int i) {
      m.utime = 1000 + i;
      m.left.data[static_cast<size_t>(i % 1000)] = static_cast<uint8_t>(i);
      ok = out->Publish() && ok;
      ok = in->Take() && ok;
      sum += in->msg().left.data[static_cast<size_t>(i % 1000)];
    };
    // Warm-up: each of the capacity + 1 circulating buffers (slots + the input's scratch) grows
    // to the message size once.
    const int warmup = policy.capacity + 1;
    for (int i = 0; i < warmup; ++i) cycle(i);
    g_allocs = 0;
    g_counting = true;
    for (int i = warmup; i < 200; ++i) cycle(i);
    g_counting = false;
    CHECK(ok);
    CHECK(g_allocs.load() == 0);
    CHECK(in->received() == 200);
    CHECK(in->seq_gaps() == 0);
    CHECK(sum > 0);
  }
}
