// `maploc bench placerec`: VPR-Bench protocol on a query/reference image pair of traversals
// (default: ../shared/data/vpr_corridor_vprbench), published descriptors' rows recomputed with
// the same AUC-PR code, a patch-normalised SAD baseline, and extraction / search timings.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <random>

#include <time.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bench_search.hpp"
#include "bench_util.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/result.hpp"
#include "maploc/common/stopwatch.hpp"
#include "maploc/common/time.hpp"
#include "maploc/placerec/dird.hpp"
#include "maploc/placerec/l1.hpp"
#include "maploc/placerec/logistic_fit.hpp"
#include "maploc/placerec/matcher.hpp"
#include "maploc/placerec/sad_baseline.hpp"
#include "vpr_eval.hpp"
#include "maploc/runtime/cli.hpp"

namespace fs = std::filesystem;

namespace maploc::placerec {
namespace {

struct BenchOptions {
  std::string data_dir;  // default for the three below
  std::string query_dir, ref_dir, gt_csv, scores_dir;
  std::string mode = "improved";
  float eps = DirdParams().norm_eps;
  std::string pooling = "sparse";
  int stride = DirdParams().dense_stride_px;
  int window = 10;            // sequential window w [nodes]
  int seq_length = 5;         // sequence score length [frames]
  // Paper A's policy by default: the reference-fitted logistic is not calibrated for another
  // traversal, so no absolute confidence trigger (a separate row shows the triggered variant).
  double min_probability = 0.0;
  double min_margin = 0.0;
  int global_every = MatcherParams().global_every;
  bool variants = true;
  int timing_repeats = 200;   // extraction repeats
  bool timing = true;
  bool scaling = false;
  int scaling_max = 100000;   // largest database of the scaling table [nodes]
  int large_nodes = 100000;   // second global search timing (real-derived database) [nodes], 0 = skip
  int coarse_k = MatcherParams().global_coarse_k;
  int seq_contrast = 0;       // sequence score: local contrast radius [nodes], 0 = off
  std::vector<double> seq_speeds = MatcherParams().sequence_speeds;
  bool fit_seq = false;       // sequence length fitted on the reference traversal (even/odd split)
  CompactCodeParams codes;
};

struct Row {
  std::string name, source;
  VprMetrics m;
};

// A fast deterministic byte generator for the random databases of the timing runs.
void FillRandom(uint8_t* p, size_t n, uint64_t seed) {
  uint64_t s = seed * 0x9E3779B97F4A7C15ull + 1;
  for (size_t i = 0; i < n; ++i) {
    s ^= s << 13;
    s ^= s >> 7;
    s ^= s << 17;
    p[i] = static_cast<uint8_t>(s >> 24);
  }
}

PlaceDatabase RandomDatabase(size_t nodes, int cameras) {
  PlaceDatabase db(cameras, DirdParams());
  db.Reserve(nodes);
  std::vector<uint8_t> d(static_cast<size_t>(cameras) * db.descriptor_bytes());
  for (size_t k = 0; k < nodes; ++k) {
    FillRandom(d.data(), d.size(), k + 1);
    PlaceNode n;
    n.id = static_cast<int32_t>(k);
    db.Add(n, d.data());
  }
  for (auto& l : db.logistic()) {
    l.d0 = 3456 * 60.0;  // random bytes differ by ~85 on average: every p is ~0, which costs the same
    l.alpha = 1.0 / 4000;
  }
  return db;
}

double g_last_wall_ms = 0;  // wall-clock median of the last MedianMs (includes preemption)

// Median thread-CPU time of fn() over `repeats` calls [ms]; the wall median goes to g_last_wall_ms.
template <typename F>
double MedianMs(int repeats, F&& fn, std::vector<double>* all = nullptr) {
  return MedianCpuMs(repeats, fn, &g_last_wall_ms, all);
}

// Streaming read of the descriptor array with the same instruction (psadbw against a zero
// vector held in cache): the memory-bandwidth floor of a global search on this machine.
double StreamMs(const PlaceDatabase& db, size_t nodes, int repeats, uint64_t* sink) {
  const size_t bytes = nodes * db.num_cameras() * static_cast<size_t>(db.descriptor_bytes());
  static std::vector<uint8_t> zeros;
  zeros.assign(static_cast<size_t>(db.descriptor_bytes()), 0);
  return MedianMs(repeats, [&](int) {
    uint64_t s = 0;
    for (size_t off = 0; off < bytes; off += zeros.size())
      s += L1Distance(db.NodeDescriptors(0) + off, zeros.data(), zeros.size());
    *sink += s;
  });
}

void PrintTable(std::vector<Row> rows) {
  std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.m.auc_pr > b.m.auc_pr; });
  std::printf("\n%-28s %8s %8s %8s %8s  %s\n", "technique", "AUC-PR", "R@1", "R@5", "R@10", "source");
  for (const auto& r : rows)
    std::printf("%-28s %8.3f %8.3f %8.3f %8.3f  %s\n", r.name.c_str(), r.m.auc_pr, r.m.recall1, r.m.recall5,
                r.m.recall10, r.source.c_str());
}

std::vector<uint8_t> DescribeAll(DirdExtractor* ex, const std::vector<cv::Mat>& images) {
  const size_t B = static_cast<size_t>(ex->descriptor_bytes());
  std::vector<uint8_t> d(images.size() * B);
  for (size_t i = 0; i < images.size(); ++i) ex->Compute(images[i], cv::Mat(), &d[i * B]);
  return d;
}

std::vector<double> NegL1Matrix(const std::vector<uint8_t>& qd, const std::vector<uint8_t>& rd, size_t B) {
  const size_t nq = qd.size() / B, nr = rd.size() / B;
  std::vector<double> s(nq * nr);
  for (size_t q = 0; q < nq; ++q)
    for (size_t r = 0; r < nr; ++r) s[q * nr + r] = -double(L1Distance(&qd[q * B], &rd[r * B], B));
  return s;
}

DirdParams DirdFromOptions(const BenchOptions& o) {
  DirdParams dp;
  if (o.mode == "compat") dp.mode = DirdMode::kCompat;
  else if (o.mode != "improved") throw Error("--mode must be improved or compat, got '" + o.mode + "'");
  dp.norm_eps = o.eps;
  if (o.pooling == "dense") dp.pooling = DirdPooling::kDense;
  else if (o.pooling != "sparse") throw Error("--pooling must be sparse or dense, got '" + o.pooling + "'");
  dp.dense_stride_px = o.stride;
  std::string err;
  if (!dp.Validate(&err)) throw Error(err);
  return dp;
}

std::string TagOf(const DirdParams& p) {
  return std::string(p.mode == DirdMode::kCompat ? "DIRD compat" : p.pooling == DirdPooling::kDense ? "DIRD+ dense" : "DIRD+");
}

// The query and reference traversals and their ground truth.
struct VprData {
  std::string qdir, rdir;
  VprGroundTruth gt;
  std::vector<cv::Mat> qimg, rimg;
  int nq = 0, nr = 0;
};

VprData LoadVprData(const std::string& qdir, const std::string& rdir, const std::string& gt_csv) {
  VprData d;
  d.qdir = qdir;
  d.rdir = rdir;
  const auto qfiles = ListImages(qdir), rfiles = ListImages(rdir);
  d.gt = ReadVprGroundTruth(gt_csv);
  if (d.gt.size() != qfiles.size())
    throw Error(gt_csv + ": " + std::to_string(d.gt.size()) + " ground-truth rows but " +
                std::to_string(qfiles.size()) + " query images in " + qdir);
  for (const auto& f : qfiles) d.qimg.push_back(ReadImage(f));
  for (const auto& f : rfiles) d.rimg.push_back(ReadImage(f));
  d.nq = static_cast<int>(d.qimg.size());
  d.nr = static_cast<int>(d.rimg.size());
  return d;
}

// The headline descriptor, then the other DIRD variants for comparison.
std::vector<DirdParams> Variants(const DirdParams& dp, bool with_variants) {
  std::vector<DirdParams> variants = {dp};
  if (with_variants) {
    DirdParams other = dp;
    other.mode = DirdMode::kImproved;
    other.pooling = dp.pooling == DirdPooling::kDense ? DirdPooling::kSparse : DirdPooling::kDense;
    if (dp.mode == DirdMode::kImproved) variants.push_back(other);
    DirdParams compat;
    compat.mode = DirdMode::kCompat;
    if (dp.mode != DirdMode::kCompat) variants.push_back(compat);
  }
  return variants;
}

// One DIRD variant: single-image and sequential rows; the headline (v == 0) also runs the
// confidence-triggered matcher and reports its extraction time.
void EvaluateVariant(size_t v, const DirdParams& variant, const CompactCodeParams& codes, const VprData& d,
                     const MatcherParams& mp,
                     const std::string& seq_tag, std::vector<Row>* rows, JsonObject* res, double* extract_small_ms) {
  DirdExtractor vex(variant);
  const double c0 = ThreadCpuNowMs();
  const auto qd = DescribeAll(&vex, d.qimg), rd = DescribeAll(&vex, d.rimg);
  if (v == 0) *extract_small_ms = (ThreadCpuNowMs() - c0) / (d.nq + d.nr);
  const std::string tag = TagOf(variant);
  const auto s = NegL1Matrix(qd, rd, static_cast<size_t>(vex.descriptor_bytes()));
  const VprMetrics raw = EvaluateScoreMatrix(s, d.nq, d.nr, d.gt);
  const VprMetrics ratio = RatioScore(s, d.nq, d.nr, mp.exclusion_radius, d.gt);
  const SeqOutcome seq = RunSequential(variant, qd, rd, mp, d.gt, codes);
  rows->push_back({tag + " single (ratio)", "this run", ratio});
  rows->push_back({tag + " single (-L1)", "this run", raw});
  rows->push_back({tag + seq_tag + " (ratio)", "this run", seq.ratio});
  rows->push_back({tag + seq_tag + " (prob)", "this run", seq.prob});
  std::printf("%s: logistic fitted on the reference traversal d0 = %.0f, alpha = %.3g (%zu same / %zu other pairs); "
              "%d of %d queries ran a global search\n",
              tag.c_str(), seq.fit.d0, seq.fit.alpha, seq.fit.positives, seq.fit.negatives, seq.globals, d.nq);
  if (v == 0) {
    res->Add("auc_pr_single", ratio.auc_pr).Add("auc_pr_seq", seq.ratio.auc_pr);
    res->Add("recall1_single", ratio.recall1).Add("recall1_seq", seq.ratio.recall1);
    res->Add("recall5_single", ratio.recall5).Add("recall10_single", ratio.recall10);
    res->Add("recall5_seq", seq.ratio.recall5).Add("recall10_seq", seq.ratio.recall10);
    res->Add("auc_pr_single_raw", raw.auc_pr).Add("auc_pr_seq_prob", seq.prob.auc_pr);
    // The confidence-triggered global search, with the reference-fitted logistic.
    MatcherParams trig = mp;
    trig.min_margin = MatcherParams().min_margin;
    const SeqOutcome t = RunSequential(variant, qd, rd, trig, d.gt, codes);
    rows->push_back({tag + seq_tag + " conf.-trig. (ratio)", "this run", t.ratio});
    res->Add("auc_pr_seq_conftrigger", t.ratio.auc_pr).Add("recall1_seq_conftrigger", t.ratio.recall1);
    std::printf("%s with the confidence trigger (margin >= %.2f): %d of %d queries ran a global search\n", tag.c_str(),
                trig.min_margin, t.globals, d.nq);
    // The headline's global searches use the compact codes (K = global_coarse_k); the same matcher
    // with the exact scan, and with a coarse pass keeping only 10 of the references.
    MatcherParams exact = mp, k10 = mp;
    exact.global_coarse_k = 0;
    k10.global_coarse_k = 10;
    const SeqOutcome se = RunSequential(variant, qd, rd, exact, d.gt, codes), s10 = RunSequential(variant, qd, rd, k10, d.gt, codes);
    rows->push_back({tag + seq_tag + " exact global (ratio)", "this run", se.ratio});
    rows->push_back({tag + seq_tag + " coarse K=10 (ratio)", "this run", s10.ratio});
    res->Add("auc_pr_seq_exact", se.ratio.auc_pr).Add("recall1_seq_exact", se.ratio.recall1);
    res->Add("auc_pr_seq_k10", s10.ratio.auc_pr).Add("recall1_seq_k10", s10.ratio.recall1);
    EvaluateCompressedSearch(qd, rd, vex.descriptor_bytes(), d.gt, mp.exclusion_radius, mp.global_coarse_k, codes, res);
  } else {
    const std::string key = variant.mode == DirdMode::kCompat ? "compat"
                            : variant.pooling == DirdPooling::kDense ? "dense" : "sparse";
    res->Add("auc_pr_single_" + key, ratio.auc_pr).Add("auc_pr_single_raw_" + key, raw.auc_pr);
    res->Add("auc_pr_seq_" + key, seq.ratio.auc_pr).Add("recall1_single_" + key, ratio.recall1);
    res->Add("recall1_seq_" + key, seq.ratio.recall1);
  }
}

// Patch-normalised SAD baseline.
void EvaluateSad(const VprData& d, int exclusion, std::vector<Row>* rows, JsonObject* res) {
  std::vector<std::vector<float>> qs, rs;
  for (const auto& im : d.qimg) qs.push_back(PatchSadDescriptor(im));
  for (const auto& im : d.rimg) rs.push_back(PatchSadDescriptor(im));
  std::vector<double> ssad(static_cast<size_t>(d.nq) * d.nr);
  for (int q = 0; q < d.nq; ++q)
    for (int r = 0; r < d.nr; ++r) ssad[size_t(q) * d.nr + r] = -PatchSadDistance(qs[q], rs[r]);
  const VprMetrics sad = EvaluateScoreMatrix(ssad, d.nq, d.nr, d.gt);
  const VprMetrics sad_ratio = RatioScore(ssad, d.nq, d.nr, exclusion, d.gt);
  rows->push_back({"patch-norm. SAD 64x48 (-SAD)", "this run", sad});
  rows->push_back({"patch-norm. SAD 64x48 (ratio)", "this run", sad_ratio});
  res->Add("auc_pr_sad", sad.auc_pr).Add("auc_pr_sad_ratio", sad_ratio.auc_pr).Add("recall1_sad", sad.recall1);
}

// Published descriptors: VPR-Bench score matrices through the same evaluation.
// The published matrices are scores of one data set's queries x references: a matrix of another
// shape belongs to other data and is skipped (one line names them), never applied.
void AddPublishedRows(const std::string& scores_dir, const VprData& d, std::vector<Row>* rows) {
  if (!fs::is_directory(scores_dir)) {
    std::printf("(no published score matrices at %s: their rows are skipped)\n", scores_dir.c_str());
    return;
  }
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(scores_dir)) {
    const std::string name = e.path().filename().string();
    if (name.size() > 11 && name.substr(name.size() - 11) == "_scores.csv") files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  std::string skipped;
  for (const auto& f : files) {
    int rr = 0, cc = 0;
    const auto m = ReadMatrixCsv(f, &rr, &cc);
    const std::string name = fs::path(f).filename().string();
    const std::string technique = name.substr(0, name.size() - 11);
    if (rr != d.nq || cc != d.nr) {
      skipped += (skipped.empty() ? "" : ", ") + technique + " " + std::to_string(rr) + "x" + std::to_string(cc);
      continue;
    }
    rows->push_back({technique, "VPR-Bench matrix", EvaluateScoreMatrix(m, rr, cc, d.gt)});
  }
  if (!skipped.empty())
    std::printf("(published score matrices in %s that do not fit these %d queries x %d references are skipped: %s)\n",
                scores_dir.c_str(), d.nq, d.nr, skipped.c_str());
}

struct ExtractTiming {
  double ms = 0, bgr_ms = 0, wall_ms = 0;
};

// Extraction on a 1024 x 768 camera image (a reference image scaled up: real content).
ExtractTiming TimeExtraction(const BenchOptions& o, DirdExtractor& ex, const cv::Mat& ref0, const cv::Size& small,
                             double extract_small_ms) {
  cv::Mat big_bgr, big_gray;
  cv::resize(ref0, big_bgr, cv::Size(1024, 768), 0, 0, cv::INTER_LINEAR);
  cv::cvtColor(big_bgr, big_gray, cv::COLOR_BGR2GRAY);
  std::vector<uint8_t> out(static_cast<size_t>(ex.descriptor_bytes()));
  std::vector<double> all;
  const double extract_ms = MedianMs(o.timing_repeats, [&](int) { ex.Compute(big_gray, cv::Mat(), out.data()); }, &all);
  const double extract_p90 = Percentile(all, 90), extract_wall = g_last_wall_ms;
  const double extract_bgr_ms = MedianMs(o.timing_repeats, [&](int) { ex.Compute(big_bgr, cv::Mat(), out.data()); });
  std::printf("\ntimings (one thread; medians of thread CPU time, wall-clock medians in brackets: the 2-core\n"
              "machine is shared with many compiling processes, so wall time is dominated by preemption)\n");
  std::printf("  DIRD extraction 1024x768 grey   %8.3f ms  (p90 %.3f, %d runs; wall %.3f)\n", extract_ms, extract_p90,
              o.timing_repeats, extract_wall);
  std::printf("  DIRD extraction 1024x768 BGR    %8.3f ms  (incl. grey conversion)\n", extract_bgr_ms);
  std::printf("  DIRD extraction %dx%d           %8.3f ms\n", small.width, small.height, extract_small_ms);
  return {extract_ms, extract_bgr_ms, extract_wall};
}

void PrintGlobalTiming(const GlobalTiming& t, int B, int k) {
  const double mb = t.nodes * 6.0 * B / 1e6;
  std::printf("  global search %zuk x 6 cams, exact        %8.3f ms  (%.0f MB; wall %.3f)\n", t.nodes / 1000, t.exact_ms,
              mb, t.exact_wall_ms);
  std::printf("  global search %zuk x 6 cams, compressed   %8.3f ms  (coarse pass %.3f ms, of which query codes %.3f, + exact on K = %d; "
              "wall %.3f); exact best in K %.3f, same best %.3f\n",
              t.nodes / 1000, t.global_ms, t.coarse_ms, t.encode_ms, k, t.global_wall_ms, t.recall_in_k, t.same_best);
  std::printf("  streaming read of the %zuk descriptors   %8.3f ms  (bandwidth floor, %.1f GB/s): exact / floor = %.2f\n",
              t.nodes / 1000, t.stream_ms, mb / t.stream_ms, t.exact_ms / t.stream_ms);
  std::printf("  queries whose best node is in their own place: exact %.3f, compressed %.3f\n", t.exact_place,
              t.compressed_place);
}

// Real-derived queries at random nodes of an n-node database.
std::vector<std::vector<uint8_t>> Queries(const std::vector<uint8_t>& qd, int B, size_t n, int count, unsigned seed,
                                          std::vector<size_t>* truth) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<size_t> pos(0, n - 1);
  std::vector<std::vector<uint8_t>> q;
  truth->clear();
  for (int i = 0; i < count; ++i) {
    truth->push_back(pos(rng));
    q.push_back(RealDerivedQuery(qd, B, truth->back(), 6));
  }
  return q;
}

// Search: 10,000 nodes x 6 cameras made from the real reference descriptors (global exact and
// compressed, streaming floor, window, tracking with the sequence score), then the large database.
void TimeSearch(const BenchOptions& o, const std::vector<uint8_t>& qd, const std::vector<uint8_t>& rd, int B,
                const ExtractTiming& ext, JsonObject* res) {
  const size_t N = 10000;
  const PlaceDatabase big = RealDerivedDatabase(rd, B, N, 6, &o.codes);
  MatcherParams gp;
  gp.global_coarse_k = o.coarse_k;
  std::vector<size_t> truth;
  const auto queries = Queries(qd, B, N, 21, 777, &truth);
  const std::vector<uint8_t>& q = queries[0];
  const GlobalTiming t10 = TimeGlobalSearch(big, queries, truth, gp, 15, 51);
  const double bytes_per_node = static_cast<double>(big.Serialise().size()) / N;
  int sink = 0;
  MatcherParams wp;
  wp.window_size = 20;
  PlaceMatcher wm(big, wp);
  std::mt19937 rng(3);
  std::uniform_int_distribution<size_t> pos(0, N - 30);
  // Cold: a window at a random place (its descriptors not in cache); warm: the same window again,
  // the steady state when the vehicle advances by a node or less per frame.
  const double window_cold_us =
      1e3 * MedianMs(500, [&](int) { const size_t b = pos(rng); sink += wm.SearchRange(q.data(), b, b + 21).node; });
  const double window_cold_wall = 1e3 * g_last_wall_ms;
  const double window_warm_us = 1e3 * MedianMs(500, [&](int) { sink += wm.SearchRange(q.data(), 5000, 5021).node; });
  // Tracking along the database with the matcher (window of 20 + sequence score over L frames):
  // per-frame Match() time of the windowed frames (the first frame is a global search).
  MatcherParams tp = wp;
  tp.sequence_length = o.seq_length;
  tp.global_every = 0;
  tp.min_probability = 0;
  tp.min_margin = 0;
  PlaceMatcher tm(big, tp);
  std::vector<double> track_us;
  for (size_t t = 1000; t < 1400; ++t) {
    const double c0 = ThreadCpuNowMs();
    const MatchResult r = tm.Match(big.NodeDescriptors(t));
    if (!r.global) track_us.push_back(1e3 * (ThreadCpuNowMs() - c0));
    sink += r.node;
  }
  const double track_seq_us = Percentile(track_us, 50), track_seq_p90 = Percentile(track_us, 90);
  PrintGlobalTiming(t10, B, o.coarse_k);
  std::printf("  database file bytes per node            %8.0f  (descriptors %d, codes %d)\n", bytes_per_node, 6 * B,
              big.codes().code_bytes());
  std::printf("  window search 21 x 6 cams       %8.1f us cold (wall %.1f), %.1f us warm\n", window_cold_us,
              window_cold_wall, window_warm_us);
  res->Add("extract_ms", ext.ms).Add("extract_bgr_ms", ext.bgr_ms);
  res->Add("global_search_10k_ms", t10.global_ms).Add("exact_search_10k_ms", t10.exact_ms);
  res->Add("stream_floor_10k_ms", t10.stream_ms).Add("coarse_pass_10k_ms", t10.coarse_ms);
  res->Add("query_codes_10k_ms", t10.encode_ms);
  res->Add("db_bytes_per_node", bytes_per_node).Add("global_coarse_k", o.coarse_k);
  res->Add("code_dims", big.codes().dims()).Add("exact_best_in_k_10k", t10.recall_in_k);
  res->Add("place_exact_10k", t10.exact_place).Add("place_compressed_10k", t10.compressed_place);
  res->Add("extract_wall_ms", ext.wall_ms).Add("global_search_10k_wall_ms", t10.global_wall_ms);
  res->Add("exact_search_10k_wall_ms", t10.exact_wall_ms);
  res->Add("timing_clock", "thread_cpu");
  std::printf("  tracking Match() w=20 L=%d       %8.1f us median, p90 %.1f (sequence score, 400 frames)\n",
              o.seq_length, track_seq_us, track_seq_p90);
  res->Add("track_match_us", track_seq_us);
  res->Add("window_search_us", window_cold_us).Add("window_search_warm_us", window_warm_us);
  if (sink == -12345) std::printf(" ");
  if (o.large_nodes > 0) {
    const size_t L = static_cast<size_t>(o.large_nodes);
    const PlaceDatabase large = RealDerivedDatabase(rd, B, L, 6, &o.codes);
    std::vector<size_t> ltruth;
    const auto lq = Queries(qd, B, L, 21, 778, &ltruth);
    const GlobalTiming tl = TimeGlobalSearch(large, lq, ltruth, gp, 5, 21);
    PrintGlobalTiming(tl, B, o.coarse_k);
    const std::string n = std::to_string(L / 1000) + "k";
    res->Add("global_search_" + n + "_ms", tl.global_ms).Add("exact_search_" + n + "_ms", tl.exact_ms);
    res->Add("stream_floor_" + n + "_ms", tl.stream_ms).Add("coarse_pass_" + n + "_ms", tl.coarse_ms);
    res->Add("query_codes_" + n + "_ms", tl.encode_ms);
    res->Add("place_exact_" + n, tl.exact_place).Add("place_compressed_" + n, tl.compressed_place);
    res->Add("exact_best_in_k_" + n, tl.recall_in_k).Add("global_search_" + n + "_wall_ms", tl.global_wall_ms);
  }
}

int RunBench(const BenchOptions& o) {
  cv::setNumThreads(1);  // one core: the speed targets are single-threaded
  // The default data set only when a folder is not given (explicit folders need no ../shared).
  const bool all_given = !o.query_dir.empty() && !o.ref_dir.empty() && !o.gt_csv.empty() && !o.scores_dir.empty();
  const std::string data = all_given ? std::string() : ResolveDataDir(o.data_dir, "vpr_corridor_vprbench");
  const std::string qdir = o.query_dir.empty() ? data + "/query" : o.query_dir;
  const std::string rdir = o.ref_dir.empty() ? data + "/ref" : o.ref_dir;
  const std::string gt_csv = o.gt_csv.empty() ? data + "/ground_truth.csv" : o.gt_csv;
  const std::string scores_dir = o.scores_dir.empty() ? data + "/vprbench_precomputed_scores" : o.scores_dir;
  const DirdParams dp = DirdFromOptions(o);
  const VprData d = LoadVprData(qdir, rdir, gt_csv);
  std::printf("placerec bench: %d queries (%s), %d references (%s), %dx%d px\n", d.nq, qdir.c_str(), d.nr, rdir.c_str(),
              d.qimg[0].cols, d.qimg[0].rows);

  MatcherParams mp;  // paper A's policy: window around the last match, global search every k frames
  mp.window_size = o.window;
  mp.sequence_length = o.seq_length;
  mp.min_probability = o.min_probability;
  mp.min_margin = o.min_margin;
  mp.global_every = o.global_every;
  mp.num_top = 10;
  mp.global_coarse_k = o.coarse_k;
  mp.sequence_contrast_radius = o.seq_contrast;
  mp.sequence_speeds = o.seq_speeds;
  const int exclusion = mp.exclusion_radius;
  JsonObject res;
  if (o.fit_seq) {  // the sequence length from the reference traversal alone
    DirdExtractor fx(dp);
    mp.sequence_length = FitSequenceLengthOnReference(dp, DescribeAll(&fx, d.rimg), mp, o.codes,
                                                      {1, 2, 3, 5, 8, 10, 15, 20}, &res);
  }
  const std::string seq_tag = " seq. w=" + std::to_string(o.window) + " L=" + std::to_string(mp.sequence_length);

  const std::vector<DirdParams> variants = Variants(dp, o.variants);
  std::vector<Row> rows;
  DirdExtractor ex(dp);
  double extract_small_ms = 0;
  for (size_t v = 0; v < variants.size(); ++v) EvaluateVariant(v, variants[v], o.codes, d, mp, seq_tag, &rows, &res, &extract_small_ms);
  EvaluateSad(d, exclusion, &rows, &res);
  AddPublishedRows(scores_dir, d, &rows);
  PrintTable(rows);
  std::printf("(ratio) = best-match score 1 - d_best / d_rival, rival outside +-%d refs; (-L1) = raw distance;\n"
              "(prob) = the matcher's eq. (4) probability. Same top-N, hence same Recall@N.\n", exclusion);
  res.Add("mode", o.mode).Add("pooling", o.pooling).Add("window", o.window).Add("seq_length", mp.sequence_length);
  res.Add("extract_small_ms", extract_small_ms);
  if (o.timing) {
    const ExtractTiming ext = TimeExtraction(o, ex, d.rimg[0], d.qimg[0].size(), extract_small_ms);
    const auto qd = DescribeAll(&ex, d.qimg), rd = DescribeAll(&ex, d.rimg);
    TimeSearch(o, qd, rd, ex.descriptor_bytes(), ext, &res);
  }
  if (o.scaling) res.AddRaw("scaling", RunScaling(o.scaling_max));
  PrintResult(res);
  return 0;
}

}  // namespace

std::string RunScaling(int max_nodes) {
  std::vector<size_t> sizes;
  for (size_t n : {1000u, 3000u, 10000u, 30000u, 100000u})
    if (n <= static_cast<size_t>(max_nodes)) sizes.push_back(n);
  if (sizes.empty()) throw Error("--scaling-max must be >= 1000 nodes");
  const PlaceDatabase db = RandomDatabase(sizes.back(), 6);
  PlaceMatcher m(db, MatcherParams());
  std::vector<uint8_t> q(6 * static_cast<size_t>(db.descriptor_bytes()));
  FillRandom(q.data(), q.size(), 99);
  std::printf("\nscaling (random descriptors, 6 cameras x 3456 B per node, one thread, medians)\n");
  std::printf("(thread CPU time; wall-clock in the last column)\n");
  std::printf("%10s %10s %12s %12s %10s %14s %12s\n", "nodes", "MB", "global ms", "stream ms", "ratio", "ns per SAD",
              "wall ms");
  std::vector<std::string> items;
  int sink = 0;
  uint64_t sink2 = 0;
  for (size_t n : sizes) {
    const int reps = n >= 30000 ? 5 : 11;
    m.SearchRange(q.data(), 0, n);
    const double g = MedianMs(reps, [&](int) { sink += m.SearchRange(q.data(), 0, n).node; });
    const double gw = g_last_wall_ms;
    const double st = StreamMs(db, n, reps, &sink2);
    const double mb = n * 6.0 * db.descriptor_bytes() / 1e6;
    std::printf("%10zu %10.0f %12.3f %12.3f %10.2f %14.1f %12.3f\n", n, mb, g, st, g / st, g * 1e6 / (n * 6.0), gw);
    items.push_back(JsonObject()
                        .Add("nodes", static_cast<long long>(n))
                        .Add("global_ms", g)
                        .Add("stream_ms", st)
                        .Add("global_wall_ms", gw)
                        .Str());
  }
  if (sink == -1 || sink2 == 1) std::printf(" ");
  return JsonList(items);
}

void RegisterPlacerecBench(cli::Cli& cli) {
  auto o = std::make_shared<BenchOptions>();
  CLI::App* b = cli.bench->add_subcommand(
      "placerec",
      "VPR-Bench protocol (AUC-PR, Recall@1/5/10, single image and sequential window) with the published\n"
      "descriptors' rows, a patch-normalised SAD baseline, extraction and search timings.\n"
      "Example: taskset -c 1 maploc bench placerec --query ../shared/data/vpr_corridor_vprbench/query "
      "--ref ../shared/data/vpr_corridor_vprbench/ref --gt ../shared/data/vpr_corridor_vprbench/ground_truth.csv");
  b->add_option("--data", o->data_dir, "data set folder with query/, ref/, ground_truth.csv (default ../shared/data/vpr_corridor_vprbench)");
  b->add_option("--query", o->query_dir, "query images (sorted by name)");
  b->add_option("--ref", o->ref_dir, "reference images (sorted by name)");
  b->add_option("--gt", o->gt_csv, "ground truth CSV `query_index,matching_ref_indices`");
  b->add_option("--scores", o->scores_dir, "folder of published <technique>_scores.csv matrices");
  b->add_option("--mode", o->mode, "DIRD mode: improved | compat")->capture_default_str();
  b->add_option("--pooling", o->pooling, "DIRD+ pooling: sparse (reference pattern) | dense")->capture_default_str();
  b->add_option("--stride", o->stride, "dense pooling sample step [px]")->capture_default_str();
  b->add_option("--eps", o->eps, "DIRD+ per-pixel normalisation floor [grey levels]")->capture_default_str();
  b->add_option("--window", o->window, "sequential search window w [nodes]")->capture_default_str();
  b->add_option("--seq-length", o->seq_length, "sequence score length [frames], 1 = single-frame eq. (4)")->capture_default_str();
  b->add_option("--min-prob", o->min_probability, "matcher confidence test: minimum probability")->capture_default_str();
  b->add_option("--min-margin", o->min_margin, "matcher confidence test: minimum margin to the rival")->capture_default_str();
  b->add_option("--global-every", o->global_every, "matcher: forced global search period [frames]")->capture_default_str();
  b->add_flag("!--no-variants", o->variants, "only the headline descriptor (no dense/compat comparison rows)");
  b->add_option("--repeats", o->timing_repeats, "extraction timing repeats")->capture_default_str();
  b->add_flag("!--no-timing", o->timing, "skip the timing runs");
  b->add_option("--large", o->large_nodes, "nodes of the second global search timing (real-derived, ~21 kB each), 0 = skip")
      ->capture_default_str();
  b->add_option("--coarse-k", o->coarse_k, "compressed global search: nodes scored exactly after the coarse pass")
      ->capture_default_str();
  b->add_option("--seq-contrast", o->seq_contrast, "sequence score: local contrast radius R [nodes], 0 = off")
      ->capture_default_str();
  b->add_option("--seq-speeds", o->seq_speeds, "sequence score: speeds [nodes per frame]")->capture_default_str();
  b->add_flag("--fit-seq-length", o->fit_seq,
              "fit the sequence length on the reference traversal (even frames vs odd frames) instead of --seq-length");
  b->add_option("--code-dims", o->codes.dims, "compact codes: PCA projections per camera")->capture_default_str();
  b->add_flag("--scaling", o->scaling, "add the 1k..100k-node global search scaling table (needs ~2 GB)");
  b->add_option("--scaling-max", o->scaling_max, "largest database of the scaling table [nodes]")->capture_default_str();
  b->callback([o, &cli] { cli.exit_code = RunBench(*o); });
  CLI::App* s = cli.bench->add_subcommand(
      "placerec-scaling",
      "Global search time vs database size (1k..100k nodes x 6 cameras, random descriptors).\n"
      "Example: taskset -c 1 maploc bench placerec-scaling --max 30000");
  auto max_nodes = std::make_shared<int>(100000);
  s->add_option("--max", *max_nodes, "largest database [nodes]")->capture_default_str();
  s->callback([max_nodes, &cli] {
    JsonObject r;
    r.AddRaw("scaling", RunScaling(*max_nodes));
    PrintResult(r);
    cli.exit_code = 0;
  });
}

}  // namespace maploc::placerec
