// The inspection picture, read back as pixels: its size, that it shows the part
// and both signs of the deviation, that the HTML carries the PNG and the
// figures, and that files it cannot write fail with the file's name.
// R3PM_REPORT_DEMO=<path.png> also writes the demo picture there (and <path>.html).

#include "report/inspection_picture.h"

#include <cairo.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <random>
#include <set>
#include <sstream>

#include "r3pm/common/error.h"
#include "r3pm/synth/cad_parts.h"
#include "support/temp_dir.h"

namespace r3pm::report {
namespace {

using r3pm::testing::TempDir;

// Uniform in [0, 1) from the engine's bits: std's distributions differ between
// standard libraries, the engine does not.
float Uniform(std::mt19937& rng) {
  return static_cast<float>(rng() >> 8) * (1.0f / 16777216.0f);
}

struct SyntheticScan {
  Points points;
  std::vector<float> deviations;
};

// Deviation of the demo part: a gentle warp, a bump above tolerance near the
// foot's front edge, a dent below it on the web, sensor noise.
float Deviation(const Eigen::Vector3f& p, std::mt19937& rng) {
  float d = 0.12f * std::sin(p.x() / 9.0f) * std::cos(p.y() / 11.0f);
  d += 0.65f * std::exp(-(p - Eigen::Vector3f(20, -15, 6)).squaredNorm() / (2 * 7.0f * 7.0f));
  d -= 0.55f * std::exp(-(p - Eigen::Vector3f(-10, 20, 35)).squaredNorm() / (2 * 6.0f * 6.0f));
  return d + 0.03f * (Uniform(rng) + Uniform(rng) + Uniform(rng) - 1.5f);
}

// Points on the faces a sensor in direction `sensor` sees (every face for zero), area-weighted,
// moved along the face normal by their deviation, as a real scan of a part
// that differs from its CAD.
SyntheticScan SampleScan(const TriangleMesh& mesh, Eigen::Index n, const Eigen::Vector3f& sensor,
                         uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<double> cumulative;
  double total = 0;
  for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f) {
    const Eigen::Vector3f a = mesh.vertices.col(mesh.faces(0, f)),
                          b = mesh.vertices.col(mesh.faces(1, f)),
                          c = mesh.vertices.col(mesh.faces(2, f));
    const Eigen::Vector3f normal = (b - a).cross(c - a);
    if (sensor.isZero() || normal.dot(sensor) > 0) total += 0.5 * normal.norm();
    cumulative.push_back(total);
  }
  SyntheticScan scan;
  scan.points.resize(3, n);
  scan.deviations.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double pick = Uniform(rng) * total;
    const auto f = std::min<Eigen::Index>(
        std::lower_bound(cumulative.begin(), cumulative.end(), pick) - cumulative.begin(),
        mesh.faces.cols() - 1);
    const Eigen::Vector3f a = mesh.vertices.col(mesh.faces(0, f)),
                          b = mesh.vertices.col(mesh.faces(1, f)),
                          c = mesh.vertices.col(mesh.faces(2, f));
    float u = Uniform(rng), v = Uniform(rng);
    if (u + v > 1) u = 1 - u, v = 1 - v;
    const Eigen::Vector3f p = a + u * (b - a) + v * (c - a);
    const float d = Deviation(p, rng);
    scan.points.col(i) = p + d * (b - a).cross(c - a).normalized();
    scan.deviations[i] = d;
  }
  return scan;
}

// The report's figures as Inspect computes them (inspection.h), from known deviations.
InspectionReport Summarise(const std::vector<float>& deviations, double tolerance,
                           const std::vector<double>& bands, double max_deviation) {
  InspectionReport report;
  report.tolerance = tolerance;
  report.max_deviation = max_deviation;
  std::vector<double> kept;
  for (float d : deviations) {
    if (!std::isfinite(d)) continue;
    if (std::abs(d) > max_deviation) {
      ++report.unrelated;
      continue;
    }
    kept.push_back(d);
    if (std::abs(d) > tolerance) ++report.out_of_tolerance;
  }
  report.inspected = kept.size();
  std::sort(kept.begin(), kept.end());
  double sum = 0, squares = 0;
  for (double d : kept) sum += d, squares += d * d;
  const double n = std::max<double>(1, kept.size());
  DeviationStatistics& s = report.deviation;
  s.mean = sum / n;
  s.std = std::sqrt(std::max(0.0, squares / n - s.mean * s.mean));
  if (!kept.empty()) {
    s.min = kept.front(), s.max = kept.back();
    const auto q = [&](double p) { return kept[static_cast<size_t>(p * (kept.size() - 1))]; };
    s.p50 = q(0.5), s.p90 = q(0.9), s.p95 = q(0.95), s.p99 = q(0.99);
  }
  for (double limit : bands) {
    BandShare band{limit, 0, 0};
    for (double d : kept) band.points += std::abs(d) <= limit;
    band.share = band.points / n;
    report.bands.push_back(band);
  }
  report.coverage = 0.612;
  report.coverage_radius = 0.55;
  return report;
}

class InspectionPictureTest : public ::testing::Test {
 protected:
  void SetUp() override {
    static const TriangleMesh bracket = GenerateCranfieldPart(CranfieldPart::kAngleBracket, 64);
    mesh_ = bracket;
    SyntheticScan scan = SampleScan(mesh_, 40000, Eigen::Vector3f(-0.6f, -1.0f, 0.8f), 7);
    // A few strays from the fixture, far off the part: drawn as "none", not as defects.
    for (int k = 0; k < 20; ++k) {
      scan.points.col(k) += Eigen::Vector3f(0, 0, 8.0f);
      scan.deviations[k] = 8.0f;
    }
    picture_.mesh = &mesh_;
    picture_.scan = std::move(scan.points);
    picture_.deviations = std::move(scan.deviations);
    picture_.colour_limit = 1.0;
    picture_.tolerance = 0.3;
    picture_.unit = "mm";
    picture_.title = "angle_bracket \u2014 scan_0007.ply";
    picture_.report = Summarise(picture_.deviations, 0.3, {0.1, 0.3, 1.0}, 3.0);
  }

  TriangleMesh mesh_;
  InspectionPicture picture_;
};

struct Pixels {
  int width = 0, height = 0;
  std::vector<uint32_t> rgb;  // 0xRRGGBB
};

Pixels ReadPng(const std::filesystem::path& path) {
  cairo_surface_t* surface = cairo_image_surface_create_from_png(path.c_str());
  Pixels pixels;
  if (cairo_surface_status(surface) == CAIRO_STATUS_SUCCESS) {
    cairo_surface_flush(surface);
    pixels.width = cairo_image_surface_get_width(surface);
    pixels.height = cairo_image_surface_get_height(surface);
    const unsigned char* data = cairo_image_surface_get_data(surface);
    const int stride = cairo_image_surface_get_stride(surface);
    for (int y = 0; y < pixels.height; ++y)
      for (int x = 0; x < pixels.width; ++x)
        pixels.rgb.push_back(reinterpret_cast<const uint32_t*>(data + y * stride)[x] & 0xffffff);
  }
  cairo_surface_destroy(surface);
  return pixels;
}

std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

int Red(uint32_t c) {
  return (c >> 16) & 255;
}
int Green(uint32_t c) {
  return (c >> 8) & 255;
}
int Blue(uint32_t c) {
  return c & 255;
}

TEST_F(InspectionPictureTest, PngShowsThePartAndBothSignsOfTheDeviation) {
  TempDir dir;
  WriteInspectionPng(dir / "report.png", picture_);
  const Pixels pixels = ReadPng(dir / "report.png");
  ASSERT_EQ(pixels.width, kPictureWidth);
  ASSERT_EQ(pixels.height, kPictureHeight);

  const std::set<uint32_t> distinct(pixels.rgb.begin(), pixels.rgb.end());
  size_t white = 0, grey = 0, reddish = 0, bluish = 0;
  for (uint32_t c : pixels.rgb) {
    const int r = Red(c), g = Green(c), b = Blue(c);
    if (c == 0xffffff) ++white;
    if (r == g && g == b && r > 60 && r < 230) ++grey;  // the shaded part
    if (r > 200 && g < 170 && b < 170) ++reddish;
    if (b > 200 && r < 170 && g < 170) ++bluish;
  }
  EXPECT_GT(distinct.size(), 1000u);
  EXPECT_GT(white, pixels.rgb.size() / 4) << "the background";
  EXPECT_GT(grey, 20000u) << "the CAD part";
  EXPECT_GT(reddish, 500u) << "deviations above the surface";
  EXPECT_GT(bluish, 500u) << "deviations below the surface";
}

TEST_F(InspectionPictureTest, SameInputSamePicture) {
  EXPECT_EQ(RenderInspectionPng(picture_), RenderInspectionPng(picture_));
}

TEST_F(InspectionPictureTest, HtmlEmbedsThePngAndTheFigures) {
  TempDir dir;
  WriteInspectionHtml(dir / "report.html", picture_);
  const std::string html = ReadText(dir / "report.html");
  // "iVBORw0KGgo" is the PNG signature in base64.
  EXPECT_NE(html.find("src=\"data:image/png;base64,iVBORw0KGgo"), std::string::npos);
  EXPECT_NE(html.find("angle_bracket \u2014 scan_0007.ply"), std::string::npos);
  const InspectionReport& r = picture_.report;
  ASSERT_GT(r.inspected, 10000u);
  ASSERT_GT(r.out_of_tolerance, 0u);
  // The counts with thousands separators, the lengths at the tolerance's precision.
  const auto count = [](uint64_t n) {
    std::string digits = std::to_string(n);
    for (int i = static_cast<int>(digits.size()) - 3; i > 0; i -= 3) digits.insert(i, ",");
    return digits;
  };
  const auto length = [](double v) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.3f", std::abs(v));
    return std::string(v < 0 ? "-" : "+") + buffer;
  };
  EXPECT_NE(html.find("<td>" + count(r.inspected) + "</td>"), std::string::npos);
  EXPECT_NE(html.find(count(r.out_of_tolerance) + " ("), std::string::npos);
  EXPECT_NE(html.find("<td>" + length(r.deviation.mean) + "</td>"), std::string::npos);
  EXPECT_NE(html.find("<td>" + length(r.deviation.max) + "</td>"), std::string::npos);
  EXPECT_NE(html.find("<td>" + length(r.deviation.p95) + "</td>"), std::string::npos);
  EXPECT_NE(html.find("\u00b10.300"), std::string::npos);
  EXPECT_NE(html.find("<td>61.2 %</td>"), std::string::npos) << "coverage";
  EXPECT_NE(html.find("<td>1.000 mm</td>"), std::string::npos) << "the widest band";
}

// A CAD given as points, a scan far above the drawing budget, unsigned distances.
struct CloudPicture {
  SyntheticScan cad;
  InspectionPicture picture;

  explicit CloudPicture(const TriangleMesh& mesh) : cad(SampleScan(mesh, 20000, {0, 0, 0}, 3)) {
    picture.cad_points = &cad.points;
    SyntheticScan scan = SampleScan(mesh, 300000, Eigen::Vector3f(1.0f, -0.4f, 0.7f), 11);
    for (float& d : scan.deviations) d = std::abs(d);
    picture.scan = std::move(scan.points);
    picture.deviations = std::move(scan.deviations);
    picture.title = "angle_bracket (CAD cloud) — large scan";
    picture.report = Summarise(picture.deviations, 0.3, {0.1, 0.3, 1.0}, 3.0);
    picture.report.reference = SurfaceKind::kPoints;
  }
};

TEST_F(InspectionPictureTest, CadCloudAndLargeScanStillDraw) {
  const CloudPicture cloud(mesh_);
  const InspectionPicture& picture = cloud.picture;
  TempDir dir;
  WriteInspectionPng(dir / "cloud.png", picture);
  const Pixels pixels = ReadPng(dir / "cloud.png");
  ASSERT_EQ(pixels.width, kPictureWidth);
  size_t grey = 0, reddish = 0;
  for (uint32_t c : pixels.rgb) {
    if (Red(c) == Green(c) && Green(c) == Blue(c) && Red(c) > 60 && Red(c) < 230) ++grey;
    if (Red(c) > 200 && Green(c) < 170 && Blue(c) < 170) ++reddish;
  }
  EXPECT_GT(grey, 10000u);
  EXPECT_GT(reddish, 500u);
}

TEST_F(InspectionPictureTest, NoScanPointsStillShowsThePart) {
  picture_.scan = Points::Zero(3, 0);
  picture_.deviations.clear();
  picture_.report = Summarise({}, 0.3, {0.1, 0.3, 1.0}, 3.0);
  TempDir dir;
  WriteInspectionPng(dir / "empty.png", picture_);
  const Pixels pixels = ReadPng(dir / "empty.png");
  size_t grey = 0;
  for (uint32_t c : pixels.rgb)
    if (Red(c) == Green(c) && Green(c) == Blue(c) && Red(c) > 60 && Red(c) < 230) ++grey;
  EXPECT_GT(grey, 20000u);
}

// A vertex that is not finite takes its faces out of the picture, not the picture.
TEST_F(InspectionPictureTest, AVertexThatIsNotFiniteLeavesOutOnlyItsFaces) {
  mesh_.vertices.col(0).setConstant(std::numeric_limits<float>::quiet_NaN());
  const Pixels pixels = [&] {
    TempDir dir;
    WriteInspectionPng(dir / "nan.png", picture_);
    return ReadPng(dir / "nan.png");
  }();
  size_t grey = 0;
  for (uint32_t c : pixels.rgb)
    if (Red(c) == Green(c) && Green(c) == Blue(c) && Red(c) > 60 && Red(c) < 230) ++grey;
  EXPECT_GT(grey, 20000u);
}

TEST_F(InspectionPictureTest, FilesThatCannotBeWrittenAreNamed) {
  TempDir dir;
  const auto missing = dir / "no_such_folder" / "report.png";
  try {
    WriteInspectionPng(missing, picture_);
    FAIL() << "wrote into a folder that does not exist";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kNotFound);
    EXPECT_NE(std::string(e.what()).find(missing.string()), std::string::npos) << e.what();
  }
  try {
    WriteInspectionHtml(dir.path(), picture_);
    FAIL() << "wrote over a folder";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    EXPECT_NE(std::string(e.what()).find(dir.path().string()), std::string::npos) << e.what();
  }
}

TEST_F(InspectionPictureTest, InputsThatDoNotFitAreNamed) {
  InspectionPicture picture = picture_;
  picture.deviations.pop_back();
  try {
    RenderInspectionPng(picture);
    FAIL() << "accepted fewer deviations than points";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    EXPECT_NE(std::string(e.what()).find("deviations for 40000 scan points"), std::string::npos)
        << e.what();
  }
  picture = picture_;
  picture.colour_limit = 0;
  EXPECT_THROW(RenderInspectionPng(picture), Error);
  picture = picture_;
  picture.tolerance = std::nan("");
  EXPECT_THROW(RenderInspectionPng(picture), Error);
}

// Not a check: the picture a person looks at (R3PM_REPORT_DEMO=/tmp/inspection_demo.png).
TEST_F(InspectionPictureTest, Demo) {
  const char* demo = std::getenv("R3PM_REPORT_DEMO");
  if (!demo) GTEST_SKIP() << "R3PM_REPORT_DEMO not set";
  WriteInspectionPng(demo, picture_);
  WriteInspectionHtml(std::string(demo) + ".html", picture_);
  WriteInspectionPng(std::string(demo) + ".cloud.png", CloudPicture(mesh_).picture);
}

}  // namespace
}  // namespace r3pm::report
