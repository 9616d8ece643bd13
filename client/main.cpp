// r3pm-client: registers scans with an r3pm server and queries it.
//   r3pm-client register --server host:port --cad ID SCAN [--json]
//   r3pm-client stream --server host:port --cad ID SCAN... [--json]
//   r3pm-client load --server TARGET --cad ID SCAN --requests N|--duration S
//               [--concurrency C | --rate R] [--json]
//   r3pm-client list | info | health [--wait SECONDS]
// Exit code 0 on success; on failure 1 and "error: <STATUS_NAME>: <message>" on
// stderr (2 for a bad command line, an unreadable scan file or a bad TLS/token file).

#include <grpcpp/grpcpp.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <iostream>
#include <thread>

#include "client/channel.h"
#include "client/load_generator.h"
#include "client/request_flags.h"
#include "client/result_format.h"
#include "client/scan_upload.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/v1/status_name.h"

namespace {

using r3pm::client::AddRequestFlags;
using r3pm::client::MakeHeader;
using r3pm::client::RequestFlags;
using r3pm::client::RequestIdFor;
using r3pm::v1::StatusCodeName;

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
  CLI::App* load = app.add_subcommand("load", "Load test: Register calls with one scan, bounded");
  AddRequestFlags(*load, flags);
  r3pm::client::LoadSettings load_settings;
  r3pm::client::AddLoadFlags(*load, load_settings);
  load->add_option("SCAN", scans, "Scan file sent by every request")->required()->expected(1);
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

  if (load->parsed()) {
    // A load test spreads over every address of the target unless told otherwise.
    if (app.get_option("--lb")->count() == 0) connection.load_balancing = "round_robin";
    if (timeout_s > 0) load_settings.timeout_s = timeout_s;
    load_settings.chunk_points = flags.chunk_points;
    if (const std::string problem = r3pm::client::LoadSettingsProblem(load_settings);
        !problem.empty()) {
      std::cerr << "error: " << problem << "\n";
      return 2;
    }
  }
  if (reg->parsed() || stream->parsed() || load->parsed()) {
    std::vector<r3pm::PointCloud> clouds;
    for (const std::string& path : scans) {
      try {
        clouds.push_back(r3pm::ReadPointCloud(path));
      } catch (const std::exception& e) {
        std::cerr << "error: " << e.what() << "\n";
        return 2;
      }
    }
    if (load->parsed()) {
      const auto report = r3pm::client::RunLoad(
          connection, load_settings,
          [&](int64_t i) {
            return MakeHeader(flags, RequestIdFor(flags, static_cast<size_t>(i), 0));
          },
          clouds[0].points);
      std::cout << (json ? r3pm::client::LoadReportJson(report) + "\n"
                         : r3pm::client::FormatLoadReport(report));
      return report.failed > 0 ? 1 : 0;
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
