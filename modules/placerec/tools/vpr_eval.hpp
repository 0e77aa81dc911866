#pragma once
// VPR-Bench evaluation (Zaffar et al., IJCV 2021; MubarizZaffar/VPR-Bench performance_comparison.py):
// per query the best-scoring reference is a true positive when it is in the query's ground-truth
// list; AUC-PR is the trapezoidal area under the precision-recall curve of sklearn's
// precision_recall_curve over those best-match scores; Recall@N counts queries with a correct
// reference among the N highest scores.
#include <string>
#include <vector>

namespace maploc::placerec {

struct PrCurve {
  std::vector<double> precision, recall, thresholds;  // sklearn order: recall decreasing, ends (1, 0)
};

/// As sklearn.metrics.precision_recall_curve(labels, scores) (higher score = more confident).
PrCurve PrecisionRecallCurve(const std::vector<double>& scores, const std::vector<int>& labels);
/// sklearn.metrics.auc(recall, precision): trapezoids, monotone x in either direction.
double AreaUnderCurve(const std::vector<double>& x, const std::vector<double>& y);
/// AUC-PR of best-match scores; 0 when there is no true positive.
double AucPr(const std::vector<double>& scores, const std::vector<int>& labels);

/// ground_truth[q] = the reference indices that are correct for query q.
using VprGroundTruth = std::vector<std::vector<int>>;
/// CSV `query_index,matching_ref_indices` (indices space separated). Throws maploc::Error.
VprGroundTruth ReadVprGroundTruth(const std::string& csv);
/// A numeric CSV matrix without header (rows x cols). Throws maploc::Error naming the line.
std::vector<double> ReadMatrixCsv(const std::string& csv, int* rows, int* cols);

struct VprMetrics {
  double auc_pr = 0, recall1 = 0, recall5 = 0, recall10 = 0;
  std::vector<int> best;  // best reference per query
};

/// scores: row-major queries x refs, higher = more similar.
VprMetrics EvaluateScoreMatrix(const std::vector<double>& scores, int num_queries, int num_refs,
                               const VprGroundTruth& gt);
/// For a matcher that returns one match and score per query (the sequential mode) plus, for
/// Recall@N, its ranked candidates (best first).
VprMetrics EvaluateMatches(const std::vector<std::vector<int>>& ranked, const std::vector<double>& best_scores,
                           const VprGroundTruth& gt);

}  // namespace maploc::placerec
