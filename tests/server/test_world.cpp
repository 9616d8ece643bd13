#include "test_world.h"

#include <grpcpp/grpcpp.h>

#include <map>
#include <mutex>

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

std::unique_ptr<server::R3pmServer>& SharedServerSlot() {
  static std::unique_ptr<server::R3pmServer> server;
  return server;
}

// Starts the shared server before the first test and drains it after the last.
class ServerEnvironment final : public ::testing::Environment {
 public:
  void SetUp() override {
    server::ConfigureLogging(server::LogFormat::kText, "warn");
    World();
    auto& slot = SharedServerSlot();
    slot = std::make_unique<server::R3pmServer>(TestConfig());
    slot->Start();
    slot->LoadAssets();
  }
  void TearDown() override { SharedServerSlot().reset(); }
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

server::R3pmServer& SharedServer() {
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

RegistrationResult OfflineResult(const PointCloud& scan, const std::string& cad_id, uint64_t seed) {
  RegistrationOptions options;
  options.seed = seed;
  options.threads = TestConfig().threads_per_request;
  options.hypotheses.budget_ms = TestConfig().hypothesis_budget_ms;
  NetWorkspace workspace;
  return World().registrar->Register(scan, World().library.Get(cad_id), options, &workspace);
}

}  // namespace r3pm::testing
