#include "vpr_eval.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numeric>
#include <sstream>

#include "maploc/common/error.hpp"

namespace maploc::placerec {

PrCurve PrecisionRecallCurve(const std::vector<double>& scores, const std::vector<int>& labels) {
  PrCurve c;
  const size_t n = scores.size();
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return scores[a] > scores[b]; });
  // One operating point per distinct score (the last index of each tie group), cumulative counts.
  std::vector<double> tps, fps, thr;
  double tp = 0, fp = 0;
  for (size_t i = 0; i < n; ++i) {
    (labels[order[i]] ? tp : fp) += 1;
    if (i + 1 == n || scores[order[i + 1]] != scores[order[i]]) {
      tps.push_back(tp);
      fps.push_back(fp);
      thr.push_back(scores[order[i]]);
    }
  }
  if (tps.empty() || tps.back() == 0) return c;
  for (size_t i = tps.size(); i-- > 0;) {
    c.precision.push_back(tps[i] / (tps[i] + fps[i]));
    c.recall.push_back(tps[i] / tps.back());
    c.thresholds.push_back(thr[i]);
  }
  c.precision.push_back(1.0);
  c.recall.push_back(0.0);
  return c;
}

double AreaUnderCurve(const std::vector<double>& x, const std::vector<double>& y) {
  double area = 0;
  for (size_t i = 1; i < x.size(); ++i) area += (x[i] - x[i - 1]) * (y[i] + y[i - 1]) / 2;
  return std::fabs(area);  // sklearn negates for a decreasing x; x is monotone here
}

double AucPr(const std::vector<double>& scores, const std::vector<int>& labels) {
  const PrCurve c = PrecisionRecallCurve(scores, labels);
  return c.recall.empty() ? 0.0 : AreaUnderCurve(c.recall, c.precision);
}

VprGroundTruth ReadVprGroundTruth(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw Error("ground truth " + path + ": cannot open (missing file?)");
  VprGroundTruth gt;
  std::string line;
  int line_no = 0;
  while (std::getline(f, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    if (line_no == 1 && line.find("query") != std::string::npos) continue;  // header
    const size_t comma = line.find(',');
    if (comma == std::string::npos)
      throw Error("ground truth " + path + ":" + std::to_string(line_no) + ": expected `query_index,ref ref ...`");
    int q = 0;
    try {
      q = std::stoi(line.substr(0, comma));
    } catch (...) {
      throw Error("ground truth " + path + ":" + std::to_string(line_no) + ": query_index is not an integer");
    }
    if (q != static_cast<int>(gt.size()))
      throw Error("ground truth " + path + ":" + std::to_string(line_no) + ": query_index " + std::to_string(q) +
                  ", expected " + std::to_string(gt.size()) + " (rows in order)");
    std::istringstream ss(line.substr(comma + 1));
    std::vector<int> refs;
    std::string tok;
    while (ss >> tok) {
      try {
        refs.push_back(std::stoi(tok));
      } catch (...) {
        throw Error("ground truth " + path + ":" + std::to_string(line_no) + ": reference index '" + tok +
                    "' is not an integer");
      }
    }
    gt.push_back(refs);
  }
  if (gt.empty()) throw Error("ground truth " + path + ": no rows");
  return gt;
}

std::vector<double> ReadMatrixCsv(const std::string& path, int* rows, int* cols) {
  std::ifstream f(path);
  if (!f) throw Error("matrix " + path + ": cannot open (missing file?)");
  std::vector<double> m;
  std::string line;
  *rows = 0;
  *cols = -1;
  int line_no = 0;
  while (std::getline(f, line)) {
    ++line_no;
    if (line.empty()) continue;
    std::istringstream ss(line);
    std::string tok;
    int n = 0;
    while (std::getline(ss, tok, ',')) {
      try {
        m.push_back(std::stod(tok));
      } catch (...) {
        throw Error("matrix " + path + ":" + std::to_string(line_no) + ": '" + tok + "' is not a number");
      }
      ++n;
    }
    if (*cols >= 0 && n != *cols)
      throw Error("matrix " + path + ":" + std::to_string(line_no) + ": " + std::to_string(n) + " columns, expected " +
                  std::to_string(*cols));
    *cols = n;
    ++*rows;
  }
  if (*rows == 0) throw Error("matrix " + path + ": empty");
  return m;
}

namespace {
bool Correct(const VprGroundTruth& gt, int q, int ref) {
  return std::find(gt[q].begin(), gt[q].end(), ref) != gt[q].end();
}
}  // namespace

VprMetrics EvaluateMatches(const std::vector<std::vector<int>>& ranked, const std::vector<double>& best_scores,
                           const VprGroundTruth& gt) {
  if (ranked.size() != gt.size() || best_scores.size() != gt.size())
    throw Error("VPR evaluation: " + std::to_string(ranked.size()) + " queries but " + std::to_string(gt.size()) +
                " ground-truth rows");
  VprMetrics m;
  std::vector<int> labels;
  const double nq = static_cast<double>(gt.size());
  for (size_t q = 0; q < gt.size(); ++q) {
    const auto& r = ranked[q];
    m.best.push_back(r.empty() ? -1 : r[0]);
    labels.push_back(!r.empty() && Correct(gt, static_cast<int>(q), r[0]) ? 1 : 0);
    auto hit_within = [&](size_t n) {
      for (size_t i = 0; i < std::min(n, r.size()); ++i)
        if (Correct(gt, static_cast<int>(q), r[i])) return 1.0;
      return 0.0;
    };
    m.recall1 += hit_within(1) / nq;
    m.recall5 += hit_within(5) / nq;
    m.recall10 += hit_within(10) / nq;
  }
  m.auc_pr = AucPr(best_scores, labels);
  return m;
}

VprMetrics EvaluateScoreMatrix(const std::vector<double>& s, int nq, int nr, const VprGroundTruth& gt) {
  if (static_cast<int>(gt.size()) != nq || s.size() != static_cast<size_t>(nq) * nr)
    throw Error("VPR evaluation: score matrix " + std::to_string(nq) + "x" + std::to_string(nr) + " vs " +
                std::to_string(gt.size()) + " ground-truth rows");
  std::vector<std::vector<int>> ranked(nq);
  std::vector<double> best(nq);
  for (int q = 0; q < nq; ++q) {
    const double* row = &s[static_cast<size_t>(q) * nr];
    std::vector<int> idx(nr);
    std::iota(idx.begin(), idx.end(), 0);
    const int top = std::min(nr, 10);
    // Ties broken by the lower index, as numpy's argmax.
    std::partial_sort(idx.begin(), idx.begin() + top, idx.end(),
                      [&](int a, int b) { return row[a] > row[b] || (row[a] == row[b] && a < b); });
    ranked[q].assign(idx.begin(), idx.begin() + top);
    best[q] = row[idx[0]];
  }
  return EvaluateMatches(ranked, best, gt);
}

}  // namespace maploc::placerec
