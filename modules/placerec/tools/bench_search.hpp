#pragma once
// Global search timings and the compressed search's accuracy for `maploc bench placerec`.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "maploc/common/result.hpp"
#include "maploc/placerec/database.hpp"
#include "maploc/placerec/logistic_fit.hpp"
#include "maploc/placerec/matcher.hpp"
#include "vpr_eval.hpp"

namespace maploc::placerec {

/// Median thread-CPU time of fn(i) over `repeats` calls [ms]; *wall_ms gets the wall median.
double MedianCpuMs(int repeats, const std::function<void(int)>& fn, double* wall_ms = nullptr,
                   std::vector<double>* all_cpu_ms = nullptr);

/// A database of `nodes` x `cameras` made from real descriptors (n_src x B, one camera each):
/// place p = k / 4 draws one source frame r_c per camera (a hash of p and c); node k, camera c
/// interpolates frames r_c, r_c + 1 at (k mod 4) / 4, plus deterministic +-4 noise. Nodes of a
/// place change smoothly, places differ in their tuple of frames. With codes: fitted on this
/// database alone.
PlaceDatabase RealDerivedDatabase(const std::vector<uint8_t>& src, int B, size_t nodes, int cameras,
                                  const CompactCodeParams* codes);
/// The query of node k built the same way from another traversal's descriptors (no noise).
std::vector<uint8_t> RealDerivedQuery(const std::vector<uint8_t>& src, int B, size_t k, int cameras);

struct GlobalTiming {
  size_t nodes = 0;
  double exact_ms = 0, exact_wall_ms = 0;      // eq. (4) on every node
  double global_ms = 0, global_wall_ms = 0;    // compressed: coarse pass + exact on the best K
  double coarse_ms = 0;                        // coarse pass alone (encode + scan + select)
  double encode_ms = 0;                        // the query's codes alone (6 projections)
  double stream_ms = 0;                        // streaming read of the descriptor bytes
  double recall_in_k = 0;                      // exact best inside the coarse top K [fraction]
  double same_best = 0;                        // compressed best == exact best [fraction]
  double exact_place = 0, compressed_place = 0;  // best node in the query's place [fraction]
};

/// The place of node k in a RealDerivedDatabase (its nodes share the tuple of source frames).
size_t RealDerivedPlace(size_t k);

/// Exact / compressed / streaming times on db for the given queries (each node-shaped), made at
/// nodes truth[i].
GlobalTiming TimeGlobalSearch(const PlaceDatabase& db, const std::vector<std::vector<uint8_t>>& queries,
                              const std::vector<size_t>& truth,
                              const MatcherParams& mp, int exact_repeats, int compressed_repeats);

/// Distinctiveness score of the best match (Lowe's ratio test, applied to places): 1 - d_best /
/// d_rival with the rival the best reference outside +-exclusion of the best. Uses only the query's
/// own distances to the database; same ranking of references as -d, different AUC-PR.
VprMetrics RatioScore(const std::vector<double>& neg_dist, int nq, int nr, int exclusion, const VprGroundTruth& gt);

struct SeqOutcome {
  VprMetrics ratio, prob;  // best-match score: the matcher's distinctiveness / its probability
  int globals = 0;
  LogisticFit fit;
};

/// Database of the references (1 camera); logistic fitted on the reference traversal only (same
/// place = index distance 1..2, the ground truth's tolerance; different = >= 3); codes when
/// mp.global_coarse_k > 0; then the matcher over the queries in order.
SeqOutcome RunSequential(const DirdParams& dp, const std::vector<uint8_t>& qd, const std::vector<uint8_t>& rd,
                         const MatcherParams& mp, const VprGroundTruth& gt, const CompactCodeParams& codes);

/// The sequence length fitted on the reference traversal alone: its even frames are the database,
/// its odd frames the queries (a query is correct within one node), the matcher with each length
/// of `lengths`; returns the length of the best AUC-PR (the shortest among ties) and prints the table.
int FitSequenceLengthOnReference(const DirdParams& dp, const std::vector<uint8_t>& rd, const MatcherParams& mp,
                                 const CompactCodeParams& codes, const std::vector<int>& lengths, JsonObject* res);

/// Corridor-style evaluation of the compressed single-image search against the exact one, for a
/// few coarse K: a 1-camera database of the references (codes fitted on them), every query a
/// global search. Prints a table; adds `<prefix>...` keys for the default K.
void EvaluateCompressedSearch(const std::vector<uint8_t>& qd, const std::vector<uint8_t>& rd, int B,
                              const VprGroundTruth& gt, int exclusion, int default_k, const CompactCodeParams& cp,
                              JsonObject* res);

}  // namespace maploc::placerec
