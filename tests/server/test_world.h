#pragma once
// What every server test shares, made once per test run: the bundled CAD library and
// sample scan (with its known pose), a weights file, the
// same model and library loaded in-process for offline comparisons, and one
// in-process server on a random loopback port.

#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "r3pm/pipeline/cad_library.h"
#include "r3pm/pipeline/registrar.h"
#include "r3pm/v1/registration.grpc.pb.h"
#include "server/server.h"
#include "support/temp_dir.h"

namespace r3pm::testing {

struct TestWorld {
  TempDir dir;
  std::filesystem::path cad_dir, model_path, scan_path;
  PointCloud scan;            // the sample scan (as written to scan_path)
  Eigen::Matrix4d scan_pose;  // CAD -> scan frame the sample was made with
  std::shared_ptr<const R3pmNet> net;
  std::unique_ptr<Registrar> registrar;
  CadLibrary library;  // loaded like the server loads it
  std::string cad_id = "angle_bracket";
  std::shared_ptr<const server::ServingAssets> assets;
};

// Built on first use.
TestWorld& World();

// The configuration of the shared server: loopback, random ports, 2 workers,
// small limits so that tests can reach them.
server::ServerConfig TestConfig();
inline constexpr int kTestWorkers = 2;
inline constexpr int kTestMaxInflight = 3;
inline constexpr uint64_t kTestMaxScanPoints = 50'000;
inline constexpr int kTestMaxMessageBytes = 1 << 20;
inline constexpr std::chrono::milliseconds kTestUploadIdleTimeout{2000};
inline constexpr std::chrono::milliseconds kTestUploadTimeLimit{6000};
inline constexpr int kTestMaxUploadsPerPeer = 24;

// The shared server, started by the test environment: in-process (test_server),
// or the r3pm-server binary run with TestConfig()'s settings as flags
// (test_server_binary, R3PM_TEST_SERVER_BINARY_MODE), so that the request
// suites also hold for the program operators deploy.
class SharedServerPorts {
 public:
  virtual ~SharedServerPorts() = default;
  virtual int port() const = 0;
  virtual int metrics_port() const = 0;
};
const SharedServerPorts& SharedServer();
std::string SharedAddress();
std::unique_ptr<v1::Registration::Stub> NewStub(const std::string& address);

// A surface sample of the CAD part moved by `pose`, n points.
PointCloud MakeScan(const std::string& part, const Eigen::Matrix4d& pose, Eigen::Index n,
                    uint64_t seed);
v1::ScanHeader Header(const std::string& cad_id, const std::string& request_id = "",
                      uint64_t seed = 0);

// What the request suites send after each bad request, to show the server still
// serves: a 300-point scan of the square peg and a header ("after-error") for a
// quick registration (3 iterations, 128 points).
struct QuickRequest {
  v1::ScanHeader header;
  PointCloud scan;
};
QuickRequest AfterErrorRequest();

// The offline result for the sample scan with the server's default options
// (and the inspection, when given).
RegistrationResult OfflineResult(const PointCloud& scan, const std::string& cad_id, uint64_t seed,
                                 const std::optional<InspectionSettings>& inspection = {});

}  // namespace r3pm::testing
