// Compact codes and the compressed global search: real KITTI 06 frames (bundled), the database
// file with codes, version-1 files, and no allocation in the matcher's steady state. Own
// executable: it replaces the global operator new to count allocations.
#include <catch2/catch.hpp>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <new>
#include <random>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "maploc/camera/rig_standin.hpp"
#include "maploc/common/build_paths.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/kitti.hpp"
#include "maploc/placerec/dird.hpp"
#include "maploc/placerec/l1.hpp"
#include "maploc/placerec/matcher.hpp"

#include "maploc/testing/count_new.hpp"

using maploc::testing::g_allocs;
using maploc::testing::g_counting;

using namespace maploc::placerec;

namespace {

constexpr int kCameras = 6;

// The bundled KITTI 06 frames as a six-camera stand-in (the crops of data/rig_06, 128 x 96):
// node i = left image i (the database), query i = right image i (0.54 m to the right).
struct RealRig {
  std::vector<uint8_t> db_desc, query_desc;  // frames x cameras x B
  int B = 0;
  size_t frames = 0;
  RealRig() {
    const auto seq = maploc::kitti::OpenSequence(std::string(MAPLOC_SOURCE_DIR) + "/data/kitti_06");
    DirdExtractor ex{DirdParams()};
    B = ex.descriptor_bytes();
    frames = seq.size();
    for (int eye = 0; eye < 2; ++eye)
      for (size_t f = 0; f < frames; ++f) {
        const cv::Mat img = cv::imread(eye == 0 ? seq.left_images[f] : seq.right_images[f], cv::IMREAD_GRAYSCALE);
        REQUIRE(!img.empty());
        const auto crops = maploc::camera::StandInCrops({img.cols, img.rows}, {128, 96}, kCameras);
        auto& out = eye == 0 ? db_desc : query_desc;
        for (const auto& c : crops) {
          cv::Mat small;
          cv::resize(img(cv::Rect(c.x0, c.y0, c.width, c.height)), small, cv::Size(128, 96), 0, 0, cv::INTER_AREA);
          const size_t at = out.size();
          out.resize(at + static_cast<size_t>(B));
          ex.Compute(small, cv::Mat(), &out[at]);
        }
      }
  }
  PlaceDatabase Database(bool codes) const {
    PlaceDatabase db(kCameras, DirdParams());
    for (size_t f = 0; f < frames; ++f) {
      PlaceNode n;
      n.id = static_cast<int32_t>(f);
      n.source_frame = static_cast<int32_t>(f);
      n.x = static_cast<double>(f);
      db.Add(n, &db_desc[f * kCameras * B]);
    }
    if (codes) db.BuildCodes(CompactCodeParams());
    return db;
  }
  const uint8_t* Query(size_t f) const { return &query_desc[f * kCameras * B]; }
};

const RealRig& Rig() {
  static const RealRig rig;
  return rig;
}

std::string ErrorOf(const std::string& bytes) {
  try {
    PlaceDatabase::Parse(bytes, "codes.pdb");
  } catch (const maploc::Error& e) {
    return e.what();
  }
  return "";
}

void SetChecksum(std::string* bytes) {
  const uint64_t sum = Fnv1a64(reinterpret_cast<const uint8_t*>(bytes->data()), bytes->size() - 8);
  std::memcpy(&(*bytes)[bytes->size() - 8], &sum, 8);
}

}  // namespace

TEST_CASE("Squared L2 of byte vectors: SIMD equals the plain loop", "[placerec][codes]") {
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> u(0, 255);
  for (size_t n : {size_t(0), size_t(1), size_t(15), size_t(16), size_t(17), size_t(384), size_t(1000)}) {
    std::vector<uint8_t> a(n), b(n);
    for (size_t i = 0; i < n; ++i) a[i] = uint8_t(u(rng)), b[i] = uint8_t(u(rng));
    CHECK(SquaredL2Distance(a.data(), b.data(), n) == SquaredL2DistanceScalar(a.data(), b.data(), n));
  }
  std::vector<uint8_t> z(384, 0), f(384, 255);  // the largest code distance
  CHECK(SquaredL2Distance(z.data(), f.data(), 384) == 384u * 255u * 255u);
  // The scan (AVX2 on a CPU that has it) gives the same sums, index in the low word.
  for (size_t len : {size_t(16), size_t(40), size_t(384)}) {
    const size_t n = 37;
    std::vector<uint8_t> q(len), rows(n * len);
    for (auto& v : q) v = uint8_t(u(rng));
    for (auto& v : rows) v = uint8_t(u(rng));
    std::vector<uint64_t> out(n);
    SquaredL2Rows(q.data(), rows.data(), len, n, out.data());
    for (size_t i = 0; i < n; ++i) {
      CHECK((out[i] & 0xffffffffu) == i);
      CHECK((out[i] >> 32) == SquaredL2DistanceScalar(q.data(), &rows[i * len], len));
    }
  }
}

TEST_CASE("Compact codes: a node's own descriptors encode to its stored code", "[placerec][codes]") {
  const PlaceDatabase db = Rig().Database(true);
  REQUIRE(db.has_codes());
  const CompactCodes& cc = db.codes();
  CHECK(cc.dims() == 64);
  CHECK(cc.code_bytes() == kCameras * 64);
  CHECK(cc.fit_samples() == static_cast<int>(db.size()));
  std::vector<uint8_t> code(static_cast<size_t>(cc.code_bytes()));
  for (size_t k = 0; k < db.size(); ++k) {
    cc.Encode(db.NodeDescriptors(k), code.data());
    REQUIRE(std::equal(code.begin(), code.end(), cc.NodeCode(k)));
  }
  // Fewer nodes than dims: the components past the (n - 1)-th carry no variance, their codes sit
  // at the centre for every node.
  for (size_t k = 0; k < db.size(); ++k)
    for (int c = 0; c < kCameras; ++c)
      for (int j = static_cast<int>(db.size()) - 1; j < cc.dims(); ++j)
        REQUIRE(cc.NodeCode(k)[c * cc.dims() + j] == CompactCodes::kQuantCenter);
}

TEST_CASE("Compressed global search returns the exact search's best node on real frames", "[placerec][codes]") {
  // 40 reference nodes fit the 64-dim PCA completely (39 components), so the code distance is the
  // squared L2 distance of the descriptors' projections on the reference span, quantised in steps
  // of sigma_1 / 24; the query's part outside the span adds the same to every node. What separates
  // it from eq. (4) is L1 vs L2, the sum over cameras before vs after the logistic, and rounding. The right-eye query's exact best must therefore
  // be among the few nodes nearest in code space: K = 4 (a tenth of the database) of the coarse pass.
  const RealRig& rig = Rig();
  const PlaceDatabase db = rig.Database(true);
  MatcherParams mp;
  mp.global_coarse_k = 4;
  const PlaceMatcher m(db, mp);
  std::vector<uint32_t> cand;
  for (size_t f = 0; f < rig.frames; ++f) {
    INFO("query frame " << f);
    const MatchResult exact = m.SearchGlobalExact(rig.Query(f));
    m.CoarseCandidates(rig.Query(f), 4, &cand);
    CHECK(std::find(cand.begin(), cand.end(), static_cast<uint32_t>(exact.node)) != cand.end());
    const MatchResult fast = m.SearchGlobal(rig.Query(f));
    CHECK(fast.global);
    CHECK(fast.node == exact.node);
    CHECK(fast.probability == exact.probability);
    CHECK(fast.num_compared == static_cast<int>(db.size()));
    // The same place: within one node of the query's frame (0.54 m lateral offset, ~1 m spacing).
    CHECK(std::abs(fast.node - static_cast<int>(f)) <= 1);
  }
}

TEST_CASE("Place database file with codes: round trip, version 1 still loads", "[placerec][codes][database]") {
  const PlaceDatabase db = Rig().Database(true);
  const std::string bytes = db.Serialise();
  const PlaceDatabase back = PlaceDatabase::Parse(bytes, "codes.pdb");
  REQUIRE(back.has_codes());
  CHECK(back.file_version() == PlaceDatabase::kVersion);
  CHECK(back.codes().dims() == db.codes().dims());
  CHECK(back.codes().step() == db.codes().step());
  CHECK(back.codes().fit_samples() == db.codes().fit_samples());
  for (size_t k = 0; k < db.size(); ++k)
    REQUIRE(std::equal(db.codes().NodeCode(k), db.codes().NodeCode(k) + db.codes().code_bytes(), back.codes().NodeCode(k)));
  CHECK(back.Serialise() == bytes);
  // The loaded codes encode a query as the fitted ones do.
  std::vector<uint8_t> c1(static_cast<size_t>(db.codes().code_bytes())), c2(c1.size());
  db.codes().Encode(Rig().Query(3), c1.data());
  back.codes().Encode(Rig().Query(3), c2.data());
  CHECK(c1 == c2);

  // Version 1: the same bytes without the has_codes byte and the codes.
  const PlaceDatabase plain = Rig().Database(false);
  std::string v2 = plain.Serialise();
  std::string v1 = v2.substr(0, v2.size() - 9) + v2.substr(v2.size() - 8);
  const uint32_t one = 1;
  std::memcpy(&v1[8], &one, 4);
  SetChecksum(&v1);
  const PlaceDatabase old = PlaceDatabase::Parse(v1, "old.pdb");
  CHECK(old.file_version() == 1);
  CHECK(!old.has_codes());
  REQUIRE(old.size() == plain.size());
  // Without codes the global search is the exact scan.
  const PlaceMatcher m(old, MatcherParams());
  const MatchResult g = m.SearchGlobal(Rig().Query(7)), e = m.SearchGlobalExact(Rig().Query(7));
  CHECK(g.node == e.node);
  CHECK(g.probability == e.probability);
}

TEST_CASE("Damaged code sections are refused with a clear error", "[placerec][codes][database]") {
  const std::string good = Rig().Database(true).Serialise();
  const PlaceDatabase plain = Rig().Database(false);
  const size_t flag_at = plain.Serialise().size() - 9;  // the has_codes byte
  REQUIRE(good[flag_at] == 1);
  for (size_t cut : {flag_at + 5, flag_at + 100, good.size() - 100}) {
    std::string t = good.substr(0, cut);
    const std::string e = ErrorOf(t);
    CHECK(e.find("codes.pdb") != std::string::npos);
    CHECK(e.find("truncated") != std::string::npos);
  }
  std::string bad = good;
  bad[flag_at] = 2;
  SetChecksum(&bad);
  CHECK(ErrorOf(bad).find("has_codes") != std::string::npos);
  bad = good;
  const uint32_t dims = 20;  // not a multiple of 16
  std::memcpy(&bad[flag_at + 1], &dims, 4);
  SetChecksum(&bad);
  CHECK(!ErrorOf(bad).empty());
  bad = good;
  bad[good.size() - 20] ^= 0x04;  // one bit in the codes
  CHECK(ErrorOf(bad).find("checksum") != std::string::npos);
}

TEST_CASE("Matching with the compressed global search does not allocate in steady state", "[placerec][codes]") {
  const RealRig& rig = Rig();
  const PlaceDatabase db = rig.Database(true);
  MatcherParams mp;
  mp.global_coarse_k = 8;
  mp.global_every = 1;  // a global search every frame
  mp.sequence_length = 3;
  mp.global_candidates = 5;
  PlaceMatcher m(db, mp);
  for (size_t f = 0; f < 3; ++f) m.Match(rig.Query(f));  // fills the sequence history
  g_allocs = 0;
  g_counting = true;
  int global = 0;
  for (size_t f = 3; f < rig.frames; ++f) global += m.Match(rig.Query(f)).global ? 1 : 0;
  g_counting = false;
  CHECK(g_allocs.load() == 0);
  CHECK(global == static_cast<int>(rig.frames) - 3);
}
