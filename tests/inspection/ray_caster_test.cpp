// The ray caster against answers worked out by hand or by brute force in
// double: a box's faces at known distances, misses where nothing lies, a part's
// triangles tried one by one, spheres around points, and the batch form equal
// to the single one.

#include "r3pm/inspection/ray_caster.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "inspection/inspection_fixtures.h"
#include "r3pm/common/error.h"
#include "r3pm/common/random.h"
#include "r3pm/synth/cad_parts.h"

namespace r3pm {
namespace {

using testing::BoxSpanning;
using testing::Corner;
using testing::Diagonal;
using ::testing::HasSubstr;

const Eigen::Vector3f kLo(-1.0f, -3.0f, 0.5f), kHi(2.0f, 4.0f, 5.0f);

Eigen::Vector3d RandomDirection(Rng& rng) {
  return Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()).normalized();
}

// The first t > 0 at which origin + t d meets triangle (a, b, c), Moller-Trumbore
// in double; infinity on a miss.
double BruteRayTriangle(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                        const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                        const Eigen::Vector3d& c) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a, p = d.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-300) return std::numeric_limits<double>::infinity();
  const Eigen::Vector3d s = o - a;
  const double u = s.dot(p) / det;
  const Eigen::Vector3d q = s.cross(e1);
  const double v = d.dot(q) / det, t = e2.dot(q) / det;
  if (u < 0 || v < 0 || u + v > 1 || t < 0) return std::numeric_limits<double>::infinity();
  return t;
}

TEST(RayCasterTest, RaysAtABoxHitTheFaceTheyAimAtAtItsDistance) {
  const TriangleMesh box = BoxSpanning(kLo, kHi);
  const RayCaster caster(box);
  EXPECT_EQ(caster.kind(), SurfaceKind::kMesh);
  Rng rng(5);
  const Eigen::Vector3d lo = kLo.cast<double>(), hi = kHi.cast<double>();
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      Eigen::Vector3d outward = Eigen::Vector3d::Zero();
      outward[axis] = side ? 1 : -1;
      for (int i = 0; i < 50; ++i) {
        // A target well inside the face, an origin on its outer side.
        Eigen::Vector3d target;
        for (int k = 0; k < 3; ++k)
          target[k] = rng.Uniform(lo[k], hi[k]) * 0.9 + 0.05 * (lo[k] + hi[k]);
        target[axis] = side ? hi[axis] : lo[axis];
        Eigen::Vector3d from = RandomDirection(rng);
        if (from.dot(outward) < 0.3) from = (from + outward).normalized();
        const Eigen::Vector3f origin = (target + rng.Uniform(0.5, 30.0) * from).cast<float>();
        const Eigen::Vector3f direction = (target - origin.cast<double>()).cast<float>();
        const std::optional<RayHit> hit = caster.Cast(origin, direction);
        ASSERT_TRUE(hit) << "axis " << axis << " side " << side << " ray " << i;
        // The true distance to the face's plane along the float ray, in double.
        const Eigen::Vector3d o = origin.cast<double>(), d = direction.cast<double>().normalized();
        const double expected = (target[axis] - o[axis]) / d[axis];
        EXPECT_NEAR(hit->t, expected, 1e-5 * expected) << "axis " << axis << " ray " << i;
        EXPECT_NEAR((hit->normal.cast<double>() - outward).norm(), 0, 1e-6);
        EXPECT_LT(hit->normal.dot(direction), 0) << "the normal faces back toward the ray";
        // The primitive is a triangle of that face: its corners lie in the face's plane.
        ASSERT_GE(hit->primitive, 0);
        ASSERT_LT(hit->primitive, box.faces.cols());
        for (int k = 0; k < 3; ++k) EXPECT_EQ(Corner(box, hit->primitive, k)[axis], target[axis]);
      }
    }
}

TEST(RayCasterTest, TheDirectionsLengthDoesNotChangeTheDistance) {
  const RayCaster caster(BoxSpanning(kLo, kHi));
  const Eigen::Vector3f origin(0.5f, 0.25f, 20.0f);
  const std::optional<RayHit> unit = caster.Cast(origin, {0, 0, -1});
  const std::optional<RayHit> long_ray = caster.Cast(origin, {0, 0, -1000});
  const std::optional<RayHit> short_ray = caster.Cast(origin, {0, 0, -1e-20f});
  ASSERT_TRUE(unit && long_ray && short_ray);
  EXPECT_FLOAT_EQ(unit->t, 15.0f);
  EXPECT_EQ(long_ray->t, unit->t);
  EXPECT_EQ(short_ray->t, unit->t);
}

TEST(RayCasterTest, RaysMissWhereNothingLies) {
  const RayCaster caster(BoxSpanning(kLo, kHi));
  // Beside the box, away from it, parallel to a face just outside it.
  EXPECT_FALSE(caster.Cast({2.01f, 0, 20}, {0, 0, -1}));
  EXPECT_FALSE(caster.Cast({0, 0, 20}, {0, 0, 1}));
  EXPECT_FALSE(caster.Cast({-10, 0, 5.01f}, {1, 0, 0}));
  EXPECT_FALSE(caster.Cast({0, -20, 0}, {1, 0.001f, 0}));
  // Short of the box: t_max is the reach; at 15 exactly (plus rounding) it hits.
  EXPECT_FALSE(caster.Cast({0.5f, 0.25f, 20}, {0, 0, -1}, 14.9f));
  EXPECT_TRUE(caster.Cast({0.5f, 0.25f, 20}, {0, 0, -1}, 15.001f));
  EXPECT_FALSE(caster.Cast({0.5f, 0.25f, 20}, {0, 0, -1}, 0.0f));
}

TEST(RayCasterTest, FromInsideTheNormalFacesAway) {
  const RayCaster caster(BoxSpanning(kLo, kHi));
  const Eigen::Vector3f inside(0.5f, 0.5f, 2.5f);
  const Eigen::Vector3f directions[] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                        {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
  const float distances[] = {1.5f, 1.5f, 3.5f, 3.5f, 2.5f, 2.0f};
  for (int k = 0; k < 6; ++k) {
    const std::optional<RayHit> hit = caster.Cast(inside, directions[k]);
    ASSERT_TRUE(hit) << k;
    EXPECT_NEAR(hit->t, distances[k], 1e-5 * distances[k]) << k;
    EXPECT_NEAR((hit->normal - directions[k]).norm(), 0, 1e-6) << "a back face, seen from inside";
  }
}

TEST(RayCasterTest, APartsFirstHitIsTheNearestOfAllItsTriangles) {
  const TriangleMesh part = GenerateCranfieldPart(CranfieldPart::kAngleBracket, 32);
  const RayCaster caster(part);
  const double size = Diagonal(part.vertices);
  const Eigen::Vector3d centre =
      0.5 *
      (part.vertices.rowwise().minCoeff() + part.vertices.rowwise().maxCoeff()).cast<double>();
  Rng rng(11);
  int hits = 0, misses = 0;
  for (int i = 0; i < 400; ++i) {
    // From around the part toward points near its centre: some hit, some pass through holes.
    const Eigen::Vector3f origin = (centre + size * RandomDirection(rng)).cast<float>();
    const Eigen::Vector3d aim = centre + 0.4 * size * rng.Uniform() * RandomDirection(rng);
    const Eigen::Vector3f direction = (aim - origin.cast<double>()).cast<float>();
    const Eigen::Vector3d o = origin.cast<double>(), d = direction.cast<double>().normalized();
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index f = 0; f < part.faces.cols(); ++f)
      best = std::min(
          best, BruteRayTriangle(o, d, Corner(part, f, 0), Corner(part, f, 1), Corner(part, f, 2)));
    const std::optional<RayHit> hit = caster.Cast(origin, direction);
    if (!std::isfinite(best)) {
      EXPECT_FALSE(hit) << "ray " << i << " hit at " << hit->t;
      ++misses;
      continue;
    }
    ASSERT_TRUE(hit) << "ray " << i << " missed the hit at " << best;
    ++hits;
    EXPECT_NEAR(hit->t, best, 1e-5 * best) << "ray " << i;
    // The normal is the hit triangle's face normal and the hit point lies in its plane.
    const Eigen::Vector3d a = Corner(part, hit->primitive, 0), b = Corner(part, hit->primitive, 1),
                          c = Corner(part, hit->primitive, 2);
    const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
    EXPECT_NEAR((hit->normal.cast<double>() - n).norm(), 0, 1e-6) << "ray " << i;
    EXPECT_NEAR((o + double(hit->t) * d - a).dot(n), 0, 1e-5 * size) << "ray " << i;
    EXPECT_NEAR(hit->normal.norm(), 1.0f, 1e-6f);
  }
  EXPECT_GT(hits, 100);
  EXPECT_GT(misses, 20);
}

// Points on a grid 1 apart, spheres of radius 0.3: no two touch.
Points Grid() {
  Points points(3, 125);
  for (int i = 0; i < 125; ++i) points.col(i) << float(i % 5), float(i / 5 % 5), float(i / 25);
  return points;
}

TEST(RayCasterTest, ACloudsRaysHitTheSphereOfThePointTheyAimAt) {
  const Points points = Grid();
  constexpr float kRadius = 0.3f;
  const RayCaster caster(points, kRadius);
  EXPECT_EQ(caster.kind(), SurfaceKind::kPoints);
  Rng rng(3);
  for (int i = 0; i < 300; ++i) {
    const Eigen::Index target = rng.UniformInt(0, points.cols() - 1);
    const Eigen::Vector3d p = points.col(target).cast<double>();
    // From outside the grid toward the target, off its centre by less than the radius.
    const Eigen::Vector3d d = RandomDirection(rng);
    const Eigen::Vector3d off =
        (d.cross(RandomDirection(rng))).normalized() * rng.Uniform(0, 0.9 * kRadius);
    const Eigen::Vector3f origin = (p + off - 12.0 * d).cast<float>();
    const std::optional<RayHit> hit = caster.Cast(origin, d.cast<float>());
    ASSERT_TRUE(hit) << "ray " << i;
    const Eigen::Vector3d o = origin.cast<double>();
    const Eigen::Vector3d q = points.col(hit->primitive).cast<double>();
    const Eigen::Vector3d at = o + double(hit->t) * d;
    // On the sphere of the point hit, which is the target or one in front of it.
    EXPECT_NEAR((at - q).norm(), kRadius, 1e-4) << "ray " << i;
    EXPECT_LE(hit->t, (p - o).norm()) << "ray " << i;
    EXPECT_NEAR((hit->normal.cast<double>() - (at - q).normalized()).norm(), 0, 1e-3);
    EXPECT_LT(hit->normal.dot(d.cast<float>()), 0) << "the normal faces back toward the ray";
    if (hit->primitive == target) {
      // The sphere's near side: t = distance to the centre along the ray less the half chord.
      const double along = (p - o).dot(d), across2 = (p - o).squaredNorm() - along * along;
      const double expected = along - std::sqrt(kRadius * kRadius - across2);
      EXPECT_NEAR(hit->t, expected, 1e-5 * expected) << "ray " << i;
    }
  }
  // Between the spheres, along a grid line offset by half a spacing: nothing.
  EXPECT_FALSE(caster.Cast({-5, 0.5f, 0.5f}, {1, 0, 0}));
  EXPECT_FALSE(caster.Cast({0.5f, 0.5f, -5}, {0, 0, 1}));
  // Along a row of points: the first sphere's near side.
  const std::optional<RayHit> row = caster.Cast({-5, 1, 2}, {1, 0, 0});
  ASSERT_TRUE(row);
  EXPECT_NEAR(row->t, 5.0f - kRadius, 1e-5f);
  EXPECT_EQ(row->primitive, 5 + 50);
  EXPECT_NEAR((row->normal - Eigen::Vector3f(-1, 0, 0)).norm(), 0, 1e-5f);
}

TEST(RayCasterTest, CastAllIsCastForEveryRayOnAnyNumberOfThreads) {
  const TriangleMesh part = GenerateCranfieldPart(CranfieldPart::kAngleBracket, 32);
  const RayCaster caster(part);
  const double size = Diagonal(part.vertices);
  Rng rng(17);
  constexpr int kRays = 1000;
  Points origins(3, kRays), directions(3, kRays);
  for (int i = 0; i < kRays; ++i) {
    origins.col(i) = (size * RandomDirection(rng)).cast<float>();
    directions.col(i) =
        (0.3 * size * RandomDirection(rng) - origins.col(i).cast<double>()).cast<float>();
  }
  const std::vector<std::optional<RayHit>> one = caster.CastAll(origins, directions, 1);
  ASSERT_EQ(one.size(), size_t(kRays));
  int hits = 0;
  for (int threads : {1, 3}) {
    const std::vector<std::optional<RayHit>> all = caster.CastAll(origins, directions, threads);
    ASSERT_EQ(all.size(), size_t(kRays));
    for (int i = 0; i < kRays; ++i) {
      const std::optional<RayHit> single = caster.Cast(origins.col(i), directions.col(i));
      ASSERT_EQ(all[i].has_value(), single.has_value()) << "ray " << i;
      ASSERT_EQ(one[i].has_value(), single.has_value()) << "ray " << i;
      if (!single) continue;
      hits += threads == 1;
      // Embree's stream and single-ray paths may round differently in the last bit.
      EXPECT_NEAR(all[i]->t, single->t, 1e-5f * single->t) << "ray " << i;
      EXPECT_EQ(all[i]->t, one[i]->t) << "the same call gives the same answer, ray " << i;
      EXPECT_EQ(all[i]->primitive, one[i]->primitive) << "ray " << i;
    }
  }
  EXPECT_GT(hits, 100);
  // A reach: hits beyond it are none.
  const std::vector<std::optional<RayHit>> near =
      caster.CastAll(origins, directions, 2, 0.5f * size);
  for (int i = 0; i < kRays; ++i)
    if (near[i]) {
      EXPECT_LE(near[i]->t, 0.5f * size);
    }
  EXPECT_TRUE(caster.CastAll(Points(3, 0), Points(3, 0), 4).empty());
}

template <typename F>
void ExpectInvalid(F&& f, const std::string& text) {
  try {
    f();
    FAIL() << "no error; expected one with \"" << text << "\"";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument) << e.what();
    EXPECT_THAT(e.what(), HasSubstr(text));
  }
}

TEST(RayCasterTest, WhatItCannotCastIsNamed) {
  ExpectInvalid([] { RayCaster{TriangleMesh{}}; }, "the mesh has no faces");
  TriangleMesh box = BoxSpanning(kLo, kHi);
  box.vertices(1, 6) = std::numeric_limits<float>::quiet_NaN();
  ExpectInvalid([&] { RayCaster{box}; }, "mesh vertex 6 has a non-finite coordinate");
  box = BoxSpanning(kLo, kHi);
  box.faces(2, 4) = 8;
  ExpectInvalid([&] { RayCaster{box}; }, "mesh face 4 refers to vertex 8 but the mesh has 8");
  ExpectInvalid([] { RayCaster(Points(3, 0), 1.0f); }, "the cloud has no points");
  ExpectInvalid([] { RayCaster(Grid(), 0.0f); }, "radius must be finite and > 0");
  ExpectInvalid([] { RayCaster(Grid(), std::numeric_limits<float>::infinity()); },
                "radius must be finite and > 0");
  Points grid = Grid();
  grid(0, 7) = std::numeric_limits<float>::infinity();
  ExpectInvalid([&] { RayCaster(grid, 0.3f); }, "cloud point 7 has a non-finite coordinate");

  const RayCaster caster(BoxSpanning(kLo, kHi));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  ExpectInvalid([&] { caster.Cast({nan, 0, 0}, {0, 0, 1}); }, "the origin is not finite");
  ExpectInvalid([&] { caster.Cast({0, 0, 9}, {0, nan, 1}); }, "the direction is not finite");
  ExpectInvalid([&] { caster.Cast({0, 0, 9}, {0, 0, 0}); }, "the direction is zero");
  ExpectInvalid([&] { caster.Cast({0, 0, 9}, {0, 0, -1}, -1.0f); }, "t_max must be >= 0");
  ExpectInvalid([&] { caster.Cast({0, 0, 9}, {0, 0, -1}, nan); }, "t_max must be >= 0");
  Points origins = Points::Zero(3, 4), directions = Points::Ones(3, 4);
  directions.col(2).setZero();
  ExpectInvalid([&] { caster.CastAll(origins, directions, 2); }, "the direction of ray 2 is zero");
  ExpectInvalid([&] { caster.CastAll(origins, Points::Ones(3, 3), 2); },
                "4 origins for 3 directions");
}

}  // namespace
}  // namespace r3pm
