// Matcher: eqs. (1)-(5) on synthetic databases with 1 and 6 cameras.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "maploc/placerec/l1.hpp"
#include "maploc/placerec/matcher.hpp"

using namespace maploc::placerec;

namespace {

struct Fixture {
  PlaceDatabase db;
  std::mt19937 rng{99};
  Fixture(int cameras, int nodes) : db(cameras, DirdParams()) {
    std::uniform_int_distribution<int> u(60, 140);
    std::vector<uint8_t> d(static_cast<size_t>(cameras) * db.descriptor_bytes());
    for (int k = 0; k < nodes; ++k) {
      for (auto& v : d) v = uint8_t(u(rng));
      PlaceNode n;
      n.id = k;
      n.x = k;
      db.Add(n, d.data());
    }
    // Random bytes uniform in 60..140 differ by 27 on average: d ~ 92k between nodes; the
    // queries below carry noise of +-8, d ~ 14k. d0 = 50k separates them.
    for (auto& l : db.logistic()) {
      l.d0 = 50000;
      l.alpha = 1.0 / 5000;
    }
  }
  // Node k seen again with per-byte noise of +-amp.
  std::vector<uint8_t> Query(int k, int amp) {
    std::uniform_int_distribution<int> n(-amp, amp);
    std::vector<uint8_t> q(db.NodeDescriptors(k), db.NodeDescriptors(k) + db.num_cameras() * db.descriptor_bytes());
    for (auto& v : q) v = uint8_t(std::min(255, std::max(0, int(v) + n(rng))));
    return q;
  }
};

}  // namespace

TEST_CASE("Matcher score is the normalised sum of per-camera logistics", "[placerec][matcher]") {
  Fixture f(6, 5);
  f.db.logistic()[2].weight = 0;  // e.g. the upward camera switched off
  f.db.logistic()[4].d0 = 40000;
  PlaceMatcher m(f.db, MatcherParams());
  const auto q = f.Query(3, 10);
  std::vector<double> s(5);
  m.Score(q.data(), 0, 5, s.data());
  for (int k = 0; k < 5; ++k) {
    double p = 0, w = 0;
    for (int c = 0; c < 6; ++c) {
      const auto& l = f.db.logistic()[c];
      const double d = L1DistanceScalar(q.data() + c * 3456, f.db.Descriptor(k, c), 3456);
      p += l.weight * (1 - 1 / (1 + std::exp(-l.alpha * (d - l.d0))));  // eq. (3) as printed
      w += l.weight;
    }
    CHECK(s[k] == Approx(p / w).margin(1e-5));
  }
}

TEST_CASE("Window and global search agree when the window covers the database", "[placerec][matcher]") {
  for (int cameras : {1, 6}) {
    Fixture f(cameras, 40);
    MatcherParams p;
    p.window_size = 200;
    PlaceMatcher windowed(f.db, p);
    PlaceMatcher reference(f.db, p);
    for (int t = 0; t < 30; ++t) {
      const auto q = f.Query((7 * t) % 40, 8);  // jumps around: the window must still find it
      const MatchResult w = windowed.Match(q.data());
      const MatchResult g = reference.SearchGlobal(q.data());
      INFO("cameras " << cameras << " t " << t);
      REQUIRE(w.node == g.node);
      REQUIRE(w.probability == g.probability);
      REQUIRE(w.top.size() == g.top.size());
      for (size_t i = 0; i < w.top.size(); ++i) REQUIRE(w.top[i].node == g.top[i].node);
      CHECK(w.node == (7 * t) % 40);
      if (t > 0) CHECK_FALSE(w.global);  // tracking: the window (covering everything) was used
    }
  }
}

TEST_CASE("Matcher tracks a traversal with the window and re-localises after a jump", "[placerec][matcher]") {
  for (int cameras : {1, 6}) {
    Fixture f(cameras, 300);
    MatcherParams p;
    p.window_size = 10;
    p.global_every = 25;
    PlaceMatcher m(f.db, p);
    int windowed = 0;
    for (int t = 0; t < 100; ++t) {
      const int truth = t < 50 ? 20 + t : 200 + t;  // kidnapped at t = 50
      const auto q = f.Query(truth, 8);
      const MatchResult r = m.Match(q.data());
      INFO("cameras " << cameras << " t " << t);
      CHECK(r.node == truth);
      CHECK(r.confident);
      if (!r.global) {
        ++windowed;
        CHECK(r.num_compared <= p.window_size + 1);
      }
    }
    CHECK(windowed > 80);  // global only at start, every 25 frames and at the jump
  }
}

TEST_CASE("Matcher flags a query from nowhere as not confident", "[placerec][matcher]") {
  Fixture f(6, 50);
  PlaceMatcher m(f.db, MatcherParams());
  std::mt19937 rng(12345);  // a different random place
  std::uniform_int_distribution<int> u(60, 140);
  std::vector<uint8_t> q(6 * 3456);
  for (auto& v : q) v = uint8_t(u(rng));
  const MatchResult r = m.Match(q.data());
  CHECK(r.global);
  CHECK_FALSE(r.confident);
  CHECK(r.probability < 0.01);
  CHECK_FALSE(m.tracking());
  CHECK(r.num_compared == 50);
}

TEST_CASE("Sequence score resolves a perceptually aliased node", "[placerec][matcher]") {
  // Node 5 looks exactly like node 40 (aliasing). Arriving at 40 along 36..39, the single-frame
  // score ties (the lower index wins), the sequence score follows the traversal.
  for (int cameras : {1, 6}) {
    Fixture f(cameras, 60);
    const size_t bytes = static_cast<size_t>(cameras) * 3456;
    PlaceDatabase aliased(cameras, DirdParams());
    for (size_t k = 0; k < f.db.size(); ++k) aliased.Add(f.db.node(k), f.db.NodeDescriptors(k == 5 ? 40 : k));
    aliased.logistic() = f.db.logistic();
    MatcherParams p;
    p.sequence_length = 5;
    p.sequence_speeds = {1.0};
    p.global_every = 1;  // a global search every frame: no help from the window
    PlaceMatcher seq(aliased, p);
    PlaceMatcher single(aliased, MatcherParams());
    MatchResult r;
    for (int t = 36; t <= 40; ++t) {
      const std::vector<uint8_t> q(aliased.NodeDescriptors(t), aliased.NodeDescriptors(t) + bytes);
      r = seq.Match(q.data());
      if (t == 40) {
        const MatchResult s = single.SearchGlobal(q.data());
        CHECK(s.node == 5);  // tie, lower index
        CHECK(s.confidence == Approx(0.0).margin(1e-6));
      }
    }
    CHECK(r.node == 40);
    CHECK(r.global);
    CHECK(r.confidence > 0.5);  // the alias scores 1 now and ~0 for the 4 earlier frames
  }
}

TEST_CASE("A steep fitted logistic still ranks far queries by distance", "[placerec][matcher]") {
  // alpha (d - d0) ~ 125 for the right node and ~400 for the others: every probability is below
  // float's range (e^-87), yet the nearest node must win (a float implementation ties at 0).
  Fixture f(1, 20);
  f.db.logistic()[0].d0 = 10000;
  f.db.logistic()[0].alpha = 0.005;
  PlaceMatcher m(f.db, MatcherParams());
  const auto q = f.Query(13, 20);
  const MatchResult r = m.SearchGlobal(q.data());
  CHECK(r.node == 13);
  CHECK(r.probability > 0.0);
  CHECK(r.probability < 1e-40);
  CHECK_FALSE(r.confident);
}
