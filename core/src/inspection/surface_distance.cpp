#include "r3pm/inspection/surface_distance.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <string>
#include <unordered_map>
#include <utility>

#include "embree_device.h"
#include "r3pm/common/error.h"
#include "r3pm/common/parallel.h"
#include "r3pm/geometry/kdtree.h"

namespace r3pm {
namespace {

// Barycentric weights this close to 0 put the nearest point on the edge or
// vertex they border: neighbouring triangles then agree on the feature whose
// pseudo-normal decides the sign, whatever rounding told each of them.
constexpr double kFeatureSnap = 1e-9;
// The query radius is shrunk to the best distance times this: Embree culls
// boxes in float, and a triangle tied with the best to the last bit must still
// be seen.
constexpr float kRadiusSlack = 1.0f + 1e-6f;

// The nearest feature of a triangle: its face, edge k (corners k and k+1 mod 3)
// or vertex k.
enum class Feature : uint8_t { kFace, kEdge, kVertex };

struct TriangleHit {
  Eigen::Vector3d point;
  double squared_distance = 0;
  Feature feature = Feature::kFace;
  int index = 0;  // which edge or vertex
};

// The feature that barycentric weights (wa, wb, wc) of the nearest point lie on.
void ClassifyFeature(const Eigen::Vector3d& weights, TriangleHit& hit) {
  int zeros = 0, zero = 0;
  for (int k = 0; k < 3; ++k)
    if (weights[k] <= kFeatureSnap) {
      ++zeros;
      zero = k;
    }
  if (zeros >= 2) {
    hit.feature = Feature::kVertex;
    weights.maxCoeff(&hit.index);
  } else if (zeros == 1) {
    // The edge opposite the corner without weight: corner 0 → edge 1 (corners 1, 2).
    hit.feature = Feature::kEdge;
    hit.index = (zero + 1) % 3;
  } else {
    hit.feature = Feature::kFace;
  }
}

// Nearest point of segment [a, b] to p as the weight of b.
double SegmentParameter(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                        const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double length2 = ab.squaredNorm();
  if (!(length2 > 0)) return 0;
  return std::clamp((p - a).dot(ab) / length2, 0.0, 1.0);
}

// Exact nearest point of triangle (a, b, c) to p: Ericson's region method
// (Real-Time Collision Detection, 5.1.5) in double. The face weights are his
// va, vb, vc written as n . (cross products) (Lagrange's identity): a and p are
// floats, so n = ab x ac and the cross products are exact to the last bit and
// slivers keep their sign, where his differences of products cancel. Edge
// parameters divide by the edge's own length for the same reason. A degenerate
// triangle (a segment or a point) has no face region: its nearest point is on
// an edge.
TriangleHit ClosestOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                              const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  TriangleHit hit;
  Eigen::Vector3d w;  // barycentric weights of a, b, c
  const Eigen::Vector3d ab = b - a, ac = c - a, bc = c - b;
  const Eigen::Vector3d n = ab.cross(ac);
  const double n2 = n.squaredNorm();
  if (!(n2 > 1e-30 * ab.squaredNorm() * ac.squaredNorm())) {
    const Eigen::Vector3d corners[3] = {a, b, c};
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d& from = corners[k];
      const Eigen::Vector3d& to = corners[(k + 1) % 3];
      const double t = SegmentParameter(p, from, to);
      const Eigen::Vector3d q = from + t * (to - from);
      const double d2 = (p - q).squaredNorm();
      if (d2 < best) {
        best = d2;
        w.setZero();
        w[k] = 1 - t;
        w[(k + 1) % 3] = t;
        hit.point = q;
      }
    }
    hit.squared_distance = best;
    ClassifyFeature(w, hit);
    return hit;
  }
  const Eigen::Vector3d ap = p - a, bp = p - b, cp = p - c;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  const double bc_b = bc.dot(bp), bc_c = bc.dot(cp);  // Ericson's d4 - d3 and d6 - d5
  bool face = false;
  if (d1 <= 0 && d2 <= 0) {
    w = {1, 0, 0};
  } else if (d3 >= 0 && d4 <= d3) {
    w = {0, 1, 0};
  } else if (d6 >= 0 && d5 <= d6) {
    w = {0, 0, 1};
  } else {
    const double vc = n.dot(ab.cross(ap));
    const double vb = n.dot(ap.cross(ac));
    const double va = n.dot(bc.cross(bp));
    if (vc <= 0 && d1 >= 0 && d3 <= 0) {
      const double t = std::clamp(d1 / ab.squaredNorm(), 0.0, 1.0);
      w = {1 - t, t, 0};
    } else if (vb <= 0 && d2 >= 0 && d6 <= 0) {
      const double t = std::clamp(d2 / ac.squaredNorm(), 0.0, 1.0);
      w = {1 - t, 0, t};
    } else if (va <= 0 && bc_b >= 0 && bc_c <= 0) {
      const double t = std::clamp(bc_b / bc.squaredNorm(), 0.0, 1.0);
      w = {0, 1 - t, t};
    } else {
      const double sum = va + vb + vc;
      w = Eigen::Vector3d(va, vb, vc) / sum;
      face = true;
    }
  }
  // Vertices are taken exactly and the face point as the projection onto the
  // plane, so that the distance does not carry the weights' rounding.
  if (face)
    hit.point = p - (n.dot(ap) / n2) * n;
  else if (w[0] == 1)
    hit.point = a;
  else if (w[1] == 1)
    hit.point = b;
  else if (w[2] == 1)
    hit.point = c;
  else
    hit.point = w[0] * a + w[1] * b + w[2] * c;
  hit.squared_distance = (p - hit.point).squaredNorm();
  ClassifyFeature(w, hit);
  return hit;
}

uint64_t EdgeKey(int32_t u, int32_t v) {
  if (u > v) std::swap(u, v);
  return (static_cast<uint64_t>(static_cast<uint32_t>(u)) << 32) | static_cast<uint32_t>(v);
}

// Per vertex, the index of the first vertex at the same position: meshes read
// from formats that split vertices (OBJ with normals, unwelded STL) still get
// shared edges and vertex normals. -0 and +0 are one position.
std::vector<int32_t> WeldedIndices(const Points& vertices) {
  const Eigen::Index n = vertices.cols();
  std::vector<int32_t> order(static_cast<size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  auto key = [&](int32_t i) {
    const auto v = vertices.col(i);
    return std::array<float, 3>{v.x() + 0.0f, v.y() + 0.0f, v.z() + 0.0f};
  };
  std::sort(order.begin(), order.end(), [&](int32_t a, int32_t b) {
    const auto ka = key(a), kb = key(b);
    return ka != kb ? ka < kb : a < b;
  });
  std::vector<int32_t> welded(static_cast<size_t>(n));
  for (size_t i = 0; i < order.size(); ++i)
    welded[static_cast<size_t>(order[i])] = i > 0 && key(order[i]) == key(order[i - 1])
                                                ? welded[static_cast<size_t>(order[i - 1])]
                                                : order[i];
  return welded;
}

}  // namespace

const char* ToString(SurfaceKind kind) {
  return kind == SurfaceKind::kMesh ? "mesh" : "points";
}

struct SurfaceDistance::Impl {
  SurfaceKind kind = SurfaceKind::kMesh;
  TriangleMesh mesh;
  Points points;  // a cloud's points
  KdTree tree;    // on `points`
  double area = 0;
  // Angle-weighted pseudo-normals (Baerentzen & Aanaes 2005), pointing out:
  // per face its unit normal (zero when degenerate), per face and edge slot
  // 3 f + k (corners k, k+1) the sum of the normals of the faces on that edge,
  // per vertex the sum of its faces' normals weighted by their angle there.
  // Float: they only give a sign, and a million-face mesh keeps them in 48 MB.
  Eigen::Matrix3Xf face_normals;
  Eigen::Matrix3Xf edge_normals;
  Eigen::Matrix3Xf vertex_normals;
  RTCScene scene = nullptr;

  ~Impl() {
    if (scene != nullptr) rtcReleaseScene(scene);
  }

  Eigen::Vector3d Corner(int32_t face, int k) const {
    return mesh.vertices.col(mesh.faces(k, face)).cast<double>();
  }

  void BuildNormals();
  void BuildScene();
  SurfacePoint ClosestOnMesh(const Eigen::Vector3f& query) const;

  struct MeshQuery {
    const Impl* impl = nullptr;
    Eigen::Vector3d query;
    TriangleHit best;
    int32_t face = -1;
  };
  static bool VisitTriangle(RTCPointQueryFunctionArguments* args);
};

// Embree's callback for each triangle in a leaf the query sphere reaches:
// keeps the nearest point so far and shrinks the sphere to it.
bool SurfaceDistance::Impl::VisitTriangle(RTCPointQueryFunctionArguments* args) {
  auto* state = static_cast<MeshQuery*>(args->userPtr);
  const int32_t face = static_cast<int32_t>(args->primID);
  const Impl& impl = *state->impl;
  const TriangleHit hit = ClosestOnTriangle(state->query, impl.Corner(face, 0),
                                            impl.Corner(face, 1), impl.Corner(face, 2));
  if (state->face >= 0 && !(hit.squared_distance < state->best.squared_distance)) return false;
  state->best = hit;
  state->face = face;
  const float radius = static_cast<float>(std::sqrt(hit.squared_distance)) * kRadiusSlack;
  if (radius < args->query->radius) {
    args->query->radius = radius;
    return true;
  }
  return false;
}

void SurfaceDistance::Impl::BuildNormals() {
  const Eigen::Index faces = mesh.faces.cols();
  const std::vector<int32_t> welded = WeldedIndices(mesh.vertices);
  face_normals.setZero(3, faces);
  edge_normals.setZero(3, 3 * faces);
  Eigen::Matrix3Xd vertex_sums = Eigen::Matrix3Xd::Zero(3, mesh.vertices.cols());
  std::unordered_map<uint64_t, Eigen::Vector3d> edges;
  edges.reserve(static_cast<size_t>(2 * faces));
  area = 0;
  for (Eigen::Index f = 0; f < faces; ++f) {
    const int32_t face = static_cast<int32_t>(f);
    const Eigen::Vector3d a = Corner(face, 0), b = Corner(face, 1), c = Corner(face, 2);
    const Eigen::Vector3d cross = (b - a).cross(c - a);
    const double length = cross.norm();
    area += 0.5 * length;
    const Eigen::Vector3d n =
        length > 0 ? Eigen::Vector3d(cross / length) : Eigen::Vector3d::Zero();
    face_normals.col(f) = n.cast<float>();
    const Eigen::Vector3d corners[3] = {a, b, c};
    for (int k = 0; k < 3; ++k) {
      const int32_t u = welded[static_cast<size_t>(mesh.faces(k, f))];
      const int32_t v = welded[static_cast<size_t>(mesh.faces((k + 1) % 3, f))];
      auto [it, inserted] = edges.try_emplace(EdgeKey(u, v), Eigen::Vector3d::Zero());
      it->second += n;
      // The angle at corner k, from atan2: exact for slivers where acos is not.
      const Eigen::Vector3d e1 = corners[(k + 1) % 3] - corners[k];
      const Eigen::Vector3d e2 = corners[(k + 2) % 3] - corners[k];
      const double angle = std::atan2(e1.cross(e2).norm(), e1.dot(e2));
      vertex_sums.col(u) += angle * n;
    }
  }
  for (Eigen::Index f = 0; f < faces; ++f)
    for (int k = 0; k < 3; ++k) {
      const int32_t u = welded[static_cast<size_t>(mesh.faces(k, f))];
      const int32_t v = welded[static_cast<size_t>(mesh.faces((k + 1) % 3, f))];
      edge_normals.col(3 * f + k) = edges.at(EdgeKey(u, v)).cast<float>();
    }
  // Split copies of a vertex share the welded one's normal.
  vertex_normals.resize(3, mesh.vertices.cols());
  for (Eigen::Index i = 0; i < mesh.vertices.cols(); ++i)
    vertex_normals.col(i) = vertex_sums.col(welded[static_cast<size_t>(i)]).cast<float>();
}

void SurfaceDistance::Impl::BuildScene() {
  RTCDevice device = embree::Device();
  embree::ClearError(device);
  scene = rtcNewScene(device);
  embree::CheckError(device, "creating the scene");
  RTCGeometry geometry = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  embree::CheckError(device, "creating the triangle geometry");
  // Released with the scene whatever happens below (the scene holds it once attached).
  struct Release {
    RTCGeometry g;
    ~Release() { rtcReleaseGeometry(g); }
  } release{geometry};
  const size_t vertex_count = static_cast<size_t>(mesh.vertices.cols());
  const size_t face_count = static_cast<size_t>(mesh.faces.cols());
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), vertex_count));
  embree::CheckError(device, "allocating the vertex buffer");
  auto* indices = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), face_count));
  embree::CheckError(device, "allocating the index buffer");
  std::memcpy(vertices, mesh.vertices.data(), 3 * sizeof(float) * vertex_count);
  for (size_t i = 0; i < 3 * face_count; ++i)
    indices[i] = static_cast<uint32_t>(mesh.faces.data()[i]);
  rtcCommitGeometry(geometry);
  embree::CheckError(device, "committing the triangle geometry");
  rtcAttachGeometry(scene, geometry);
  embree::CheckError(device, "attaching the triangle geometry");
  rtcCommitScene(scene);
  embree::CheckError(device, "building the BVH");
}

SurfacePoint SurfaceDistance::Impl::ClosestOnMesh(const Eigen::Vector3f& query) const {
  MeshQuery state;
  state.impl = this;
  state.query = query.cast<double>();
  RTCPointQuery point_query;
  point_query.x = query.x();
  point_query.y = query.y();
  point_query.z = query.z();
  point_query.time = 0;
  point_query.radius = std::numeric_limits<float>::infinity();
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  rtcPointQuery(scene, &point_query, &context, VisitTriangle, &state);
  if (state.face < 0)
    throw Error(ErrorCode::kInternal, "SurfaceDistance: Embree's point query met no triangle");
  const TriangleHit& hit = state.best;
  const Eigen::Index f = state.face;
  const Eigen::Vector3f normal = hit.feature == Feature::kFace ? face_normals.col(f)
                                 : hit.feature == Feature::kEdge
                                     ? edge_normals.col(3 * f + hit.index)
                                     : vertex_normals.col(mesh.faces(hit.index, f));
  const double distance = std::sqrt(hit.squared_distance);
  const bool inside = (state.query - hit.point).dot(normal.cast<double>()) < 0;
  SurfacePoint out;
  out.distance = static_cast<float>(inside ? -distance : distance);
  out.closest = hit.point.cast<float>();
  out.face = state.face;
  return out;
}

SurfaceDistance::SurfaceDistance(TriangleMesh mesh) : impl_(std::make_unique<Impl>()) {
  impl_->kind = SurfaceKind::kMesh;
  const Eigen::Index vertices = mesh.vertices.cols();
  if (mesh.empty() || vertices == 0)
    throw Error(ErrorCode::kInvalidArgument, "SurfaceDistance: the mesh has no faces");
  if (vertices > std::numeric_limits<int32_t>::max() ||
      mesh.faces.cols() > std::numeric_limits<int32_t>::max() / 3)
    throw Error(ErrorCode::kInvalidArgument,
                "SurfaceDistance: the mesh has too many vertices or faces (" +
                    std::to_string(vertices) + ", " + std::to_string(mesh.faces.cols()) + ")");
  for (Eigen::Index v = 0; v < vertices; ++v)
    if (!mesh.vertices.col(v).allFinite())
      throw Error(ErrorCode::kInvalidArgument, "SurfaceDistance: mesh vertex " + std::to_string(v) +
                                                   " has a non-finite coordinate");
  for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int v = mesh.faces(c, f);
      if (v < 0 || v >= vertices)
        throw Error(ErrorCode::kInvalidArgument, "SurfaceDistance: mesh face " + std::to_string(f) +
                                                     " refers to vertex " + std::to_string(v) +
                                                     " but the mesh has " +
                                                     std::to_string(vertices) + " vertices");
    }
  impl_->mesh = std::move(mesh);
  impl_->BuildNormals();
  impl_->BuildScene();
}

SurfaceDistance::SurfaceDistance(Points points) : impl_(std::make_unique<Impl>()) {
  impl_->kind = SurfaceKind::kPoints;
  if (points.cols() == 0)
    throw Error(ErrorCode::kInvalidArgument, "SurfaceDistance: the cloud has no points");
  for (Eigen::Index i = 0; i < points.cols(); ++i)
    if (!points.col(i).allFinite())
      throw Error(ErrorCode::kInvalidArgument, "SurfaceDistance: cloud point " + std::to_string(i) +
                                                   " has a non-finite coordinate");
  impl_->tree = KdTree(points);
  impl_->points = std::move(points);
}

SurfaceDistance::~SurfaceDistance() = default;

SurfaceKind SurfaceDistance::kind() const {
  return impl_->kind;
}

SurfacePoint SurfaceDistance::Closest(const Eigen::Vector3f& query) const {
  if (!query.allFinite())
    throw Error(ErrorCode::kInvalidArgument, "SurfaceDistance: the query point is not finite");
  if (impl_->kind == SurfaceKind::kMesh) return impl_->ClosestOnMesh(query);
  const Neighbor nearest = impl_->tree.Nearest(query);
  SurfacePoint out;
  out.distance = std::sqrt(nearest.squared_distance);
  out.closest = impl_->points.col(nearest.index);
  out.face = static_cast<int32_t>(nearest.index);
  return out;
}

std::vector<float> SurfaceDistance::Distances(const Points& queries, int threads) const {
  std::vector<float> out(static_cast<size_t>(queries.cols()));
  ParallelFor(queries.cols(), threads, [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    for (std::ptrdiff_t i = begin; i < end; ++i)
      out[static_cast<size_t>(i)] = Closest(queries.col(i)).distance;
  });
  return out;
}

const TriangleMesh& SurfaceDistance::mesh() const {
  return impl_->mesh;
}
const Points& SurfaceDistance::points() const {
  return impl_->points;
}
double SurfaceDistance::area() const {
  return impl_->area;
}

}  // namespace r3pm
