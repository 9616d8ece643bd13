// r3pm-client: registers scans with an r3pm server and queries it.
//   r3pm-client register --server host:port --cad ID SCAN [--json]
//   r3pm-client stream --server host:port --cad ID SCAN... [--json]
//   r3pm-client list | info | health [--wait SECONDS]
// Exit code 0 on success; on failure 1 and "error: <STATUS_NAME>: <message>" on
// stderr (2 for a bad command line, an unreadable scan file or a bad TLS/token file).

#include <grpcpp/grpcpp.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <iostream>
#include <thread>

#include "client/channel.h"
#include "client/result_format.h"
#include "client/scan_upload.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/v1/status_name.h"

namespace {

using r3pm::v1::StatusCodeName;

struct RequestFlags {
  std::string cad_id, unit, refine, coarse, request_id;
  int iterations = 0, points = 0;
  double tolerance = 0;
  uint64_t seed = 0;
  std::vector<double> initial_guess;
  int64_t chunk_points = r3pm::client::kDefaultChunkPoints;
};

r3pm::v1::LengthUnit ParseUnit(const std::string& text) {
  if (text.empty()) return r3pm::v1::LENGTH_UNIT_UNSPECIFIED;
  if (text == "mm") return r3pm::v1::LENGTH_UNIT_MILLIMETRE;
  if (text == "cm") return r3pm::v1::LENGTH_UNIT_CENTIMETRE;
  if (text == "m") return r3pm::v1::LENGTH_UNIT_METRE;
  return r3pm::v1::LENGTH_UNIT_INCH;  // "inch", the only other value CLI11 lets through
}

r3pm::v1::ScanHeader MakeHeader(const RequestFlags& f, const std::string& request_id) {
  r3pm::v1::ScanHeader header;
  header.set_cad_id(f.cad_id);
  header.set_request_id(request_id);
  header.set_unit(ParseUnit(f.unit));
  auto* o = header.mutable_options();
  o->set_iterations(f.iterations);
  o->set_points(f.points);
  o->set_tolerance(f.tolerance);
  o->set_seed(f.seed);
  if (f.refine == "gicp") o->set_refine(r3pm::v1::FINE_METHOD_GICP);
  if (f.refine == "icp") o->set_refine(r3pm::v1::FINE_METHOD_ICP);
  if (f.refine == "none") o->set_refine(r3pm::v1::FINE_METHOD_NONE);
  if (f.coarse == "r3pm") o->set_coarse_method(r3pm::v1::COARSE_METHOD_R3PM);
  if (f.coarse == "none") o->set_coarse_method(r3pm::v1::COARSE_METHOD_NONE);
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

int Fail(const grpc::Status& status) {
  std::cerr << "error: " << StatusCodeName(status.error_code()) << ": " << status.error_message()
            << "\n";
  return 1;
}

void SetDeadline(grpc::ClientContext& context, double timeout_s) {
  if (timeout_s > 0) {
    context.set_deadline(std::chrono::system_clock::now() +
                         std::chrono::microseconds(static_cast<int64_t>(timeout_s * 1e6)));
  }
}

std::string RequestIdFor(const RequestFlags& f, size_t index, size_t count) {
  if (f.request_id.empty() || count == 1) return f.request_id;
  return f.request_id + "-" + std::to_string(index);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"r3pm-client: register 3D scans with an r3pm server"};
  app.set_version_flag("--version", R3PM_VERSION);
  app.require_subcommand(1);
  r3pm::client::ConnectionSettings connection;
  r3pm::client::AddConnectionFlags(app, connection);
  bool json = false;
  double timeout_s = 0;
  app.add_flag("--json", json, "Print results as JSON (one object per line)");
  app.add_option("--timeout", timeout_s, "Deadline of each call in seconds (0 = none)");

  RequestFlags flags;
  std::vector<std::string> scans;
  CLI::App* reg = app.add_subcommand("register", "Register one scan file");
  AddRequestFlags(*reg, flags);
  reg->add_option("SCAN", scans, "Scan file (.ply .pcd .xyz ...)")->required()->expected(1);
  CLI::App* stream = app.add_subcommand("stream", "Register many scan files over one stream");
  AddRequestFlags(*stream, flags);
  stream->add_option("SCANS", scans, "Scan files, registered in this order")->required();
  app.add_subcommand("list", "List the server's CAD models");
  app.add_subcommand("info", "Show the server's model, build and limits");
  CLI::App* health = app.add_subcommand("health", "Health check; exit 0 only when SERVING");
  std::string health_service;
  double wait_s = 0;
  health->add_option("--service", health_service, "Service name ('' = the whole server)");
  health->add_option("--wait", wait_s, "Poll up to this many seconds for SERVING");
  // Subcommand options may also be written before the subcommand's own ones.
  for (CLI::App* sub : app.get_subcommands({})) sub->fallthrough();

  CLI11_PARSE(app, argc, argv);

  std::shared_ptr<grpc::Channel> channel;
  try {
    channel = r3pm::client::MakeChannel(connection);
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }
  r3pm::v1::Registration::Stub stub(channel);

  if (reg->parsed() || stream->parsed()) {
    std::vector<r3pm::PointCloud> clouds;
    for (const std::string& path : scans) {
      try {
        clouds.push_back(r3pm::ReadPointCloud(path));
      } catch (const std::exception& e) {
        std::cerr << "error: " << e.what() << "\n";
        return 2;
      }
    }
    if (reg->parsed()) {
      grpc::ClientContext context;
      SetDeadline(context, timeout_s);
      r3pm::v1::RegistrationResult result;
      const grpc::Status status =
          r3pm::client::RegisterScan(stub, context, MakeHeader(flags, flags.request_id),
                                     clouds[0].points, &result, flags.chunk_points);
      if (!status.ok()) return Fail(status);
      std::cout << (json ? r3pm::client::ToJson(result) + "\n"
                         : r3pm::client::FormatResult(result));
      return 0;
    }
    grpc::ClientContext context;
    SetDeadline(context, timeout_s);
    auto rw = stub.RegisterStream(&context);
    // Results come back in order; reading them on another thread lets the server
    // work on scan k while scan k+1 is still being sent.
    int failures = 0;
    size_t received = 0;
    std::thread reader([&] {
      r3pm::v1::RegistrationResult result;
      while (rw->Read(&result)) {
        ++received;
        if (result.has_failure()) ++failures;
        std::cout << (json ? r3pm::client::ToJson(result) + "\n"
                           : r3pm::client::FormatResult(result))
                  << std::flush;
      }
    });
    for (size_t i = 0; i < clouds.size(); ++i) {
      const auto header = MakeHeader(flags, RequestIdFor(flags, i, clouds.size()));
      if (!r3pm::client::ForEachScanChunk(
              header, clouds[i].points, flags.chunk_points,
              [&](const r3pm::v1::ScanChunk& chunk) { return rw->Write(chunk); }))
        break;
    }
    rw->WritesDone();
    reader.join();
    const grpc::Status status = rw->Finish();
    if (!status.ok()) return Fail(status);
    if (received != clouds.size()) {
      std::cerr << "error: " << received << " results for " << clouds.size() << " scans\n";
      return 1;
    }
    if (failures > 0) {
      std::cerr << "error: " << failures << " of " << clouds.size() << " scans failed\n";
      return 1;
    }
    return 0;
  }

  if (app.got_subcommand("list")) {
    grpc::ClientContext context;
    SetDeadline(context, timeout_s);
    r3pm::v1::ListCadModelsResponse response;
    const grpc::Status status = stub.ListCadModels(&context, {}, &response);
    if (!status.ok()) return Fail(status);
    std::cout << (json ? r3pm::client::ToJson(response) + "\n"
                       : r3pm::client::FormatCadModels(response));
    return 0;
  }
  if (app.got_subcommand("info")) {
    grpc::ClientContext context;
    SetDeadline(context, timeout_s);
    r3pm::v1::ServerInfo response;
    const grpc::Status status = stub.GetServerInfo(&context, {}, &response);
    if (!status.ok()) return Fail(status);
    std::cout << (json ? r3pm::client::ToJson(response) + "\n"
                       : r3pm::client::FormatServerInfo(response));
    return 0;
  }

  // health. While waiting, every attempt gets a fresh channel and a short deadline:
  // a channel that met a refused connection (server not yet listening) can hold
  // its next calls until their deadline.
  const auto give_up = std::chrono::steady_clock::now() +
                       std::chrono::microseconds(static_cast<int64_t>(wait_s * 1e6));
  for (;;) {
    auto attempt_channel = wait_s > 0 ? r3pm::client::MakeChannel(connection) : channel;
    auto health_stub = grpc::health::v1::Health::NewStub(attempt_channel);
    grpc::ClientContext context;
    SetDeadline(context, timeout_s > 0 ? timeout_s : (wait_s > 0 ? 1.0 : 5.0));
    grpc::health::v1::HealthCheckRequest request;
    request.set_service(health_service);
    grpc::health::v1::HealthCheckResponse response;
    const grpc::Status status = health_stub->Check(&context, request, &response);
    const bool serving =
        status.ok() && response.status() == grpc::health::v1::HealthCheckResponse::SERVING;
    if (serving || std::chrono::steady_clock::now() >= give_up) {
      if (!status.ok()) return Fail(status);
      const std::string name =
          grpc::health::v1::HealthCheckResponse::ServingStatus_Name(response.status());
      std::cout << (json ? "{\"status\":\"" + name + "\"}" : name) << "\n";
      return serving ? 0 : 1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}
