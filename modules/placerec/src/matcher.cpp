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
  if (num_top < 1) return fail("matcher.num_top must be >= 1");
  return true;
}

PlaceMatcher::PlaceMatcher(const PlaceDatabase& db, const MatcherParams& params) : db_(db), params_(params) {
  std::string err;
  if (!params_.Validate(&err)) throw Error("place matcher: " + err);
  for (const auto& l : db_.logistic()) weight_sum_ += l.weight;
  if (!(weight_sum_ > 0)) throw Error("place matcher: the camera weights of the database sum to 0");
}

void PlaceMatcher::Score(const uint8_t* query, size_t begin, size_t end, float* scores) const {
  const int C = db_.num_cameras();
  const size_t B = static_cast<size_t>(db_.descriptor_bytes());
  const auto& lg = db_.logistic();
  const float inv_weight_sum = static_cast<float>(1.0 / weight_sum_);
  for (size_t k = begin; k < end; ++k) {
    const uint8_t* node = db_.NodeDescriptors(k);
    float p = 0.f;
    for (int c = 0; c < C; ++c) {
      if (lg[c].weight == 0) continue;
      const float d = static_cast<float>(L1Distance(query + c * B, node + c * B, B));
      // Eq. (3): 1 - 1 / (1 + exp(-alpha (d - d0))) = 1 / (1 + exp(alpha (d - d0))).
      p += static_cast<float>(lg[c].weight) /
           (1.f + std::exp(static_cast<float>(lg[c].alpha) * (d - static_cast<float>(lg[c].d0))));
    }
    scores[k - begin] = p * inv_weight_sum;  // eq. (4), normalised to [0, 1]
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
  float rival = 0.f;
  for (size_t i = 0; i < n; ++i) {
    const long gap = std::labs(static_cast<long>(i) - static_cast<long>(best));
    if (gap > params_.exclusion_radius) rival = std::max(rival, scores_[i]);
  }
  r.node = static_cast<int>(begin + best);
  r.probability = scores_[best];
  r.confidence = scores_[best] - rival;
  r.confident = r.probability >= params_.min_probability && r.confidence >= params_.min_margin;
  r.num_compared = static_cast<int>(n);
  // Top list: partial selection by score (ties broken by the lower index, as max_element does).
  const size_t top = std::min(n, static_cast<size_t>(params_.num_top));
  std::vector<uint32_t> idx(n);
  for (size_t i = 0; i < n; ++i) idx[i] = static_cast<uint32_t>(i);
  auto better = [&](uint32_t a, uint32_t b) { return scores_[a] > scores_[b] || (scores_[a] == scores_[b] && a < b); };
  std::partial_sort(idx.begin(), idx.begin() + static_cast<long>(top), idx.end(), better);
  for (size_t i = 0; i < top; ++i) r.top.push_back({static_cast<int>(begin + idx[i]), scores_[idx[i]]});
  return r;
}

MatchResult PlaceMatcher::SearchGlobal(const uint8_t* query) const {
  MatchResult r = SearchRange(query, 0, db_.size());
  r.global = true;
  return r;
}

void PlaceMatcher::Reset() {
  tracking_ = false;
  last_node_ = -1;
  frames_since_global_ = 0;
  unconfident_ = 0;
}

MatchResult PlaceMatcher::Match(const uint8_t* query) {
  if (db_.size() == 0) return MatchResult();
  ++frames_since_global_;
  MatchResult result;
  if (tracking_) {
    // Eq. (2): a window of w nodes centred on the previous match.
    const long half = params_.window_size / 2;
    const long begin = std::max(0L, static_cast<long>(last_node_) - half);
    const long end = std::min(static_cast<long>(db_.size()), static_cast<long>(last_node_) + half + 1);
    result = SearchRange(query, static_cast<size_t>(begin), static_cast<size_t>(end));
    const bool periodic = params_.global_every > 0 && frames_since_global_ >= params_.global_every;
    if (periodic || !result.confident) {
      // Global search corrects window failures; it only overrides the window when it is confident,
      // so that an ambiguous frame cannot make the estimate jump (perceptual aliasing).
      MatchResult global = SearchGlobal(query);
      frames_since_global_ = 0;
      const int compared = result.num_compared + global.num_compared;
      if (global.confident) result = global;
      result.num_compared = compared;
    }
    unconfident_ = result.confident ? 0 : unconfident_ + 1;
    if (unconfident_ >= params_.max_unconfident) tracking_ = false;
  } else {
    result = SearchGlobal(query);
    frames_since_global_ = 0;
    tracking_ = result.confident;
    unconfident_ = result.confident ? 0 : unconfident_ + 1;
  }
  last_node_ = result.node;
  return result;
}

}  // namespace maploc::placerec
