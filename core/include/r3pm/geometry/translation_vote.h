#pragma once
// Translations that bring a scan onto a model at a fixed rotation, by Hough
// voting: every (scan point, model point) pair votes for the translation that
// lays the one on the other, and the translations with most votes are those
// under which most of the scan lies on the surface. With the rotation right,
// this finds the translation wherever it is: a one-sided scan of a long part
// whose estimate slid along it, by any distance and in any direction, which
// local refinement from the estimate cannot climb out of.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "r3pm/common/types.h"

namespace r3pm {

struct TranslationVoteOptions {
  double cell = 0.04;             // edge of a vote cell (the clouds' units)
  int max_peaks = 8;              // translations returned
  int min_separation = 3;         // between two peaks, in cells (Chebyshev; >= 3)
  Eigen::Index max_source = 256;  // points used of each cloud (evenly strided)
  Eigen::Index max_target = 1024;
  Eigen::Index max_cells = 1 << 20;  // the cell grows until the grid fits (4 MB of counts)
};

struct TranslationPeak {
  Eigen::Vector3f translation;  // add to the source
  int64_t votes = 0;            // pairs within the peak's 3x3x3 cells
};

// Peaks of the vote, most votes first; at most max_peaks, pairwise
// min_separation cells apart, each placed to about a quarter cell by a finer
// vote within its block. Costs max_source x max_target pair visits, twice. Throws
// kInvalidArgument on an empty cloud, a non-finite coordinate or options out
// of range (cell > 0, max_peaks >= 1, min_separation >= 3, max_source and
// max_target >= 1, max_cells >= 27).
std::vector<TranslationPeak> VoteTranslations(const Points& source, const Points& target,
                                              const TranslationVoteOptions& options = {});

}  // namespace r3pm
