// Windowed / global place matching, paper A eqs. (1)-(5).
#include "maploc/placerec/matcher.hpp"

#include <algorithm>
#include <cmath>

#include "maploc/common/error.hpp"
#include "maploc/placerec/l1.hpp"

namespace maploc::placerec {

bool MatcherParams::Validate(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (window_size < 1) return fail("matcher.window_size must be >= 1 node");
  if (global_every < 0) return fail("matcher.global_every must be >= 0 frames (0 = never forced)");
  if (!(min_probability >= 0 && min_probability <= 1)) return fail("matcher.min_probability must be in [0, 1]");
  if (!(min_margin >= 0 && min_margin <= 1)) return fail("matcher.min_margin must be in [0, 1]");
  if (exclusion_radius < 0) return fail("matcher.exclusion_radius must be >= 0 nodes");
  if (max_unconfident < 1) return fail("matcher.max_unconfident must be >= 1 frame");
  if (num_top < 1 || num_top > kMaxTop) return fail("matcher.num_top must be 1.." + std::to_string(kMaxTop));
  if (sequence_length < 1) return fail("matcher.sequence_length must be >= 1 frame");
  if (sequence_speeds.empty()) return fail("matcher.sequence_speeds must list at least one speed");
  for (double v : sequence_speeds)
    if (!(v >= 0 && v <= 100)) return fail("matcher.sequence_speeds must be in [0, 100] nodes per frame");
  if (global_candidates < 1) return fail("matcher.global_candidates must be >= 1");
  if (sequence_contrast_radius < 0) return fail("matcher.sequence_contrast_radius must be >= 0 nodes (0 = off)");
  if (global_coarse_k < 0) return fail("matcher.global_coarse_k must be >= 0 (0 = exact scan)");
  return true;
}

PlaceMatcher::PlaceMatcher(const PlaceDatabase& db, const MatcherParams& params) : db_(db), params_(params) {
  std::string err;
  if (!params_.Validate(&err)) throw Error("place matcher: " + err);
  for (const auto& l : db_.logistic()) weight_sum_ += l.weight;
  if (!(weight_sum_ > 0)) throw Error("place matcher: the camera weights of the database sum to 0");
  // Scratch of the global search sized here: Match() does not allocate afterwards.
  const size_t n = db_.size();
  scores_.reserve(n);
  idx_.reserve(n);
  cand_nodes_.reserve(std::max(n, static_cast<size_t>(params_.global_candidates)));
  cand_scores_.reserve(std::max(static_cast<size_t>(params_.window_size) + 1, static_cast<size_t>(params_.global_candidates)));
  if (db_.has_codes()) {
    coarse_.resize(n);
    query_code_.resize(static_cast<size_t>(db_.codes().code_bytes()));
    const size_t k = std::max(params_.global_coarse_k, params_.global_candidates);
    coarse_nodes_.reserve(k);
    coarse_scores_.reserve(k);
    for (const auto& l : db_.logistic()) coarse_all_cameras_ = coarse_all_cameras_ && l.weight > 0;
  }
}

size_t PlaceMatcher::CoarseK(size_t wanted) const {
  if (!db_.has_codes() || params_.global_coarse_k <= 0 || wanted >= db_.size()) return 0;
  return wanted;
}

void PlaceMatcher::CoarseCandidates(const uint8_t* query, size_t k, std::vector<uint32_t>* out) const {
  const CompactCodes& cc = db_.codes();
  const size_t n = db_.size();
  k = std::min(k, n);
  out->clear();
  if (k == 0) return;
  cc.Encode(query, query_code_.data());
  const uint8_t* q = query_code_.data();
  const size_t D = static_cast<size_t>(cc.dims()), bytes = static_cast<size_t>(cc.code_bytes());
  const auto& lg = db_.logistic();
  // Squared L2 of the codes: the PCA keeps L2 distances (on the corridor the exact best is in the
  // top 10 of 111 for 98 % of the queries with L2, 87 % with L1 of the same codes). Contiguous
  // codes, one stream of 1/54 of the descriptor bytes at 64 dims per camera.
  if (coarse_all_cameras_) {
    SquaredL2Rows(q, cc.NodeCode(0), bytes, n, coarse_.data());
  } else {
    for (size_t i = 0; i < n; ++i) {
      const uint8_t* code = cc.NodeCode(i);
      uint32_t d = 0;
      for (int c = 0; c < db_.num_cameras(); ++c)
        if (lg[static_cast<size_t>(c)].weight > 0) d += SquaredL2Distance(q + c * D, code + c * D, D);
      coarse_[i] = (uint64_t(d) << 32) | i;
    }
  }
  // Ties broken by the lower node index (the low word), as the exact scan does.
  std::nth_element(coarse_.begin(), coarse_.begin() + static_cast<long>(k - 1), coarse_.end());
  for (size_t i = 0; i < k; ++i) out->push_back(static_cast<uint32_t>(coarse_[i] & 0xffffffffu));
}

void PlaceMatcher::Score(const uint8_t* query, size_t begin, size_t end, double* scores, double* distances) const {
  const int C = db_.num_cameras();
  const size_t B = static_cast<size_t>(db_.descriptor_bytes());
  const auto& lg = db_.logistic();
  const double inv_weight_sum = 1.0 / weight_sum_;
  for (size_t k = begin; k < end; ++k) {
    const uint8_t* node = db_.NodeDescriptors(k);
    double p = 0.0, dsum = 0.0;
    for (int c = 0; c < C; ++c) {
      if (lg[c].weight == 0) continue;
      const double d = L1Distance(query + c * B, node + c * B, B);
      dsum += lg[c].weight * d;
      // Eq. (3): 1 - 1 / (1 + exp(-alpha (d - d0))) = 1 / (1 + exp(alpha (d - d0))).
      // In double: a fitted alpha is steep enough that double exp would underflow (z > 87) for
      // ordinary different-place distances, making every far node tie at 0.
      p += lg[c].weight / (1.0 + std::exp(lg[c].alpha * (d - lg[c].d0)));
    }
    scores[k - begin] = p * inv_weight_sum;  // eq. (4), normalised to [0, 1]
    if (distances) distances[k - begin] = dsum * inv_weight_sum;
  }
}

MatchResult PlaceMatcher::SearchRange(const uint8_t* query, size_t begin, size_t end) const {
  MatchResult r;
  end = std::min(end, db_.size());
  if (begin >= end) return r;
  const size_t n = end - begin;
  scores_.resize(n);
  Score(query, begin, end, scores_.data());
  const size_t best = static_cast<size_t>(std::max_element(scores_.begin(), scores_.end()) - scores_.begin());
  double rival = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const long gap = std::labs(static_cast<long>(i) - static_cast<long>(best));
    if (gap > params_.exclusion_radius) rival = std::max(rival, scores_[i]);
  }
  r.node = static_cast<int>(begin + best);
  r.probability = scores_[best];
  r.confidence = scores_[best] - rival;
  r.distinctiveness = scores_[best] > 0 ? 1.0 - rival / scores_[best] : 0.0;
  r.confident = r.probability >= params_.min_probability && r.confidence >= params_.min_margin;
  r.num_compared = static_cast<int>(n);
  // Top list: partial selection by score (ties broken by the lower index, as max_element does).
  const size_t top = std::min(n, static_cast<size_t>(params_.num_top));
  std::vector<uint32_t>& idx = idx_;
  idx.resize(n);
  for (size_t i = 0; i < n; ++i) idx[i] = static_cast<uint32_t>(i);
  auto better = [&](uint32_t a, uint32_t b) { return scores_[a] > scores_[b] || (scores_[a] == scores_[b] && a < b); };
  std::partial_sort(idx.begin(), idx.begin() + static_cast<long>(top), idx.end(), better);
  for (size_t i = 0; i < top; ++i) r.top.push_back({static_cast<int>(begin + idx[i]), scores_[idx[i]]});
  return r;
}

MatchResult PlaceMatcher::SearchGlobalExact(const uint8_t* query) const {
  MatchResult r = SearchRange(query, 0, db_.size());
  r.global = true;
  return r;
}

MatchResult PlaceMatcher::SearchGlobal(const uint8_t* query) const {
  const size_t k = CoarseK(static_cast<size_t>(params_.global_coarse_k));
  if (k == 0) return SearchGlobalExact(query);
  CoarseCandidates(query, k, &coarse_nodes_);
  coarse_scores_.resize(coarse_nodes_.size());
  for (size_t i = 0; i < coarse_nodes_.size(); ++i) Score(query, coarse_nodes_[i], coarse_nodes_[i] + 1, &coarse_scores_[i]);
  MatchResult r = Rank(coarse_nodes_, coarse_scores_, true);
  r.num_compared = static_cast<int>(db_.size());
  return r;
}

double PlaceMatcher::FrameScore(int tau, size_t k) {
  Frame& f = history_[static_cast<size_t>((frame_ - tau) % params_.sequence_length)];
  if (f.stamp[k] != f.gen) {
    Score(f.query.data(), k, k + 1, &f.p[k], &f.d[k]);
    f.stamp[k] = f.gen;
  }
  return f.p[k];
}

double PlaceMatcher::ContrastScore(int tau, size_t k) {
  Frame& f = history_[static_cast<size_t>((frame_ - tau) % params_.sequence_length)];
  if (f.zstamp[k] == f.gen) return f.z[k];
  const size_t R = static_cast<size_t>(params_.sequence_contrast_radius);
  const size_t lo = k >= R ? k - R : 0, hi = std::min(db_.size(), k + R + 1);
  // On the distances, not on eq. (4): the logistic saturates far from d0, where a z-score of its
  // tiny differences would be noise.
  double sum = 0.0, sum2 = 0.0;
  for (size_t j = lo; j < hi; ++j) {
    FrameScore(tau, j);
    const double v = f.d[j];
    sum += v;
    sum2 += v * v;
  }
  const double n = static_cast<double>(hi - lo), mean = sum / n;
  const double sd = std::sqrt(std::max(0.0, sum2 / n - mean * mean));
  // A flat neighbourhood (every node equally far, below a byte per descriptor) says nothing: z = 0.
  const double min_sd = 1.0;
  const double z = sd > min_sd ? (mean - f.d[k]) / sd : 0.0;
  f.z[k] = z;
  f.zstamp[k] = f.gen;
  return z;
}

double PlaceMatcher::SequenceScore(size_t k) {
  const int frames = static_cast<int>(std::min<int64_t>(params_.sequence_length, frame_ + 1));
  const bool contrast = params_.sequence_contrast_radius > 0;
  double best = contrast ? -1e300 : 0.0;
  for (double v : params_.sequence_speeds) {
    double sum = 0.0;
    int n = 0;
    for (int tau = 0; tau < frames; ++tau) {
      const long j = static_cast<long>(k) - std::lround(v * tau);
      if (j < 0) break;
      sum += contrast ? ContrastScore(tau, static_cast<size_t>(j)) : FrameScore(tau, static_cast<size_t>(j));
      ++n;
    }
    best = std::max(best, sum / static_cast<double>(n));  // n >= 1: tau = 0 is node k itself
  }
  // The mean z-score back to (0, 1), monotone, so that ranks and the ratio test keep their meaning.
  return contrast ? 1.0 / (1.0 + std::exp(-best)) : best;
}

MatchResult PlaceMatcher::Rank(const std::vector<uint32_t>& nodes, const std::vector<double>& scores,
                               bool global) const {
  MatchResult r;
  if (nodes.empty()) return r;
  std::vector<uint32_t>& idx = idx_;
  idx.resize(nodes.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = static_cast<uint32_t>(i);
  auto better = [&](uint32_t a, uint32_t b) {
    return scores[a] > scores[b] || (scores[a] == scores[b] && nodes[a] < nodes[b]);
  };
  std::sort(idx.begin(), idx.end(), better);  // windows and candidate lists are short
  const uint32_t best = idx[0];
  double rival = 0.0;
  for (uint32_t i : idx)
    if (std::labs(static_cast<long>(nodes[i]) - static_cast<long>(nodes[best])) > params_.exclusion_radius) {
      rival = scores[i];
      break;
    }
  r.node = static_cast<int>(nodes[best]);
  r.probability = scores[best];
  r.confidence = scores[best] - rival;
  r.distinctiveness = scores[best] > 0 ? 1.0 - rival / scores[best] : 0.0;
  r.confident = r.probability >= params_.min_probability && r.confidence >= params_.min_margin;
  r.global = global;
  for (size_t i = 0; i < std::min(idx.size(), static_cast<size_t>(params_.num_top)); ++i)
    r.top.push_back({static_cast<int>(nodes[idx[i]]), scores[idx[i]]});
  return r;
}

MatchResult PlaceMatcher::SequenceSearch(size_t begin, size_t end) {
  std::vector<uint32_t>& nodes = cand_nodes_;
  std::vector<double>& scores = cand_scores_;
  nodes.clear();
  scores.clear();
  for (size_t k = begin; k < end; ++k) {
    nodes.push_back(static_cast<uint32_t>(k));
    scores.push_back(SequenceScore(k));
  }
  MatchResult r = Rank(nodes, scores, false);
  r.num_compared = static_cast<int>(end - begin);
  return r;
}

MatchResult PlaceMatcher::SequenceGlobal() {
  // Single-frame scores of every node fill the current frame's cache; the best candidates are
  // then rescored along their sequences (the past frames' scores are computed on demand).
  // With compact codes only the coarse pass's candidates get their single-frame score.
  Frame& f = history_[static_cast<size_t>(frame_ % params_.sequence_length)];
  const size_t n = db_.size();
  std::vector<uint32_t>& idx = cand_nodes_;
  const size_t kc = CoarseK(static_cast<size_t>(std::max(params_.global_coarse_k, params_.global_candidates)));
  if (kc == 0) {
    Score(f.query.data(), 0, n, f.p.data(), f.d.data());
    std::fill(f.stamp.begin(), f.stamp.end(), f.gen);
    idx.resize(n);
    for (size_t i = 0; i < n; ++i) idx[i] = static_cast<uint32_t>(i);
  } else {
    CoarseCandidates(f.query.data(), kc, &idx);
    for (uint32_t k : idx) {
      Score(f.query.data(), k, k + 1, &f.p[k], &f.d[k]);
      f.stamp[k] = f.gen;
    }
  }
  const size_t m = std::min(idx.size(), static_cast<size_t>(params_.global_candidates));
  std::partial_sort(idx.begin(), idx.begin() + static_cast<long>(m), idx.end(),
                    [&](uint32_t a, uint32_t b) { return f.p[a] > f.p[b] || (f.p[a] == f.p[b] && a < b); });
  idx.resize(m);
  std::vector<double>& scores = cand_scores_;
  scores.clear();
  for (uint32_t k : idx) scores.push_back(SequenceScore(k));
  MatchResult r = Rank(idx, scores, true);
  r.num_compared = static_cast<int>(n);
  return r;
}

void PlaceMatcher::Reset() {
  frame_ = -1;
  tracking_ = false;
  last_node_ = -1;
  frames_since_global_ = 0;
  unconfident_ = 0;
}

MatchResult PlaceMatcher::Match(const uint8_t* query) {
  if (db_.size() == 0) return MatchResult();
  ++frames_since_global_;
  ++frame_;
  const bool sequence = params_.sequence_length > 1;
  if (sequence) {
    if (history_.empty()) history_.resize(static_cast<size_t>(params_.sequence_length));
    Frame& f = history_[static_cast<size_t>(frame_ % params_.sequence_length)];
    const size_t bytes = static_cast<size_t>(db_.num_cameras()) * db_.descriptor_bytes();
    f.query.assign(query, query + bytes);
    if (f.p.size() != db_.size()) {
      f.p.assign(db_.size(), 0.0);
      f.stamp.assign(db_.size(), 0);
      f.d.assign(db_.size(), 0.0);
      f.z.assign(db_.size(), 0.0);
      f.zstamp.assign(db_.size(), 0);
    }
    if (++f.gen == 0) {  // wrapped after 2^32 frames: restart the stamps
      std::fill(f.stamp.begin(), f.stamp.end(), 0);
      std::fill(f.zstamp.begin(), f.zstamp.end(), 0);
      f.gen = 1;
    }
  }
  auto window = [&](size_t b, size_t e) { return sequence ? SequenceSearch(b, e) : SearchRange(query, b, e); };
  auto global = [&]() { return sequence ? SequenceGlobal() : SearchGlobal(query); };
  MatchResult result;
  if (tracking_) {
    // Eq. (2): a window of w nodes centred on the previous match.
    const long half = params_.window_size / 2;
    const long begin = std::max(0L, static_cast<long>(last_node_) - half);
    const long end = std::min(static_cast<long>(db_.size()), static_cast<long>(last_node_) + half + 1);
    result = window(static_cast<size_t>(begin), static_cast<size_t>(end));
    const bool periodic = params_.global_every > 0 && frames_since_global_ >= params_.global_every;
    if (periodic || !result.confident) {
      // Global search corrects window failures; it only overrides the window when it is confident,
      // so that an ambiguous frame cannot make the estimate jump (perceptual aliasing).
      MatchResult g = global();
      frames_since_global_ = 0;
      const int compared = result.num_compared + g.num_compared;
      if (g.confident) result = g;
      result.num_compared = compared;
    }
    unconfident_ = result.confident ? 0 : unconfident_ + 1;
    if (unconfident_ >= params_.max_unconfident) tracking_ = false;
  } else {
    result = global();
    frames_since_global_ = 0;
    tracking_ = result.confident;
    unconfident_ = result.confident ? 0 : unconfident_ + 1;
  }
  last_node_ = result.node;
  return result;
}

}  // namespace maploc::placerec
