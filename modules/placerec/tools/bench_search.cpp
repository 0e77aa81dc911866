// Global search: exact scan vs compressed (coarse pass over compact codes, exact eq. (4) on the
// best K), the streaming-read floor, and the compressed search's accuracy on real descriptors.
#include "bench_search.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "maploc/common/error.hpp"
#include "maploc/common/stopwatch.hpp"
#include "maploc/common/time.hpp"
#include "maploc/placerec/l1.hpp"
#include "maploc/placerec/logistic_fit.hpp"

namespace maploc::placerec {
namespace {

constexpr size_t kNodesPerFrame = 4;  // synthetic nodes between two source frames

void Blend(const std::vector<uint8_t>& src, int B, size_t k, int c, uint64_t noise_seed, uint8_t* out) {
  const size_t n_src = src.size() / static_cast<size_t>(B);
  // Each place (kNodesPerFrame nodes) gets its own tuple of source frames, one per camera, so that
  // two places of a large database rarely share all of them (a repeating pattern would make
  // hundreds of near-identical nodes).
  uint64_t h = (k / kNodesPerFrame) * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(c) * 0xC2B2AE3D27D4EB4Full + 1;
  h ^= h >> 29;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 32;
  const size_t r = static_cast<size_t>(h % n_src), r2 = (r + 1) % n_src;
  const float t = static_cast<float>(k % kNodesPerFrame) / kNodesPerFrame;
  const uint8_t* a = &src[r * B];
  const uint8_t* b = &src[r2 * B];
  uint64_t s = noise_seed * 0x9E3779B97F4A7C15ull + 1;
  for (int i = 0; i < B; ++i) {
    int noise = 0;
    if (noise_seed != 0) {
      s ^= s << 13;
      s ^= s >> 7;
      s ^= s << 17;
      noise = static_cast<int>((s >> 24) % 9) - 4;
    }
    const int v = static_cast<int>(std::lround((1 - t) * a[i] + t * b[i])) + noise;
    out[i] = static_cast<uint8_t>(std::clamp(v, 0, 255));
  }
}

double StreamCpuMs(const PlaceDatabase& db, int repeats, uint64_t* sink) {
  const size_t bytes = db.size() * db.num_cameras() * static_cast<size_t>(db.descriptor_bytes());
  const std::vector<uint8_t> zeros(static_cast<size_t>(db.descriptor_bytes()), 0);
  return MedianCpuMs(repeats, [&](int) {
    uint64_t s = 0;
    for (size_t off = 0; off < bytes; off += zeros.size())
      s += L1Distance(db.NodeDescriptors(0) + off, zeros.data(), zeros.size());
    *sink += s;
  });
}

std::vector<double> NegL1(const std::vector<uint8_t>& qd, const std::vector<uint8_t>& rd, size_t B) {
  const size_t nq = qd.size() / B, nr = rd.size() / B;
  std::vector<double> s(nq * nr);
  for (size_t q = 0; q < nq; ++q)
    for (size_t r = 0; r < nr; ++r) s[q * nr + r] = -double(L1Distance(&qd[q * B], &rd[r * B], B));
  return s;
}

}  // namespace

double MedianCpuMs(int repeats, const std::function<void(int)>& fn, double* wall_ms, std::vector<double>* all_cpu_ms) {
  std::vector<double> t, w;
  for (int i = 0; i < repeats; ++i) {
    const double c0 = ThreadCpuNowMs();
    Stopwatch sw;
    fn(i);
    w.push_back(sw.ElapsedMs());
    t.push_back(ThreadCpuNowMs() - c0);
  }
  if (wall_ms) *wall_ms = Percentile(w, 50);
  if (all_cpu_ms) *all_cpu_ms = t;
  return Percentile(t, 50);
}

PlaceDatabase RealDerivedDatabase(const std::vector<uint8_t>& src, int B, size_t nodes, int cameras,
                                  const CompactCodeParams* codes) {
  DirdParams dp;
  PlaceDatabase db(cameras, dp);
  if (db.descriptor_bytes() != B) throw Error("real-derived database: descriptors of " + std::to_string(B) + " B, the default DIRD has " +
                                              std::to_string(db.descriptor_bytes()));
  db.Reserve(nodes);
  std::vector<uint8_t> d(static_cast<size_t>(cameras) * B);
  for (size_t k = 0; k < nodes; ++k) {
    for (int c = 0; c < cameras; ++c) Blend(src, B, k, c, k * 64 + c + 1, &d[static_cast<size_t>(c) * B]);
    PlaceNode n;
    n.id = static_cast<int32_t>(k);
    n.source_frame = static_cast<int32_t>(k);
    n.x = 2.0 * k;
    db.Add(n, d.data());
  }
  if (codes) db.BuildCodes(*codes);
  return db;
}

std::vector<uint8_t> RealDerivedQuery(const std::vector<uint8_t>& src, int B, size_t k, int cameras) {
  std::vector<uint8_t> q(static_cast<size_t>(cameras) * B);
  for (int c = 0; c < cameras; ++c) Blend(src, B, k, c, 0, &q[static_cast<size_t>(c) * B]);
  return q;
}

size_t RealDerivedPlace(size_t k) { return k / kNodesPerFrame; }

GlobalTiming TimeGlobalSearch(const PlaceDatabase& db, const std::vector<std::vector<uint8_t>>& queries,
                              const std::vector<size_t>& truth, const MatcherParams& mp, int exact_repeats, int compressed_repeats) {
  GlobalTiming t;
  t.nodes = db.size();
  PlaceMatcher m(db, mp);
  const size_t nq = queries.size();
  std::vector<int> exact_best(nq);
  int sink = 0;
  size_t in_k = 0, same = 0, exact_place = 0, compressed_place = 0;
  std::vector<uint32_t> cand;
  cand.reserve(static_cast<size_t>(mp.global_coarse_k));
  for (size_t i = 0; i < nq; ++i) {  // accuracy first (also warms the code pages)
    exact_best[i] = m.SearchGlobalExact(queries[i].data()).node;
    m.CoarseCandidates(queries[i].data(), static_cast<size_t>(mp.global_coarse_k), &cand);
    in_k += std::find(cand.begin(), cand.end(), static_cast<uint32_t>(exact_best[i])) != cand.end() ? 1 : 0;
    const int fast = m.SearchGlobal(queries[i].data()).node;
    same += fast == exact_best[i] ? 1 : 0;
    exact_place += RealDerivedPlace(static_cast<size_t>(exact_best[i])) == RealDerivedPlace(truth[i]) ? 1 : 0;
    compressed_place += RealDerivedPlace(static_cast<size_t>(fast)) == RealDerivedPlace(truth[i]) ? 1 : 0;
  }
  t.exact_place = static_cast<double>(exact_place) / nq;
  t.compressed_place = static_cast<double>(compressed_place) / nq;
  t.recall_in_k = static_cast<double>(in_k) / nq;
  t.same_best = static_cast<double>(same) / nq;
  t.exact_ms = MedianCpuMs(exact_repeats, [&](int i) { sink += m.SearchGlobalExact(queries[i % nq].data()).node; },
                           &t.exact_wall_ms);
  t.global_ms = MedianCpuMs(compressed_repeats, [&](int i) { sink += m.SearchGlobal(queries[i % nq].data()).node; },
                            &t.global_wall_ms);
  t.coarse_ms = MedianCpuMs(compressed_repeats, [&](int i) {
    m.CoarseCandidates(queries[i % nq].data(), static_cast<size_t>(mp.global_coarse_k), &cand);
    sink += static_cast<int>(cand[0]);
  });
  std::vector<uint8_t> code(static_cast<size_t>(db.codes().code_bytes()));
  t.encode_ms = MedianCpuMs(compressed_repeats, [&](int i) {
    db.codes().Encode(queries[i % nq].data(), code.data());
    sink += code[0];
  });
  uint64_t sink2 = 0;
  t.stream_ms = StreamCpuMs(db, exact_repeats, &sink2);
  if (sink == -12345 || sink2 == 1) std::printf(" ");
  return t;
}

VprMetrics RatioScore(const std::vector<double>& neg_dist, int nq, int nr, int exclusion, const VprGroundTruth& gt) {
  std::vector<double> s(neg_dist.size());
  for (int q = 0; q < nq; ++q) {
    const double* row = &neg_dist[size_t(q) * nr];
    const int best = static_cast<int>(std::max_element(row, row + nr) - row);
    double rival = -1e300;
    for (int r = 0; r < nr; ++r)
      if (std::abs(r - best) > exclusion) rival = std::max(rival, row[r]);
    const double ratio = rival > -1e300 && rival < 0 ? 1.0 - row[best] / rival : 0.0;  // row = -d
    // Keep the ranking of the row (for Recall@N) and put the distinctiveness on top of it.
    for (int r = 0; r < nr; ++r) s[size_t(q) * nr + r] = r == best ? 1.0 + ratio : row[r] / (1.0 + std::fabs(row[r]));
  }
  return EvaluateScoreMatrix(s, nq, nr, gt);
}

SeqOutcome RunSequential(const DirdParams& dp, const std::vector<uint8_t>& qd, const std::vector<uint8_t>& rd,
                         const MatcherParams& mp, const VprGroundTruth& gt, const CompactCodeParams& codes) {
  SeqOutcome out;
  PlaceDatabase db(1, dp);
  const size_t B = static_cast<size_t>(db.descriptor_bytes());
  const int nr = static_cast<int>(rd.size() / B), nq = static_cast<int>(qd.size() / B);
  for (int r = 0; r < nr; ++r) {
    PlaceNode n;
    n.id = r;
    n.source_frame = r;
    n.x = r;
    db.Add(n, &rd[size_t(r) * B]);
  }
  std::vector<double> fd;
  std::vector<int> fy;
  for (int i = 0; i < nr; ++i)
    for (int j = i + 1; j < nr; ++j) {
      fd.push_back(L1Distance(&rd[size_t(i) * B], &rd[size_t(j) * B], B));
      fy.push_back(j - i <= 2 ? 1 : 0);
    }
  out.fit = FitLogistic(fd, fy);
  db.logistic()[0].d0 = out.fit.d0;
  db.logistic()[0].alpha = out.fit.alpha;
  if (mp.global_coarse_k > 0) db.BuildCodes(codes);  // fitted on the references alone
  PlaceMatcher matcher(db, mp);
  std::vector<std::vector<int>> ranked;
  std::vector<double> ratio, prob;
  for (int q = 0; q < nq; ++q) {
    const MatchResult m = matcher.Match(&qd[size_t(q) * B]);
    std::vector<int> ids;
    for (const auto& c : m.top) ids.push_back(c.node);
    ranked.push_back(ids);
    ratio.push_back(m.distinctiveness);
    prob.push_back(m.probability);
    out.globals += m.global ? 1 : 0;
  }
  out.ratio = EvaluateMatches(ranked, ratio, gt);
  out.prob = EvaluateMatches(ranked, prob, gt);
  return out;
}

int FitSequenceLengthOnReference(const DirdParams& dp, const std::vector<uint8_t>& rd, const MatcherParams& mp,
                                 const CompactCodeParams& codes, const std::vector<int>& lengths, JsonObject* res) {
  const size_t B = static_cast<size_t>(DirdDescriptorBytes(dp));
  const size_t n = rd.size() / B;
  std::vector<uint8_t> even, odd;
  for (size_t i = 0; i < n; ++i) (i % 2 == 0 ? even : odd).insert((i % 2 == 0 ? even : odd).end(), &rd[i * B], &rd[i * B] + B);
  // Odd frame 2j + 1 lies between even nodes j and j + 1: correct within one node of that gap.
  VprGroundTruth gt(odd.size() / B);
  const int ne = static_cast<int>(even.size() / B);
  for (size_t j = 0; j < gt.size(); ++j)
    for (int k = static_cast<int>(j) - 1; k <= static_cast<int>(j) + 2; ++k)
      if (k >= 0 && k < ne) gt[j].push_back(k);
  std::printf("\nsequence length fitted on the reference traversal (even frames = database, odd = queries):\n");
  std::printf("%8s %8s %8s\n", "L", "AUC-PR", "R@1");
  int best = lengths.front();
  double best_auc = -1;
  for (int L : lengths) {
    MatcherParams p = mp;
    p.sequence_length = L;
    const SeqOutcome o = RunSequential(dp, odd, even, p, gt, codes);
    std::printf("%8d %8.3f %8.3f\n", L, o.ratio.auc_pr, o.ratio.recall1);
    if (o.ratio.auc_pr > best_auc + 1e-9) best_auc = o.ratio.auc_pr, best = L;
  }
  res->Add("seq_length_fitted_on_ref", best).Add("auc_pr_seq_ref_split", best_auc);
  return best;
}

void EvaluateCompressedSearch(const std::vector<uint8_t>& qd, const std::vector<uint8_t>& rd, int B,
                              const VprGroundTruth& gt, int exclusion, int default_k, const CompactCodeParams& cp,
                              JsonObject* res) {
  const int nq = static_cast<int>(qd.size() / B), nr = static_cast<int>(rd.size() / B);
  PlaceDatabase db(1, DirdParams());
  for (int r = 0; r < nr; ++r) {
    PlaceNode n;
    n.id = r;
    db.Add(n, &rd[size_t(r) * B]);
  }
  db.BuildCodes(cp);  // the reference traversal only
  const std::vector<double> exact = NegL1(qd, rd, static_cast<size_t>(B));
  const VprMetrics me = RatioScore(exact, nq, nr, exclusion, gt);
  std::printf("\ncompressed single-image search on the references' codes (%d dims, PCA of %d references) vs exact:\n",
              db.codes().dims(), db.codes().fit_samples());
  std::printf("%8s %14s %8s %8s %8s\n", "K", "exact best in K", "AUC-PR", "R@1", "R@5");
  std::printf("%8s %14s %8.3f %8.3f %8.3f\n", "exact", "-", me.auc_pr, me.recall1, me.recall5);
  std::vector<int> ks = {5, 10, 20, 50};
  if (std::find(ks.begin(), ks.end(), default_k) == ks.end()) ks.push_back(default_k);
  for (int k : ks) {
    MatcherParams mp;
    mp.global_coarse_k = k;
    PlaceMatcher m(db, mp);
    std::vector<double> s(exact.size());
    std::vector<uint32_t> cand;
    int in_k = 0;
    for (int q = 0; q < nq; ++q) {
      const double* row = &exact[size_t(q) * nr];
      const int best = static_cast<int>(std::max_element(row, row + nr) - row);
      m.CoarseCandidates(&qd[size_t(q) * B], static_cast<size_t>(std::min(k, nr)), &cand);
      // Nodes the coarse pass drops are never ranked: below every candidate, in index order.
      for (int r = 0; r < nr; ++r) s[size_t(q) * nr + r] = -1e9 - r;
      for (uint32_t r : cand) s[size_t(q) * nr + r] = row[r];
      in_k += std::find(cand.begin(), cand.end(), static_cast<uint32_t>(best)) != cand.end() ? 1 : 0;
    }
    const VprMetrics mc = RatioScore(s, nq, nr, exclusion, gt);
    std::printf("%8d %14.3f %8.3f %8.3f %8.3f\n", k, static_cast<double>(in_k) / nq, mc.auc_pr, mc.recall1, mc.recall5);
    const std::string key = k == default_k ? "" : "_k" + std::to_string(k);
    if (k == default_k || k == 10) {
      res->Add("auc_pr_single_compressed" + key, mc.auc_pr).Add("recall1_single_compressed" + key, mc.recall1);
      res->Add("exact_best_in_k_single" + key, static_cast<double>(in_k) / nq);
    }
  }
}

}  // namespace maploc::placerec
