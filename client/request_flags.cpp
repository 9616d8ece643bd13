#include "client/request_flags.h"

#include <CLI/CLI.hpp>

namespace r3pm::client {
namespace {

v1::LengthUnit ParseUnit(const std::string& text) {
  if (text.empty()) return v1::LENGTH_UNIT_UNSPECIFIED;
  if (text == "mm") return v1::LENGTH_UNIT_MILLIMETRE;
  if (text == "cm") return v1::LENGTH_UNIT_CENTIMETRE;
  if (text == "m") return v1::LENGTH_UNIT_METRE;
  return v1::LENGTH_UNIT_INCH;  // "inch", the only other value CLI11 lets through
}

}  // namespace

v1::ScanHeader MakeHeader(const RequestFlags& f, const std::string& request_id) {
  v1::ScanHeader header;
  header.set_cad_id(f.cad_id);
  header.set_request_id(request_id);
  header.set_unit(ParseUnit(f.unit));
  auto* o = header.mutable_options();
  o->set_iterations(f.iterations);
  o->set_points(f.points);
  o->set_tolerance(f.tolerance);
  o->set_seed(f.seed);
  if (f.refine == "gicp") o->set_refine(v1::FINE_METHOD_GICP);
  if (f.refine == "icp") o->set_refine(v1::FINE_METHOD_ICP);
  if (f.refine == "none") o->set_refine(v1::FINE_METHOD_NONE);
  if (f.coarse == "r3pm") o->set_coarse_method(v1::COARSE_METHOD_R3PM);
  if (f.coarse == "none") o->set_coarse_method(v1::COARSE_METHOD_NONE);
  if (!f.initial_guess.empty()) {
    for (double v : f.initial_guess) o->mutable_initial_guess()->add_matrix(v);
  }
  return header;
}

void AddRequestFlags(CLI::App& command, RequestFlags& f) {
  command.add_option("--cad", f.cad_id, "CAD model id (see 'list')")->required();
  command.add_option("--unit", f.unit, "Unit of the scan; default: the CAD model's")
      ->check(CLI::IsMember({"mm", "cm", "m", "inch"}));
  command.add_option("--iterations", f.iterations, "Coarse iterations (0 = server default)");
  command.add_option("--points", f.points, "Network points (0 = server default)");
  command.add_option("--tolerance", f.tolerance, "Inlier distance in scan units (0 = default)");
  command.add_option("--refine", f.refine, "Refinement: gicp, icp or none")
      ->check(CLI::IsMember({"gicp", "icp", "none"}));
  command.add_option("--coarse", f.coarse, "Coarse method: r3pm or none")
      ->check(CLI::IsMember({"r3pm", "none"}));
  command.add_option("--seed", f.seed, "Subsampling seed");
  command
      .add_option("--initial-guess", f.initial_guess,
                  "Initial scan -> CAD transform: 16 numbers, row-major")
      ->expected(16)
      ->delimiter(',');
  command.add_option("--request-id", f.request_id, "Request id (default: the server assigns one)");
  command.add_option("--chunk-points", f.chunk_points, "Points per message")
      ->check(CLI::Range(int64_t{1}, int64_t{1} << 24));
}

std::string RequestIdFor(const RequestFlags& f, size_t index, size_t count) {
  if (f.request_id.empty() || count == 1) return f.request_id;
  return f.request_id + "-" + std::to_string(index);
}

}  // namespace r3pm::client
