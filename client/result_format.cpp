#include "client/result_format.h"

#include <google/protobuf/util/json_util.h>

#include <cctype>
#include <cstdio>
#include <sstream>

namespace r3pm::client {

namespace {

const char* UnitName(v1::LengthUnit unit) {
  switch (unit) {
    case v1::LENGTH_UNIT_MILLIMETRE:
      return "mm";
    case v1::LENGTH_UNIT_CENTIMETRE:
      return "cm";
    case v1::LENGTH_UNIT_METRE:
      return "m";
    case v1::LENGTH_UNIT_INCH:
      return "inch";
    default:
      return "";
  }
}

std::string Fixed(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value);
  return buffer;
}

// A part's verified symmetry, in words.
std::string SymmetryText(const v1::CadModelInfo& m) {
  std::ostringstream out;
  if (m.turned_axis_size() == 3) {
    out << "turned about (" << Fixed(m.turned_axis(0), 3) << ", " << Fixed(m.turned_axis(1), 3)
        << ", " << Fixed(m.turned_axis(2), 3) << ")"
        << (m.symmetry_rotations() >= 2 ? " and end for end" : "");
  } else if (m.symmetry_rotations() == 0) {
    out << "symmetry not determined";
  } else if (m.symmetry_rotations() == 1) {
    out << "no symmetry";
  } else {
    out << "symmetry " << m.symmetry_rotations() << " rotations";
  }
  return out.str();
}

}  // namespace

std::string ToJson(const google::protobuf::Message& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  options.always_print_primitive_fields = true;
  std::string json;
  (void)google::protobuf::util::MessageToJsonString(message, &json, options);
  return json;
}

std::string FormatResult(const v1::RegistrationResult& r) {
  std::ostringstream out;
  if (r.has_failure()) {
    out << "scan " << r.scan_index() << " (" << r.request_id() << "): " << r.failure().code_name()
        << ": " << r.failure().message() << "\n";
    return out.str();
  }
  const std::string unit = UnitName(r.unit());
  out << "cad_id " << r.cad_id() << "  request_id " << r.request_id() << "  model "
      << r.model_version() << "\n";
  out << "transform (scan -> CAD, " << unit << "):\n";
  for (int row = 0; row < 4 && r.transform().matrix_size() == 16; ++row) {
    out << "  ";
    for (int col = 0; col < 4; ++col) {
      out << (col ? " " : "") << Fixed(r.transform().matrix(4 * row + col), 6);
    }
    out << "\n";
  }
  out << "fitness " << Fixed(r.fitness(), 4) << "  inlier_rmse "
      << (r.inlier_rmse_defined() ? Fixed(r.inlier_rmse(), 4) + " " + unit
                                  : "undefined (no inliers)")
      << "  chamfer " << Fixed(r.chamfer_distance(), 4) << " " << unit << "  tolerance "
      << Fixed(r.tolerance(), 4) << " " << unit << "  inliers " << r.inlier_count() << "\n";
  if (r.has_verdict()) {
    std::string status = v1::VerdictStatus_Name(r.verdict().status());
    status = status.substr(status.rfind('_') + 1);
    for (char& c : status) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    out << "verdict " << status << "  score " << Fixed(r.verdict().score(), 3) << "  margin "
        << Fixed(r.verdict().margin(), 3) << "  (" << r.hypotheses().tried() << " hypotheses)\n";
  }
  out << "points received " << r.points_received() << ", non-finite dropped "
      << r.non_finite_dropped() << ", used " << r.points_used() << "\n";
  const v1::StageTimes& t = r.stage_times();
  out << "times (ms): receive " << Fixed(t.receive_ms(), 1) << ", queue " << Fixed(t.queue_ms(), 1)
      << ", preprocess " << Fixed(t.preprocess_ms(), 1) << ", coarse " << Fixed(t.coarse_ms(), 1)
      << ", fine " << Fixed(t.fine_ms(), 1) << ", evaluate " << Fixed(t.evaluate_ms(), 1)
      << ", total " << Fixed(t.total_ms(), 1) << "\n";
  return out.str();
}

std::string FormatCadModels(const v1::ListCadModelsResponse& models) {
  std::ostringstream out;
  for (const v1::CadModelInfo& m : models.models()) {
    out << m.cad_id() << "  " << m.source_file() << "  unit " << UnitName(m.unit())
        << "  bbox diagonal " << Fixed(m.bounding_box_diagonal(), 2) << "  triangles "
        << m.mesh_triangles() << "  " << SymmetryText(m) << "\n";
  }
  return out.str();
}

std::string FormatServerInfo(const v1::ServerInfo& info) {
  std::ostringstream out;
  out << "model " << info.model_version() << "  checksum "
      << (info.weights_checksum().empty() ? "(built-in weights)" : info.weights_checksum()) << "\n";
  out << "architecture " << info.architecture().variant() << ", features";
  for (int w : info.architecture().feature_widths()) out << " " << w;
  out << ", global feature " << info.architecture().global_feature() << ", sinkhorn iterations "
      << info.architecture().sinkhorn_iterations() << "\n";
  out << "build " << info.build().version() << " (" << info.build().build_type() << ", "
      << info.build().compiler() << ", gRPC " << info.build().grpc_version() << ")\n";
  out << "CAD library " << info.cad_library().directory() << ": "
      << info.cad_library().model_count() << " models";
  for (const std::string& id : info.cad_library().cad_ids()) out << " " << id;
  out << "\n";
  for (const std::string& p : info.cad_library().load_problems()) out << "  skipped " << p << "\n";
  out << "limits: " << info.limits().max_scan_points() << " points per scan, "
      << info.limits().max_message_bytes() << " bytes per message, " << info.limits().max_inflight()
      << " in flight, " << info.limits().workers() << " workers\n";
  return out.str();
}

}  // namespace r3pm::client
