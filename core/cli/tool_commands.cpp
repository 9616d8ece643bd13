// r3pm sample | info | parts: the small tools around registration.

#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "commands.h"
#include "r3pm/common/error.h"
#include "r3pm/geometry/sampling.h"
#include "r3pm/io/bundled_data.h"
#include "r3pm/io/cloud_io.h"
#include "r3pm/net/weights.h"
#include "r3pm/synth/cad_parts.h"

namespace r3pm::cli {

Command AddSampleCommand(CLI::App& app) {
  struct Args {
    std::string mesh, out;
    long n = 2048;
    uint64_t seed = 0;
    bool even = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("sample", "Sample a mesh's surface into a point cloud (PLY)");
  sub->add_option("--mesh", args->mesh, "Mesh file (STL/OBJ/OFF/PLY)")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("-n,--points", args->n, "Number of points")->capture_default_str();
  sub->add_option("-o,--out", args->out, "Output PLY")->required();
  sub->add_option("--seed", args->seed, "Sampling seed")->capture_default_str();
  sub->add_flag("--even", args->even,
                "Evenly spaced (farthest-point thinned) instead of uniform random");
  return [args] {
    if (args->n <= 0) throw Error(ErrorCode::kInvalidArgument, "--points must be positive");
    const TriangleMesh mesh = ReadMesh(args->mesh);
    const PointCloud cloud = args->even ? SampleSurfaceEven(mesh, args->n, args->seed)
                                        : SampleSurfaceUniform(mesh, args->n, args->seed);
    WritePly(args->out, cloud);
    std::cout << "wrote " << cloud.size() << " points to " << args->out << "\n";
    return 0;
  };
}

Command AddInfoCommand(CLI::App& app) {
  struct Args {
    std::string model = DefaultModelPath().string();
    bool json = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub =
      app.add_subcommand("info", "Show a weights file's architecture header and checksum");
  sub->add_option("--model", args->model, "Weights file (.r3w)")
      ->envname("R3PM_MODEL")
      ->capture_default_str();
  sub->add_flag("--json", args->json, "Print JSON");
  return [args] {
    const Weights w = LoadWeights(args->model);
    const Architecture& a = w.architecture;
    int64_t parameters = 0;
    for (const auto& [name, t] : w.tensors) parameters += static_cast<int64_t>(t.values.size());
    if (args->json) {
      nlohmann::json j;
      j["file"] = args->model;
      j["model_version"] = w.model_version;
      j["checksum"] = w.checksum;
      j["variant"] = a.variant;
      j["feature_dim"] = a.feature_dim();
      j["global_feature"] = ToString(a.global_feature);
      j["phi_widths"] = a.phi_widths;
      j["local_widths"] = a.local_widths;
      if (a.has_local_context()) {
        j["local_neighbors"] = a.local_neighbors;
        j["local_radius"] = a.local_radius;
      }
      j["param_widths"] = a.param_widths;
      j["param_head"] = a.param_head;
      j["sinkhorn_iterations"] = a.sinkhorn_iterations;
      j["parameters"] = parameters;
      j["metadata"] = nlohmann::json::parse(w.metadata_json, nullptr, false);
      nlohmann::json tensors = nlohmann::json::array();
      for (const auto& spec : a.Tensors())
        tensors.push_back({{"name", spec.name}, {"shape", spec.shape}});
      j["tensors"] = tensors;
      std::cout << j.dump(2) << "\n";
      return 0;
    }
    auto Decimal = [](double v) {
      std::ostringstream out;
      out << v;
      return out.str();
    };
    auto widths = [](const std::vector<int>& v) {
      std::string s;
      for (int x : v) s += (s.empty() ? "" : "-") + std::to_string(x);
      return s;
    };
    std::cout << "file            " << args->model << "\n"
              << "model_version   " << w.model_version << "\n"
              << "checksum        " << w.checksum << "\n"
              << "variant         " << a.variant << "\n"
              << "phi             " << widths(a.phi_widths)
              << " (global feature: " << ToString(a.global_feature) << ")\n"
              << "local context   "
              << (a.has_local_context()
                      ? widths(a.local_widths) + " over " + std::to_string(a.local_neighbors) +
                            " neighbours, radius " + Decimal(a.local_radius)
                      : std::string("none"))
              << "\n"
              << "param_net       " << widths(a.param_widths) << " | head " << widths(a.param_head)
              << "\n"
              << "sinkhorn        " << a.sinkhorn_iterations << " iterations\n"
              << "parameters      " << parameters << "\n"
              << "metadata        " << w.metadata_json << "\n"
              << "tensors:\n";
    for (const auto& spec : a.Tensors()) {
      std::string shape;
      for (auto d : spec.shape) shape += (shape.empty() ? "" : " x ") + std::to_string(d);
      std::cout << "  " << spec.name << " [" << shape << "]\n";
    }
    return 0;
  };
}

Command AddPartsCommand(CLI::App& app) {
  struct Args {
    std::string out;
    int resolution = 0;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand(
      "parts", "Write the bundled industrial CAD parts (Cranfield set + fixtures) as PLY meshes");
  sub->add_option("-o,--out", args->out, "Output directory")->required();
  sub->add_option("--resolution", args->resolution,
                  "Grid cells along the longest side (default: the part's)");
  return [args] {
    std::filesystem::create_directories(args->out);
    for (CranfieldPart part : AllCranfieldParts()) {
      const TriangleMesh mesh = args->resolution > 0 ? GenerateCranfieldPart(part, args->resolution)
                                                     : GenerateCranfieldPart(part);
      const auto path = std::filesystem::path(args->out) / (PartName(part) + ".ply");
      WritePly(path, mesh);
      std::cout << path.string() << ": " << mesh.vertices.cols() << " vertices, "
                << mesh.faces.cols() << " triangles\n";
    }
    return 0;
  };
}

}  // namespace r3pm::cli
