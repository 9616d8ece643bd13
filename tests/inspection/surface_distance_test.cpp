#include "r3pm/inspection/surface_distance.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "inspection/inspection_fixtures.h"
#include "r3pm/common/error.h"
#include "r3pm/common/parallel.h"
#include "r3pm/common/random.h"
#include "r3pm/geometry/kdtree.h"
#include "r3pm/geometry/sampling.h"
#include "r3pm/synth/cad_parts.h"

namespace r3pm {
namespace {

using testing::BoxSpanning;
using testing::BruteDistance;
using testing::BruteTriangleDistance;
using testing::Corner;
using testing::Diagonal;
using ::testing::HasSubstr;
using testing::Tetrahedron;
using testing::WindingNumber;

Eigen::Vector3d RandomDirection(Rng& rng) {
  Eigen::Vector3d d(rng.Normal(), rng.Normal(), rng.Normal());
  return d.normalized();
}

// Queries of every kind: anywhere around the part (inside and out), just off
// the surface on both sides, around vertices and edge midpoints (whose nearest
// feature is often that vertex or edge), and far away.
Points Queries(const TriangleMesh& mesh, uint64_t seed) {
  Rng rng(seed);
  const double size = Diagonal(mesh.vertices);
  const Eigen::Vector3d lo = mesh.vertices.rowwise().minCoeff().cast<double>();
  const Eigen::Vector3d hi = mesh.vertices.rowwise().maxCoeff().cast<double>();
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < 300; ++i) {
    Eigen::Vector3d p;
    for (int k = 0; k < 3; ++k)
      p[k] = centre[k] + rng.Uniform(-0.75, 0.75) * (hi[k] - lo[k] + 1e-3 * size);
    out.push_back(p);
  }
  const PointCloud surface = SampleSurfaceUniform(mesh, 300, seed + 1);
  for (Eigen::Index i = 0; i < surface.size(); ++i) {
    const double offset = (i % 2 ? 1 : -1) * size * std::pow(10.0, rng.Uniform(-3.5, -1.5));
    out.push_back(surface.points.col(i).cast<double>() +
                  offset * surface.normals.col(i).cast<double>());
  }
  for (int i = 0; i < 200; ++i) {
    const Eigen::Index v = rng.UniformInt(0, mesh.vertices.cols() - 1);
    out.push_back(mesh.vertices.col(v).cast<double>() +
                  size * std::pow(10.0, rng.Uniform(-3, -1)) * RandomDirection(rng));
  }
  for (int i = 0; i < 200; ++i) {
    const Eigen::Index f = rng.UniformInt(0, mesh.faces.cols() - 1);
    const int k = static_cast<int>(rng.UniformInt(0, 2));
    const Eigen::Vector3d mid = 0.5 * (Corner(mesh, f, k) + Corner(mesh, f, (k + 1) % 3));
    out.push_back(mid + size * std::pow(10.0, rng.Uniform(-3, -1)) * RandomDirection(rng));
  }
  for (int i = 0; i < 50; ++i)
    out.push_back(centre + rng.Uniform(1, 3) * size * RandomDirection(rng));
  Points points(3, static_cast<Eigen::Index>(out.size()));
  for (size_t i = 0; i < out.size(); ++i)
    points.col(static_cast<Eigen::Index>(i)) = out[i].cast<float>();
  return points;
}

// Every query against the brute force: the distance to 1e-6 of the part's size,
// the nearest point on the face reported and at that distance, and the sign the
// winding number gives (left out within 1e-5 of the surface, where the inside
// is a matter of rounding).
void ExpectExact(const TriangleMesh& mesh, const Points& queries, const std::string& name) {
  const SurfaceDistance surface(mesh);
  const double size = Diagonal(mesh.vertices);
  int signs_checked = 0, inside = 0;
  for (Eigen::Index i = 0; i < queries.cols(); ++i) {
    const Eigen::Vector3f q = queries.col(i);
    const SurfacePoint hit = surface.Closest(q);
    const double brute = BruteDistance(mesh, q);
    ASSERT_NEAR(std::abs(hit.distance), brute, 1e-6 * size) << name << " query " << i;
    ASSERT_GE(hit.face, 0);
    ASSERT_LT(hit.face, mesh.faces.cols());
    const Eigen::Vector3d closest = hit.closest.cast<double>();
    EXPECT_LT(BruteTriangleDistance(closest, Corner(mesh, hit.face, 0), Corner(mesh, hit.face, 1),
                                    Corner(mesh, hit.face, 2)),
              1e-6 * size)
        << name << " query " << i;
    EXPECT_NEAR((q.cast<double>() - closest).norm(), brute, 1e-6 * size) << name << " query " << i;
    if (brute > 1e-5 * size) {
      const bool is_inside = WindingNumber(mesh, q) > 0.5;
      EXPECT_EQ(hit.distance < 0, is_inside)
          << name << " query " << i << " at " << q.transpose() << ", distance " << hit.distance;
      ++signs_checked;
      inside += is_inside;
    }
  }
  // Both sides were tried.
  EXPECT_GT(signs_checked, queries.cols() * 9 / 10) << name;
  EXPECT_GT(inside, queries.cols() / 10) << name;
  EXPECT_LT(inside, queries.cols() * 9 / 10) << name;
}

TEST(SurfaceDistanceTest, MatchesBruteForceOnABox) {
  const TriangleMesh box = BoxSpanning({-30, -20, -10}, {50, 40, 30});
  ExpectExact(box, Queries(box, 1), "box");
}

TEST(SurfaceDistanceTest, MatchesBruteForceOnATetrahedron) {
  ExpectExact(Tetrahedron(), Queries(Tetrahedron(), 2), "tetrahedron");
}

TEST(SurfaceDistanceTest, MatchesBruteForceOnGeneratedPartsWithConcaveEdges) {
  // An angle bracket (concave inner edge) and a random part with holes.
  const TriangleMesh bracket = GenerateCranfieldPart(CranfieldPart::kAngleBracket, 32);
  ExpectExact(bracket, Queries(bracket, 3), "angle bracket");
  const TriangleMesh part = GenerateRandomPart(11, 32);
  ExpectExact(part, Queries(part, 4), "random part");
}

TEST(SurfaceDistanceTest, EdgesAndCornersOfABoxAreSignedByTheirPseudoNormals) {
  const SurfaceDistance box(BoxSpanning({0, 0, 0}, {10, 10, 10}));
  // Outside a corner and an edge: the distance to that vertex or edge, positive.
  EXPECT_NEAR(box.Closest({11, 12, 13}).distance, std::sqrt(1.0 + 4 + 9), 1e-5);
  EXPECT_TRUE(box.Closest({11, 12, 13}).closest.isApprox(Eigen::Vector3f(10, 10, 10)));
  EXPECT_NEAR(box.Closest({5, -3, -4}).distance, 5, 1e-5);
  // Exactly on the diagonals of a corner and an edge, where faces tie.
  EXPECT_NEAR(box.Closest({-1, -1, -1}).distance, std::sqrt(3.0), 1e-5);
  EXPECT_NEAR(box.Closest({-2, 5, -2}).distance, std::sqrt(8.0), 1e-5);
  EXPECT_NEAR(box.Closest({1, 1, 1}).distance, -1, 1e-5);
  EXPECT_NEAR(box.Closest({5, 9.5, 9.5}).distance, -0.5, 1e-5);
  EXPECT_NEAR(box.Closest({5, 5, 5}).distance, -5, 1e-5);
  EXPECT_NEAR(box.Closest({5, 5, 10}).distance, 0, 1e-6);
  EXPECT_EQ(box.kind(), SurfaceKind::kMesh);
  EXPECT_NEAR(box.area(), 600, 1e-9);
  EXPECT_EQ(box.mesh().faces.cols(), 12);
  EXPECT_EQ(box.points().cols(), 0);
  EXPECT_STREQ(ToString(SurfaceKind::kMesh), "mesh");
  EXPECT_STREQ(ToString(SurfaceKind::kPoints), "points");
}

TEST(SurfaceDistanceTest, SplitVerticesAreWeldedForTheSign) {
  // The same box with every triangle on its own vertices (as an unwelded STL):
  // edges and corners must still find both faces' normals.
  const TriangleMesh welded = BoxSpanning({0, 0, 0}, {10, 10, 10});
  TriangleMesh split;
  split.vertices.resize(3, 3 * welded.faces.cols());
  split.faces.resize(3, welded.faces.cols());
  for (Eigen::Index f = 0; f < welded.faces.cols(); ++f)
    for (int k = 0; k < 3; ++k) {
      split.vertices.col(3 * f + k) = welded.vertices.col(welded.faces(k, f));
      split.faces(k, f) = static_cast<int>(3 * f + k);
    }
  const SurfaceDistance a(welded), b(split);
  const Points queries = Queries(welded, 5);
  for (Eigen::Index i = 0; i < queries.cols(); ++i)
    EXPECT_NEAR(a.Closest(queries.col(i)).distance, b.Closest(queries.col(i)).distance, 1e-5) << i;
}

TEST(SurfaceDistanceTest, DegenerateTrianglesStillHaveANearestPoint) {
  TriangleMesh mesh = BoxSpanning({0, 0, 0}, {1, 1, 1});
  // A zero-area triangle (a segment from (5,0,0) to (7,0,0)) far from the box.
  mesh.vertices.conservativeResize(3, 11);
  mesh.vertices.col(8) << 5, 0, 0;
  mesh.vertices.col(9) << 6, 0, 0;
  mesh.vertices.col(10) << 7, 0, 0;
  mesh.faces.conservativeResize(3, 13);
  mesh.faces.col(12) << 8, 9, 10;
  const SurfaceDistance surface(mesh);
  const SurfacePoint hit = surface.Closest({6.5f, 0.0f, 2.0f});
  EXPECT_EQ(hit.face, 12);
  EXPECT_NEAR(std::abs(hit.distance), 2, 1e-6);
  EXPECT_NEAR(std::abs(surface.Closest({8, 0, 0}).distance), 1, 1e-6);
}

TEST(SurfaceDistanceTest, DistancesOverThreadsEqualClosest) {
  const TriangleMesh part = GenerateCranfieldPart(CranfieldPart::kFlange, 32);
  const SurfaceDistance surface(part);
  const Points queries = Queries(part, 6);
  const std::vector<float> one = surface.Distances(queries, 1);
  const std::vector<float> four = surface.Distances(queries, 4);
  ASSERT_EQ(one.size(), static_cast<size_t>(queries.cols()));
  EXPECT_EQ(one, four);
  for (Eigen::Index i = 0; i < queries.cols(); i += 37)
    EXPECT_EQ(one[static_cast<size_t>(i)], surface.Closest(queries.col(i)).distance);
}

TEST(SurfaceDistanceTest, SurfacesBuildAndAnswerOnManyThreadsAtOnce) {
  // As CadLibrary::LoadDirectory builds models: one per thread, on one device.
  std::vector<TriangleMesh> meshes;
  for (uint64_t seed = 20; seed < 26; ++seed) meshes.push_back(GenerateRandomPart(seed, 24));
  std::vector<std::unique_ptr<SurfaceDistance>> built(meshes.size());
  ParallelFor(static_cast<std::ptrdiff_t>(meshes.size()), 6,
              [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
                for (std::ptrdiff_t i = begin; i < end; ++i)
                  built[static_cast<size_t>(i)] =
                      std::make_unique<SurfaceDistance>(meshes[static_cast<size_t>(i)]);
              });
  for (size_t i = 0; i < meshes.size(); ++i) {
    const Points queries = Queries(meshes[i], 30 + i);
    for (Eigen::Index q = 0; q < queries.cols(); q += 11)
      ASSERT_NEAR(std::abs(built[i]->Closest(queries.col(q)).distance),
                  BruteDistance(meshes[i], queries.col(q)), 1e-6 * Diagonal(meshes[i].vertices))
          << i << " " << q;
  }
}

TEST(SurfaceDistanceTest, ACloudGivesTheUnsignedNearestPointDistance) {
  const TriangleMesh box = BoxSpanning({0, 0, 0}, {10, 20, 30});
  const Points cloud = SampleSurfaceUniform(box, 2000, 7).points;
  const SurfaceDistance surface{Points(cloud)};
  const KdTree tree(cloud);
  EXPECT_EQ(surface.kind(), SurfaceKind::kPoints);
  EXPECT_EQ(surface.area(), 0);
  EXPECT_TRUE(surface.mesh().empty());
  EXPECT_EQ(surface.points().cols(), 2000);
  const Points queries = Queries(box, 8);
  const std::vector<float> distances = surface.Distances(queries, 3);
  for (Eigen::Index i = 0; i < queries.cols(); ++i) {
    const Neighbor nearest = tree.Nearest(queries.col(i));
    const SurfacePoint hit = surface.Closest(queries.col(i));
    EXPECT_GE(hit.distance, 0);
    EXPECT_FLOAT_EQ(hit.distance, std::sqrt(nearest.squared_distance)) << i;
    EXPECT_EQ(distances[static_cast<size_t>(i)], hit.distance);
    EXPECT_FLOAT_EQ((hit.closest - queries.col(i)).norm(), hit.distance);
    EXPECT_TRUE(hit.closest.isApprox(cloud.col(hit.face)));
  }
}

TEST(SurfaceDistanceTest, RejectsBadInputNamingIt) {
  const auto message = [](auto&& make) -> std::string {
    try {
      make();
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
      return e.what();
    }
    return "no error";
  };
  EXPECT_THAT(message([] { SurfaceDistance{TriangleMesh{}}; }), HasSubstr("no faces"));
  TriangleMesh nan = Tetrahedron();
  nan.vertices(1, 2) = std::nanf("");
  EXPECT_THAT(message([&] { SurfaceDistance{nan}; }), HasSubstr("vertex 2"));
  TriangleMesh out_of_range = Tetrahedron();
  out_of_range.faces(2, 3) = 4;
  EXPECT_THAT(message([&] { SurfaceDistance{out_of_range}; }), HasSubstr("face 3"));
  EXPECT_THAT(message([] { SurfaceDistance{Points(3, 0)}; }), HasSubstr("no points"));
  Points bad_cloud = Points::Zero(3, 4);
  bad_cloud(0, 1) = INFINITY;
  EXPECT_THAT(message([&] { SurfaceDistance{bad_cloud}; }), HasSubstr("point 1"));
  const SurfaceDistance surface(Tetrahedron());
  EXPECT_THAT(message([&] { surface.Closest({0, std::nanf(""), 0}); }), HasSubstr("not finite"));
}

}  // namespace
}  // namespace r3pm
