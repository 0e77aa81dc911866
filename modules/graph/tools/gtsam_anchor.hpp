#pragma once
// `bench graph --anchor-gtsam`: GTSAM's Levenberg-Marquardt on the same file, run in the same
// benchmark through tools/gtsam_anchor.py in a Python that has `pip install gtsam==4.3.0`. GTSAM is
// never linked into the project: the anchor is a separate process, optional and out of tree.
#include <string>

namespace maploc::graph {

/// The Python the anchor runs in by default: ${MAPLOC_VENV:-<project>/.venv}/bin/python.
std::string DefaultAnchorPython();

/// One file solved by GTSAM (chi2 with the project's definition, sum e^T Omega e over the file's edges).
struct GtsamRun {
  std::string skipped;  // why the file was not solved (landmarks, not g2o); empty when it was
  std::string init;     // what LM started from: "file", "lago (odometric path)", "lago (spanning tree)"
  double time_ms = 0;   // initialisation + LM construction + optimize(), median of the repeats [ms]
  double cpu_ms = 0;    // the same span in CPU time of the Python process (all threads) [ms]
  double init_ms = 0;   // the initialisation alone (lago), median of the repeats [ms]
  int iterations = 0;
  double chi2_initial = 0, chi2_start = 0, chi2 = 0;  // the file's values, LM's start, LM's result
  /// GTSAM's own cost (2 x error(), Logmap residuals, prior left out) at its result and at ours.
  double chi2_gtsam_local = 0, ours_chi2_gtsam_local = 0;
};

class GtsamAnchor {
 public:
  /// Checks that `python` runs and imports gtsam; throws Error (what to pip install) otherwise.
  explicit GtsamAnchor(std::string python);
  const std::string& version() const { return version_; }
  const std::string& python() const { return python_; }
  /// LM from the file's values (lago false) or from gtsam.lago.initialize (lago true); GTSAM's
  /// cost is also evaluated at `ours` (a g2o file of our result) unless it is empty.
  /// Throws Error when the script fails on the file (its last stderr line in the message).
  GtsamRun Run(const std::string& file, int repeats, bool lago, const std::string& ours = "") const;

 private:
  std::string python_, script_, version_;
};

}  // namespace maploc::graph
