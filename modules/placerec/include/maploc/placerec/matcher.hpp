#pragma once
// Paper A §2.1 "Online Location Estimation": L1 distances per camera (eq. 1) inside a sliding
// window around the previous match (eq. 2) or over the whole database (global search, every k
// frames and whenever confidence drops), logistic per camera (eq. 3), summed over the cameras
// (eq. 4), argmax (eq. 5), and a confidence test on the result (algorithms.md §1.5).
#include <cstdint>
#include <string>
#include <vector>

#include "maploc/common/params.hpp"
#include "maploc/placerec/database.hpp"

namespace maploc::placerec {

constexpr int kMaxTop = 32;  // capacity of MatchResult::top

/// Fixed-capacity list (no allocation: a MatchResult is built in the real-time path).
template <class T, size_t N>
class FixedList {
 public:
  void push_back(const T& v) {
    if (n_ < N) items_[n_++] = v;
  }
  size_t size() const { return n_; }
  bool empty() const { return n_ == 0; }
  const T& operator[](size_t i) const { return items_[i]; }
  const T* begin() const { return items_; }
  const T* end() const { return items_ + n_; }

 private:
  T items_[N] = {};
  size_t n_ = 0;
};

struct MatcherParams {
  int window_size = 20;          // w of eq. (2): nodes k0 - w/2 .. k0 + w/2 are searched [nodes]
  int global_every = 50;         // a global search at least every k frames [frames], 0 = never forced
  double min_probability = 0.5;  // confidence test: eq. (4) sum / sum of weights of the best node [0, 1]
  double min_margin = 0.02;      // confidence test: best minus the best outside the exclusion [0, 1]
  int exclusion_radius = 3;      // nodes within this index distance of the best are not rivals [nodes]
  int max_unconfident = 3;       // consecutive unconfident frames before tracking is declared lost
  int num_top = 5;               // best nodes reported [-], at most kMaxTop
  // Optional sequence score (algorithms.md §1.5 step 3, SeqSLAM-like): the eq. (4) score averaged
  // along a straight line of the last sequence_length frames, k - v tau, with the best speed v
  // from sequence_speeds. 1 = off (paper A's single-frame score).
  int sequence_length = 1;       // frames [-]
  std::vector<double> sequence_speeds = {0.5, 0.75, 1.0, 1.25, 1.5};  // database nodes per frame [-]
  int global_candidates = 50;    // with sequences: single-frame best nodes rescored globally [-]
  // SeqSLAM's local contrast enhancement (Milford & Wyeth, ICRA 2012) of each frame's scores
  // before the sequence average: (mean - d_k) / std of the eq. (1) distances (weighted mean over the
// cameras) over nodes k - R .. k + R, the averaged
  // z-score mapped back to (0, 1) by a logistic. 0 = off.
  int sequence_contrast_radius = 0;  // R [nodes]
  // Compressed global search (database with compact codes): the coarse pass ranks every node by
  // the L1 distance of its codes, the best global_coarse_k are scored exactly. 0 = exact scan.
  int global_coarse_k = 100;     // nodes [-]
  bool Validate(std::string* error) const;

  template <typename A>
  void Serialize(A* a) {
    using params::AtLeast;
    using params::Fraction;
    a->Visit("window_size", &window_size, "nodes", "w of eq. (2): nodes k0 - w/2 .. k0 + w/2 are searched", AtLeast(1));
    a->Visit("global_every", &global_every, "frames", "a global search at least every k frames; 0 = never forced",
             AtLeast(0));
    a->Visit("min_probability", &min_probability, "-", "confidence test: eq. (4) probability of the best node",
             Fraction());
    a->Visit("min_margin", &min_margin, "-", "confidence test: best minus the best outside the exclusion", Fraction());
    a->Visit("exclusion_radius", &exclusion_radius, "nodes", "nodes this close to the best are not rivals", AtLeast(0));
    a->Visit("max_unconfident", &max_unconfident, "frames", "consecutive unconfident frames before tracking is lost",
             AtLeast(1));
    a->Visit("num_top", &num_top, "-", "best nodes reported", params::Between(1, kMaxTop));
    a->Visit("sequence_length", &sequence_length, "frames", "sequence score length; 1 = single-frame eq. (4)",
             AtLeast(1));
    a->Visit("sequence_speeds", &sequence_speeds, "nodes/frame", "speeds tried by the sequence score",
             params::Between(0, 100));
    a->Visit("global_candidates", &global_candidates, "-", "with sequences: single-frame best nodes rescored globally",
             AtLeast(1));
    a->Visit("sequence_contrast_radius", &sequence_contrast_radius, "nodes",
             "sequence score: local contrast normalisation of each frame's scores over +-R nodes; 0 = off", AtLeast(0));
    a->Visit("global_coarse_k", &global_coarse_k, "-",
             "global search: nodes of the compact-code pass scored exactly; 0 = exact scan of every node", AtLeast(0));
  }
};

struct MatchCandidate {
  int node = -1;
  double probability = 0;  // eq. (4) sum normalised by the sum of camera weights [0, 1]
};

struct MatchResult {
  int node = -1;             // best node (eq. 5), -1 for an empty database
  double probability = 0;    // eq. (4) sum / sum of weights [0, 1]
  double confidence = 0;     // probability minus the best rival outside the exclusion zone [0, 1]
  double distinctiveness = 0;  // 1 - rival / probability (a ratio test on the scores) [0, 1]
  bool confident = false;    // passed min_probability and min_margin
  bool global = false;       // searched the whole database
  int num_compared = 0;      // nodes scored for this query (window + global when both ran)
  FixedList<MatchCandidate, kMaxTop> top;  // best num_top nodes, best first
};

class PlaceMatcher {
 public:
  /// Keeps a reference to db, which must outlive the matcher. Throws maploc::Error on bad params.
  PlaceMatcher(const PlaceDatabase& db, const MatcherParams& params);
  const MatcherParams& params() const { return params_; }

  /// Eq. (4)/(1) for nodes [begin, end): scores[k - begin] = sum_c w_c p_c / sum_c w_c.
  /// query: num_cameras x descriptor_bytes, camera-major (the database's layout).
  /// distances, when given: the weighted mean of the per-camera L1 distances (eq. 1) [byte units].
  void Score(const uint8_t* query, size_t begin, size_t end, double* scores, double* distances = nullptr) const;
  /// Stateless search over [begin, end) with the confidence test (not thread-safe: scratch).
  MatchResult SearchRange(const uint8_t* query, size_t begin, size_t end) const;
  /// Global search, flagged global: with compact codes and global_coarse_k > 0 the coarse pass
  /// then eq. (4) on its best global_coarse_k nodes (the rival of the confidence test is the best
  /// of those outside the exclusion); otherwise SearchRange over the whole database.
  MatchResult SearchGlobal(const uint8_t* query) const;
  /// The exact scan of every node, whatever the codes (benchmarks, tests).
  MatchResult SearchGlobalExact(const uint8_t* query) const;
  /// Coarse pass only: the k nodes of smallest code distance to query (any order) into out.
  /// k <= size(); needs compact codes. No allocation when k <= global search's own k.
  void CoarseCandidates(const uint8_t* query, size_t k, std::vector<uint32_t>* out) const;
  /// Nodes the coarse pass keeps for a global search (0: the exact scan runs).
  size_t CoarseK(size_t wanted) const;

  /// Stateful per-frame matching (window / global policy, sequence score when enabled).
  /// query: num_cameras x descriptor_bytes. Never throws.
  MatchResult Match(const uint8_t* query);
  void Reset();
  bool tracking() const { return tracking_; }
  int last_node() const { return last_node_; }

 private:
  const PlaceDatabase& db_;
  MatcherParams params_;
  double weight_sum_ = 0;
  // Scratch buffers: sized on first use, reused afterwards (no allocation in steady state).
  mutable std::vector<double> scores_;
  mutable std::vector<uint32_t> idx_;
  std::vector<uint32_t> cand_nodes_;
  std::vector<double> cand_scores_;
  mutable std::vector<uint64_t> coarse_;        // (code distance << 32 | node) per node
  mutable std::vector<uint8_t> query_code_;
  mutable std::vector<uint32_t> coarse_nodes_;
  mutable std::vector<double> coarse_scores_;
  bool coarse_all_cameras_ = true;  // every camera has weight > 0: one scan over the whole code
  // Sequence history: per frame slot the query and a lazily filled eq. (4) score per node
  // (valid when stamp == gen, so that recycling a slot costs nothing).
  struct Frame {
    std::vector<uint8_t> query;
    std::vector<double> p;
    std::vector<uint32_t> stamp;
    std::vector<double> d;          // weighted mean L1 distance, filled with p
    std::vector<double> z;          // contrast-normalised score (sequence_contrast_radius > 0)
    std::vector<uint32_t> zstamp;
    uint32_t gen = 0;
  };
  double FrameScore(int tau, size_t k);
  double ContrastScore(int tau, size_t k);
  double SequenceScore(size_t k);
  MatchResult Rank(const std::vector<uint32_t>& nodes, const std::vector<double>& scores, bool global) const;
  MatchResult SequenceSearch(size_t begin, size_t end);
  MatchResult SequenceGlobal();
  std::vector<Frame> history_;
  int64_t frame_ = -1;  // index of the current frame
  bool tracking_ = false;
  int last_node_ = -1;
  int frames_since_global_ = 0;
  int unconfident_ = 0;
};

}  // namespace maploc::placerec
