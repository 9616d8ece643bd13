// r3pm register --scan-dir: a shift's scans re-processed offline against one CAD
// model, one result line per scan, a progress bar and a summary.

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "r3pm/common/error.h"
#include "r3pm/common/stopwatch.h"
#include "r3pm/io/cloud_io.h"
#include "register_session.h"

namespace r3pm::cli {
namespace {

bool IsScanFile(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const char* known : {".ply", ".pcd", ".xyz", ".txt", ".pts", ".csv"})
    if (extension == known) return true;
  return false;
}

// The folder's scan files in name order, so a rerun writes the same lines in the same order.
std::vector<std::filesystem::path> ScanFiles(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir))
    if (entry.is_regular_file() && IsScanFile(entry.path())) files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  if (files.empty())
    throw Error(
        ErrorCode::kInvalidArgument,
        "--scan-dir " + dir.string() + " has no scan files (.ply .pcd .xyz .txt .pts .csv)");
  return files;
}

std::string CsvField(const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

// One line per scan, as JSON lines or CSV, picked by the --out file's extension.
class ResultWriter {
 public:
  explicit ResultWriter(const std::string& out) {
    if (out.empty()) {
      stream_ = &std::cout;
      return;
    }
    const std::string extension = std::filesystem::path(out).extension().string();
    if (extension == ".csv")
      csv_ = true;
    else if (extension != ".jsonl" && extension != ".json")
      throw Error(ErrorCode::kInvalidArgument,
                  "--out " + out + ": with --scan-dir the results file is .jsonl or .csv");
    file_.open(out, std::ios::trunc);
    if (!file_) throw Error(ErrorCode::kInvalidArgument, "--out " + out + ": cannot be written");
    stream_ = &file_;
    if (csv_)
      file_ << "scan,status,verdict,score,margin,fitness,inlier_rmse,chamfer,tolerance,"
               "r00,r01,r02,t0,r10,r11,r12,t1,r20,r21,r22,t2,total_ms,error\n";
  }

  void Registered(const nlohmann::json& j) {
    if (!csv_) {
      *stream_ << j.dump() << "\n" << std::flush;
      return;
    }
    std::ostringstream line;
    line << std::setprecision(17);  // round-trips a double
    line << CsvField(j["scan"].get<std::string>()) << ",ok,"
         << j["verdict"]["status"].get<std::string>() << "," << j["verdict"]["score"].get<double>()
         << "," << j["verdict"]["margin"].get<double>() << "," << j["fitness"].get<double>() << ",";
    if (j["inlier_rmse_defined"].get<bool>()) line << j["inlier_rmse"].get<double>();
    line << "," << j["chamfer"].get<double>() << "," << j["tolerance"].get<double>();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) line << "," << j["transform"][r][c].get<double>();
    line << "," << j["times_ms"]["total"].get<double>() << ",\n";
    *stream_ << line.str() << std::flush;
  }

  void Failed(const std::filesystem::path& scan, const std::string& message) {
    if (csv_)
      *stream_ << CsvField(scan.string()) << ",error" << std::string(21, ',') << CsvField(message)
               << "\n";
    else
      *stream_ << nlohmann::json{{"scan", scan.string()}, {"error", message}}.dump() << "\n";
    stream_->flush();
  }

  bool ToStdout() const { return stream_ == &std::cout; }

 private:
  std::ofstream file_;
  std::ostream* stream_ = nullptr;
  bool csv_ = false;
};

double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0;
  // Nearest rank: the smallest value with at least a share q of the values at or below it.
  const double rank = std::ceil(q * static_cast<double>(values.size()));
  const size_t k = std::min(values.size() - 1, static_cast<size_t>(std::max(1.0, rank)) - 1);
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

// On a terminal a bar redrawn in place; in a log a line every tenth of the batch.
class Progress {
 public:
  explicit Progress(size_t total) : total_(total), terminal_(isatty(STDERR_FILENO) != 0) {}

  void Update(size_t done, const std::vector<std::pair<std::string, int>>& counts) {
    const bool last = done == total_;
    if (!terminal_ && !last && done % std::max<size_t>(1, total_ / 10) != 0) return;
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(kWidth * done / total_);
    std::ostringstream line;
    line << (terminal_ ? "\r" : "") << "[" << std::string(filled, '#')
         << std::string(kWidth - filled, '.') << "] " << done << "/" << total_;
    for (const auto& [name, n] : counts) line << "  " << name << " " << n;
    std::cerr << line.str() << (terminal_ && !last ? "" : "\n") << std::flush;
  }

 private:
  size_t total_;
  bool terminal_;
};

}  // namespace

int RunBatch(const RegisterArgs& args, const RegisterSession& session) {
  const std::vector<std::filesystem::path> scans = ScanFiles(args.scan_dir);
  ResultWriter writer(args.out);
  const Registrar registrar(session.net);
  Progress progress(scans.size());
  std::vector<std::pair<std::string, int>> counts{
      {"aligned", 0}, {"ambiguous", 0}, {"rejected", 0}, {"failed", 0}};
  auto count = [&counts](const std::string& name) -> int& {
    return std::find_if(counts.begin(), counts.end(),
                        [&](const auto& c) { return c.first == name; })
        ->second;
  };
  std::vector<double> times_ms;
  Stopwatch wall;
  for (size_t i = 0; i < scans.size(); ++i) {
    try {
      const PointCloud scan = ReadPointCloud(scans[i]);
      const RegistrationResult result = registrar.Register(scan, *session.cad, session.options);
      writer.Registered(ResultJson(args, session, scans[i], result));
      ++count(ToString(result.verdict.status));
      times_ms.push_back(result.times.total_ms);
    } catch (const Error& e) {  // a bad scan is reported in its line; the batch goes on
      writer.Failed(scans[i], e.what());
      ++count("failed");
    }
    progress.Update(i + 1, counts);
  }
  const double wall_s = wall.ElapsedMs() / 1e3;

  std::ostringstream summary;
  summary << std::fixed << std::setprecision(1);
  summary << "r3pm register: " << scans.size() << " scans of " << args.scan_dir << " against "
          << session.cad_file.filename().string() << " in " << wall_s << " s (" << session.load_ms
          << " ms to load the model and CAD)\n";
  summary << "  verdicts  ";
  for (const auto& [name, n] : counts)
    summary << " " << name << " " << n << (name == "failed" ? "\n" : ",");
  if (!times_ms.empty())
    summary << "  time_ms    p50 " << Percentile(times_ms, 0.5) << ", p95 "
            << Percentile(times_ms, 0.95) << ", max " << Percentile(times_ms, 1.0)
            << " (pipeline, per scan)\n";
  if (!args.out.empty()) summary << "  results    " << args.out << "\n";
  (writer.ToStdout() ? std::cerr : std::cout) << summary.str();
  return count("failed") > 0 ? 1 : 0;
}

}  // namespace r3pm::cli
