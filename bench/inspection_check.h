#pragma once
// The inspection check of r3pm-bench (docs/BENCHMARKS.md, "Inspection:
// defects"): parts made with a known defect (synth/part_defects.h) are scanned,
// registered to their nominal CAD model through the Registrar with the
// inspection on, as a station does, and the defect's zone must come out of
// tolerance while the rest of the part, and every good part, stays within it.
// The scans are structured-light scans (synth/scan_simulator.h) from views above
// the part, in a frame turned like P2's (Euler angles in [0, max_rotation_deg]).

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "r3pm/pipeline/registrar.h"
#include "r3pm/synth/part_defects.h"

namespace r3pm::bench {

struct InspectionCheckSettings {
  std::vector<PartDefect> defects{PartDefect::kNone, PartDefect::kShiftedFace,
                                  PartDefect::kMissingHole, PartDefect::kBentFlange};
  uint64_t first_seed = 9'000'000;  // parts first_seed, first_seed + 1, ... for every defect
  int parts = 5;
  PartDefectSettings part;
  double tolerance = 0.3;  // mm, the inspection's (InspectionSettings' default)
  // The scanner: depth noise (sigma along the ray, mm), views from above the
  // part (elevation 40-70 degrees, evenly around it), pixels per view.
  double noise_mm = 0.05;
  int views = 3;
  int image_width = 480, image_height = 360;
  double max_rotation_deg = 45.0;
  RegistrationOptions registration;  // its inspection is set by the check
  // Pass: the defect zone's points at least this share out of tolerance, the
  // other points of a defective part at most other_out, of a good part good_out.
  double min_defect_out = 0.9;
  double max_other_out = 0.02;
  double max_good_out = 0.01;
  int min_defect_points = 50;  // a scan that saw fewer of the defect fails
  int build_threads = 1;       // building each CAD model
};

struct InspectionCase {
  PartDefect defect = PartDefect::kNone;
  uint64_t seed = 0;
  std::string description;
  Eigen::Index points = 0, defect_points = 0, border_points = 0, other_points = 0;
  // Shares out of tolerance at the registration's pose, and at the true pose
  // (the inspection alone, without the registration's error).
  double defect_out = 0, other_out = 0;
  double truth_defect_out = 0, truth_other_out = 0;
  double defect_median_mm = 0;  // the defect zone's median |deviation|, registered pose
  std::string verdict;
  double score = 0;
  double rre_deg = 0, pose_error_mm = 0;  // pose_error: RMS displacement of the scan points
  double coverage = 0;
  double register_ms = 0, inspect_ms = 0;
  bool pass = false;        // aligned, and the shares at the registration's pose pass
  bool truth_pass = false;  // the shares at the true pose pass
  std::string failure;      // why it did not pass
  std::string error;        // what the registration threw, if it did
};

struct InspectionDefectSummary {
  PartDefect defect = PartDefect::kNone;
  int cases = 0, passed = 0, truth_passed = 0, aligned = 0;
  double defect_out_min = 0, defect_out_median = 0;
  double other_out_median = 0, other_out_max = 0;
  double truth_other_out_max = 0;
  double coverage_median = 0, pose_error_mm_median = 0;
};

struct InspectionCheckReport {
  std::vector<InspectionCase> cases;
  std::vector<InspectionDefectSummary> defects;
  int passed = 0, truth_passed = 0;
  double wall_s = 0;
};

// Throws r3pm::Error (kInvalidArgument) on bad settings (no defects, no parts,
// shares outside [0, 1], bad part settings).
InspectionCheckReport RunInspectionCheck(const InspectionCheckSettings& settings,
                                         const Registrar& registrar, const R3pmNet* net);

std::string ToMarkdown(const InspectionCheckReport& report, const InspectionCheckSettings& settings,
                       const std::string& command);
nlohmann::ordered_json ToJson(const InspectionCheckReport& report,
                              const InspectionCheckSettings& settings, const std::string& command);

}  // namespace r3pm::bench
