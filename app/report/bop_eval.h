#pragma once
/// @file
/// The BOP challenge's pose-error metrics of a results file against a BOP dataset folder (as
/// `binpick export --bop` writes it): MSSD and MSPD average recall, as Hodaň et al. define them
/// ("BOP Challenge 2020 on 6D Object Localization", sec. 2.2; thresholds of the BOP toolkit's
/// eval_bop19_pose.py), symmetries included. VSD is not computed. docs/interop.md#bop.
#include <filesystem>
#include <string>
#include <vector>

namespace binpick::app {

/// What BopEvaluate found.
struct BopScores {
  int targets = 0;                      ///< ground-truth instances at least 10 % visible
  int estimates = 0;                    ///< rows of the results file
  std::vector<double> mssd_thresholds;  ///< fractions of the part's diameter: 0.05 … 0.50
  std::vector<int> mssd_hits;           ///< targets recalled at each
  std::vector<double> mspd_thresholds;  ///< pixels: 5 … 50 × image width / 640
  std::vector<int> mspd_hits;
  double ar_mssd = 0, ar_mspd = 0;  ///< the mean recall over the thresholds
};

/// Scores `results` (a BOP results CSV: scene_id,im_id,obj_id,score,R,t,time; R row-major, t in
/// mm) against the dataset in `dir` (models/, camera.json, test/000000/). Per image and object,
/// the estimates of highest score, as many as there are targets, are matched in score order to
/// the unmatched target of least error below each threshold.
/// @throws std::runtime_error naming the file for a missing or malformed file;
///   std::invalid_argument when the dataset has no target.
BopScores BopEvaluate(const std::filesystem::path& dir, const std::filesystem::path& results);

}  // namespace binpick::app
