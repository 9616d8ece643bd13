#include "test_world.h"

#include <grpcpp/grpcpp.h>
#include <signal.h>

#include <map>
#include <mutex>

#include "grpc/health/v1/health.grpc.pb.h"
#include "process.h"
#include "r3pm/geometry/sampling.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/io/transform_io.h"
#include "r3pm/net/weights.h"
#include "r3pm/synth/cad_parts.h"
#include "server/request_log.h"

namespace r3pm::testing {

namespace {

constexpr int kMeshResolution = 40;  // coarse meshes: fast to generate, still part-shaped

const TriangleMesh& PartMesh(const std::string& name) {
  static std::mutex mutex;
  static std::map<std::string, TriangleMesh> meshes;
  std::lock_guard lock(mutex);
  auto it = meshes.find(name);
  if (it != meshes.end()) return it->second;
  for (CranfieldPart part : AllCranfieldParts()) {
    if (PartName(part) == name) {
      return meshes.emplace(name, GenerateCranfieldPart(part, kMeshResolution)).first->second;
    }
  }
  throw std::runtime_error("no Cranfield part named " + name);
}

class InProcessServer final : public SharedServerPorts {
 public:
  InProcessServer() : server_(TestConfig()) {
    server_.Start();
    server_.LoadAssets();
  }
  int port() const override { return server_.port(); }
  int metrics_port() const override { return server_.metrics_port(); }

 private:
  server::R3pmServer server_;
};

class BinaryServer final : public SharedServerPorts {
 public:
  BinaryServer() : port_(FreePort()), metrics_port_(FreePort()), process_(Arguments(), Log()) {
    const std::string address = "127.0.0.1:" + std::to_string(port_);
    auto health = grpc::health::v1::Health::NewStub(
        grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
    for (int attempt = 0; attempt < 1200;
         ++attempt) {  // up to 60 s (a sanitized build loads slowly)
      grpc::ClientContext context;
      context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(1));
      grpc::health::v1::HealthCheckResponse response;
      if (health->Check(&context, {}, &response).ok() &&
          response.status() == grpc::health::v1::HealthCheckResponse::SERVING)
        return;
      if (process_.Wait(std::chrono::milliseconds(50)))
        throw std::runtime_error("r3pm-server exited at start; see " + Log().string());
    }
    throw std::runtime_error("r3pm-server never became SERVING; see " + Log().string());
  }
  ~BinaryServer() override {
    process_.Signal(SIGTERM);
    process_.Wait(std::chrono::seconds(30));
  }
  int port() const override { return port_; }
  int metrics_port() const override { return metrics_port_; }

 private:
  static std::filesystem::path Log() { return World().dir / "shared-server-binary.log"; }
  // TestConfig() as the binary's flags.
  std::vector<std::string> Arguments() const {
    const server::ServerConfig c = TestConfig();
    const auto seconds = [](std::chrono::milliseconds ms) {
      return std::to_string(ms.count() / 1e3);
    };
    return {R3PM_SERVER_BINARY,
            "--address",
            "127.0.0.1:" + std::to_string(port_),
            "--metrics-address",
            "127.0.0.1:" + std::to_string(metrics_port_),
            "--model",
            c.model.string(),
            "--cad-dir",
            c.cad_dir.string(),
            "--workers",
            std::to_string(c.workers),
            "--hypothesis-budget-ms",
            std::to_string(c.hypothesis_budget_ms),
            "--max-inflight",
            std::to_string(c.max_inflight),
            "--max-scan-points",
            std::to_string(c.max_scan_points),
            "--max-message-bytes",
            std::to_string(c.max_message_bytes),
            "--upload-idle-timeout",
            seconds(kTestUploadIdleTimeout),
            "--upload-time-limit",
            seconds(kTestUploadTimeLimit),
            "--max-uploads-per-peer",
            std::to_string(c.max_uploads_per_peer),
            "--shutdown-grace",
            std::to_string(c.shutdown_grace_s),
            "--log-format",
            "json"};
  }

  int port_, metrics_port_;
  ChildProcess process_;
};

std::unique_ptr<SharedServerPorts>& SharedServerSlot() {
  static std::unique_ptr<SharedServerPorts> server;
  return server;
}

// Starts the shared server before the first test and drains it after the last.
class ServerEnvironment final : public ::testing::Environment {
 public:
  void SetUp() override {
    server::ConfigureLogging(server::LogFormat::kText, "warn");
    World();
#ifdef R3PM_TEST_SERVER_BINARY_MODE
    SharedServerSlot() = std::make_unique<BinaryServer>();
#else
    SharedServerSlot() = std::make_unique<InProcessServer>();
#endif
  }
  void TearDown() override {
    SharedServerSlot().reset();
  }
};

const auto* const kEnvironment = ::testing::AddGlobalTestEnvironment(new ServerEnvironment);

}  // namespace

PointCloud MakeScan(const std::string& part, const Eigen::Matrix4d& pose, Eigen::Index n,
                    uint64_t seed) {
  PointCloud cloud;
  const Points surface = SampleSurfaceUniform(PartMesh(part), n, seed).points;
  cloud.points = (pose.cast<float>().topLeftCorner<3, 3>() * surface).colwise() +
                 pose.cast<float>().topRightCorner<3, 1>();
  return cloud;
}

TestWorld& World() {
  static TestWorld* world = [] {
    auto* w = new TestWorld;
    // The bundled CAD library and sample scan: the service is tested on what it ships.
    w->cad_dir = std::filesystem::path(R3PM_SOURCE_DIR) / "models" / "cad";
    Weights weights = RandomWeights(PaperArchitecture(), 3);
    weights.model_version = "test-seed-3";
    w->model_path = w->dir / "model.r3w";
    SaveWeights(w->model_path, weights);

    const auto samples = std::filesystem::path(R3PM_SOURCE_DIR) / "models" / "samples";
    const Eigen::Matrix4d scan_to_cad = ReadTransform(samples / "angle_bracket_scan.pose.txt");
    w->scan_pose = Eigen::Matrix4d::Identity();
    w->scan_pose.topLeftCorner<3, 3>() = scan_to_cad.topLeftCorner<3, 3>().transpose();
    w->scan_pose.topRightCorner<3, 1>() =
        -w->scan_pose.topLeftCorner<3, 3>() * scan_to_cad.topRightCorner<3, 1>();
    w->scan_path = samples / "angle_bracket_scan.ply";
    w->scan = ReadPointCloud(w->scan_path);  // exactly what a client will send

    w->net = R3pmNet::Load(w->model_path);
    w->registrar = std::make_unique<Registrar>(w->net);
    CadLibrarySettings settings;
    settings.threads = kTestWorkers;  // as the server loads it
    w->library = CadLibrary::LoadDirectory(w->cad_dir, w->net.get(), settings);
    return w;
  }();
  return *world;
}

server::ServerConfig TestConfig() {
  server::ServerConfig config;
  config.address = "127.0.0.1:0";
  config.metrics_address = "127.0.0.1:0";
  config.model = World().model_path;
  config.model_given = true;
  config.cad_dir = World().cad_dir;
  config.workers = kTestWorkers;
  // A budget no test machine runs out of: served results equal offline ones.
  config.hypothesis_budget_ms = 60000;
  config.max_inflight = kTestMaxInflight;
  config.max_scan_points = kTestMaxScanPoints;
  config.max_message_bytes = kTestMaxMessageBytes;
  config.upload_idle_timeout = kTestUploadIdleTimeout;
  config.upload_time_limit = kTestUploadTimeLimit;
  config.max_uploads_per_peer = kTestMaxUploadsPerPeer;
  config.shutdown_grace_s = 5;
  config.Resolve();
  return config;
}

const SharedServerPorts& SharedServer() {
  return *SharedServerSlot();
}

std::string SharedAddress() {
  return "127.0.0.1:" + std::to_string(SharedServer().port());
}

std::unique_ptr<v1::Registration::Stub> NewStub(const std::string& address) {
  return v1::Registration::NewStub(
      grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
}

v1::ScanHeader Header(const std::string& cad_id, const std::string& request_id, uint64_t seed) {
  v1::ScanHeader header;
  header.set_cad_id(cad_id);
  header.set_request_id(request_id);
  header.mutable_options()->set_seed(seed);
  return header;
}

QuickRequest AfterErrorRequest() {
  QuickRequest request;
  request.scan = MakeScan("square_peg", Eigen::Matrix4d::Identity(), 300, 1);
  request.header = Header("square_peg", "after-error");
  request.header.mutable_options()->set_iterations(3);
  request.header.mutable_options()->set_points(128);
  return request;
}

RegistrationResult OfflineResult(const PointCloud& scan, const std::string& cad_id, uint64_t seed,
                                 const std::optional<InspectionSettings>& inspection) {
  RegistrationOptions options;
  options.seed = seed;
  options.inspection = inspection;
  options.threads = TestConfig().threads_per_request;
  options.hypotheses.budget_ms = TestConfig().hypothesis_budget_ms;
  NetWorkspace workspace;
  return World().registrar->Register(scan, World().library.Get(cad_id), options, &workspace);
}

}  // namespace r3pm::testing
