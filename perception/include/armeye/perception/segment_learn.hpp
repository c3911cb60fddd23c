// Learning omega = {T, nu} of the segmentation energy (thesis 3.6, eqs. 3.35-3.37).
//
// Energy-based learning (LeCun et al. 2006; Szummer et al. 2008): for every training object, the
// lowest-energy labelling found by graph cut under the current omega is added to that object's
// constraint set when it is not within a small margin of the truth; omega is then moved by a
// direct (compass) pattern search (Kolda et al. 2003) on log T, log nu so that the true labelling
// has lower energy than every labelling in the constraint sets, by a margin proportional to the
// labellings' Hamming distance (a margin loss, which keeps the problem from the trivial
// T -> 0 or infinity). Repeat until omega stops changing or every cut matches its truth.
//
// Inputs: LearnSample (an ObjectProblem and its true mask on the problem's roi). Output:
// LearnResult. Pure computation; thread-safe.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "armeye/perception/segment.hpp"

namespace armeye {

struct LearnSample {
  ObjectProblem problem;
  cv::Mat truth;  ///< CV_8U roi, non-zero = object; hard constraints are applied on top
};

struct LearnOptions {
  double T0 = 1.0;   ///< start (thesis table 3.4: 1)
  double nu0 = 1.0;  ///< start (thesis table 3.4: 1)
  int max_rounds = 8;
  /// A cut within this share of the free (band) pixels of the truth counts as right; a one-pixel
  /// shift of a boundary already costs about 5 % of a 20-px band.
  double margin_fraction = 0.1;
  double loss_margin = 1.0;  ///< required energy gap per mislabelled pixel
  double step_log10 = 0.5;   ///< first pattern-search step
  double min_step_log10 = 0.02;
  double T_min = 1e-4, T_max = 10.0, nu_min = 1e-2, nu_max = 1e4;

  bool IsValid(std::string* error) const;
};

struct LearnRound {
  double T = 0, nu = 0;
  int wrong = 0;          ///< samples whose cut was not within the margin
  double mean_error = 0;  ///< mean share of mislabelled free pixels
  int constraints = 0;    ///< labellings in all constraint sets after this round
  double objective = 0;   ///< margin loss after the pattern search
};

struct LearnResult {
  double T = 0, nu = 0;
  std::vector<LearnRound> rounds;
  bool converged = false;  ///< every cut within the margin, or omega stopped changing
};

/// Runs the learning loop. Throws std::invalid_argument for invalid options or a sample whose
/// truth does not match its roi.
LearnResult LearnEnergyParams(const std::vector<LearnSample>& samples, const LearnOptions& options);

}  // namespace armeye
