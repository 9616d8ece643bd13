#include "r3pm/inspection/ray_caster.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <string>

#include "embree_device.h"
#include "r3pm/common/error.h"
#include "r3pm/common/parallel.h"

namespace r3pm {
namespace {

// Rays go to Embree's stream interface this many at a time: enough for it to
// trace neighbours together, few enough to live on the stack.
constexpr unsigned kStream = 64;

struct Ray {
  Eigen::Vector3f origin;
  Eigen::Vector3f direction;  // unit
};

// The ray with its direction made unit, or none when Cast's contract refuses it.
std::optional<Ray> MakeRay(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction,
                           float t_max) {
  if (!origin.allFinite() || !direction.allFinite() || !(t_max >= 0)) return std::nullopt;
  // In double: a direction of tiny floats still has a length.
  const Eigen::Vector3d d = direction.cast<double>();
  const double length = d.norm();
  if (!(length > 0)) return std::nullopt;
  return Ray{origin, (d / length).cast<float>()};
}

// Says what MakeRay refused; `which` names the ray ("" for Cast's one).
[[noreturn]] void ThrowBadRay(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction,
                              float t_max, const std::string& which) {
  std::string what;
  if (!(t_max >= 0))
    what = "t_max must be >= 0, got " + std::to_string(t_max);
  else if (!origin.allFinite())
    what = "the origin" + which + " is not finite";
  else if (!direction.allFinite())
    what = "the direction" + which + " is not finite";
  else
    what = "the direction" + which + " is zero";
  throw Error(ErrorCode::kInvalidArgument, "RayCaster: " + what);
}

void ToEmbree(const Ray& ray, float t_max, RTCRayHit& out) {
  out.ray.org_x = ray.origin.x();
  out.ray.org_y = ray.origin.y();
  out.ray.org_z = ray.origin.z();
  out.ray.tnear = 0;
  out.ray.dir_x = ray.direction.x();
  out.ray.dir_y = ray.direction.y();
  out.ray.dir_z = ray.direction.z();
  out.ray.time = 0;
  out.ray.tfar = t_max;
  out.ray.mask = ~0u;
  out.ray.id = 0;
  out.ray.flags = 0;
  out.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  out.hit.primID = RTC_INVALID_GEOMETRY_ID;
  out.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

}  // namespace

struct RayCaster::Impl {
  SurfaceKind kind = SurfaceKind::kMesh;
  RTCScene scene = nullptr;
  // A mesh's unit face normals, computed in double (zero for a zero-area face).
  Eigen::Matrix3Xf face_normals;
  // A cloud's spheres as Embree holds them (x, y, z, radius), owned by the scene.
  const float* spheres = nullptr;

  ~Impl() {
    if (scene != nullptr) rtcReleaseScene(scene);
  }

  // Embree's scene of one geometry of `type`, whose buffers `fill` sets.
  void Build(RTCGeometryType type, const std::function<void(RTCGeometry)>& fill);
  std::optional<RayHit> Resolve(const Ray& ray, const RTCRayHit& hit) const;
};

void RayCaster::Impl::Build(RTCGeometryType type, const std::function<void(RTCGeometry)>& fill) {
  RTCDevice device = embree::Device();
  embree::ClearError(device);
  scene = rtcNewScene(device);
  embree::CheckError(device, "creating the scene");
  // Robust: a ray through the shared edge of two triangles must not slip
  // between them, or the picture shows a pinhole of background in the part.
  rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
  RTCGeometry geometry = rtcNewGeometry(device, type);
  embree::CheckError(device, "creating the geometry");
  // Released with the scene whatever happens below (the scene holds it once attached).
  struct Release {
    RTCGeometry g;
    ~Release() { rtcReleaseGeometry(g); }
  } release{geometry};
  fill(geometry);
  rtcCommitGeometry(geometry);
  embree::CheckError(device, "committing the geometry");
  rtcAttachGeometry(scene, geometry);
  embree::CheckError(device, "attaching the geometry");
  rtcCommitScene(scene);
  embree::CheckError(device, "building the BVH");
}

std::optional<RayHit> RayCaster::Impl::Resolve(const Ray& ray, const RTCRayHit& hit) const {
  if (hit.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
  RayHit out;
  out.t = hit.ray.tfar;
  out.primitive = static_cast<int32_t>(hit.hit.primID);
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();
  if (kind == SurfaceKind::kMesh) {
    normal = face_normals.col(out.primitive);
  } else {
    const float* s = spheres + 4 * static_cast<size_t>(out.primitive);
    normal = (ray.origin + out.t * ray.direction - Eigen::Vector3f(s[0], s[1], s[2])).normalized();
  }
  // Embree's own normal where ours has none (a face whose corners lie on a
  // line, a hit at a sphere's centre); the way back as a last resort.
  if (!(normal.squaredNorm() > 0.5f)) {
    normal = Eigen::Vector3f(hit.hit.Ng_x, hit.hit.Ng_y, hit.hit.Ng_z);
    normal = normal.squaredNorm() > 0 ? Eigen::Vector3f(normal.normalized()) : -ray.direction;
  }
  out.normal = normal;
  return out;
}

RayCaster::RayCaster(const TriangleMesh& mesh) : impl_(std::make_unique<Impl>()) {
  impl_->kind = SurfaceKind::kMesh;
  const Eigen::Index vertices = mesh.vertices.cols(), faces = mesh.faces.cols();
  if (mesh.empty() || vertices == 0)
    throw Error(ErrorCode::kInvalidArgument, "RayCaster: the mesh has no faces");
  if (vertices > std::numeric_limits<int32_t>::max() ||
      faces > std::numeric_limits<int32_t>::max() / 3)
    throw Error(ErrorCode::kInvalidArgument,
                "RayCaster: the mesh has too many vertices or faces (" + std::to_string(vertices) +
                    ", " + std::to_string(faces) + ")");
  for (Eigen::Index v = 0; v < vertices; ++v)
    if (!mesh.vertices.col(v).allFinite())
      throw Error(ErrorCode::kInvalidArgument,
                  "RayCaster: mesh vertex " + std::to_string(v) + " has a non-finite coordinate");
  impl_->face_normals.setZero(3, faces);
  for (Eigen::Index f = 0; f < faces; ++f) {
    Eigen::Vector3d corners[3];
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.faces(k, f);
      if (v < 0 || v >= vertices)
        throw Error(ErrorCode::kInvalidArgument, "RayCaster: mesh face " + std::to_string(f) +
                                                     " refers to vertex " + std::to_string(v) +
                                                     " but the mesh has " +
                                                     std::to_string(vertices) + " vertices");
      corners[k] = mesh.vertices.col(v).cast<double>();
    }
    const Eigen::Vector3d cross = (corners[1] - corners[0]).cross(corners[2] - corners[0]);
    const double length = cross.norm();
    if (length > 0) impl_->face_normals.col(f) = (cross / length).cast<float>();
  }
  impl_->Build(RTC_GEOMETRY_TYPE_TRIANGLE, [&](RTCGeometry geometry) {
    RTCDevice device = embree::Device();
    auto* vertex_buffer = static_cast<float*>(
        rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                3 * sizeof(float), static_cast<size_t>(vertices)));
    embree::CheckError(device, "allocating the vertex buffer");
    auto* index_buffer = static_cast<uint32_t*>(
        rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                3 * sizeof(uint32_t), static_cast<size_t>(faces)));
    embree::CheckError(device, "allocating the index buffer");
    std::memcpy(vertex_buffer, mesh.vertices.data(), 3 * sizeof(float) * size_t(vertices));
    for (size_t i = 0; i < 3 * size_t(faces); ++i)
      index_buffer[i] = static_cast<uint32_t>(mesh.faces.data()[i]);
  });
}

RayCaster::RayCaster(const Points& points, float radius) : impl_(std::make_unique<Impl>()) {
  impl_->kind = SurfaceKind::kPoints;
  const Eigen::Index n = points.cols();
  if (n == 0) throw Error(ErrorCode::kInvalidArgument, "RayCaster: the cloud has no points");
  if (n > std::numeric_limits<int32_t>::max())
    throw Error(ErrorCode::kInvalidArgument,
                "RayCaster: the cloud has too many points (" + std::to_string(n) + ")");
  if (!(std::isfinite(radius) && radius > 0))
    throw Error(
        ErrorCode::kInvalidArgument,
        "RayCaster: the point radius must be finite and > 0, got " + std::to_string(radius));
  for (Eigen::Index i = 0; i < n; ++i)
    if (!points.col(i).allFinite())
      throw Error(ErrorCode::kInvalidArgument,
                  "RayCaster: cloud point " + std::to_string(i) + " has a non-finite coordinate");
  if (!rtcGetDeviceProperty(embree::Device(), RTC_DEVICE_PROPERTY_POINT_GEOMETRY_SUPPORTED))
    throw Error(ErrorCode::kUnsupported,
                "RayCaster: this Embree library was built without point geometry");
  impl_->Build(RTC_GEOMETRY_TYPE_SPHERE_POINT, [&](RTCGeometry geometry) {
    auto* spheres = static_cast<float*>(rtcSetNewGeometryBuffer(
        geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, 4 * sizeof(float), size_t(n)));
    embree::CheckError(embree::Device(), "allocating the point buffer");
    for (Eigen::Index i = 0; i < n; ++i) {
      float* s = spheres + 4 * i;
      s[0] = points(0, i), s[1] = points(1, i), s[2] = points(2, i), s[3] = radius;
    }
    impl_->spheres = spheres;
  });
}

RayCaster::~RayCaster() = default;
RayCaster::RayCaster(RayCaster&&) noexcept = default;
RayCaster& RayCaster::operator=(RayCaster&&) noexcept = default;

SurfaceKind RayCaster::kind() const {
  return impl_->kind;
}

std::optional<RayHit> RayCaster::Cast(const Eigen::Vector3f& origin,
                                      const Eigen::Vector3f& direction, float t_max) const {
  const std::optional<Ray> checked = MakeRay(origin, direction, t_max);
  if (!checked) ThrowBadRay(origin, direction, t_max, "");
  const Ray& ray = *checked;
  RTCRayHit hit;
  ToEmbree(ray, t_max, hit);
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  rtcIntersect1(impl_->scene, &context, &hit);
  return impl_->Resolve(ray, hit);
}

std::vector<std::optional<RayHit>> RayCaster::CastAll(const Points& origins,
                                                      const Points& directions, int threads,
                                                      float t_max) const {
  if (origins.cols() != directions.cols())
    throw Error(ErrorCode::kInvalidArgument,
                "RayCaster: " + std::to_string(origins.cols()) + " origins for " +
                    std::to_string(directions.cols()) + " directions (one per ray)");
  // Every ray is checked before any is cast: a bad one fails the call whole.
  std::vector<Ray> rays(static_cast<size_t>(origins.cols()));
  for (Eigen::Index i = 0; i < origins.cols(); ++i) {
    const std::optional<Ray> ray = MakeRay(origins.col(i), directions.col(i), t_max);
    if (!ray) ThrowBadRay(origins.col(i), directions.col(i), t_max, " of ray " + std::to_string(i));
    rays[size_t(i)] = *ray;
  }
  std::vector<std::optional<RayHit>> out(rays.size());
  ParallelFor(origins.cols(), threads, [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    // Coherent: Embree traces the stream in packets, twice as fast on a
    // picture's rows of parallel rays; scattered rays are as right, if slower.
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    RTCRayHit batch[kStream];
    for (std::ptrdiff_t first = begin; first < end; first += kStream) {
      const auto count = static_cast<unsigned>(std::min<std::ptrdiff_t>(kStream, end - first));
      for (unsigned k = 0; k < count; ++k) ToEmbree(rays[size_t(first) + k], t_max, batch[k]);
      rtcIntersect1M(impl_->scene, &context, batch, count, sizeof(RTCRayHit));
      for (unsigned k = 0; k < count; ++k)
        out[size_t(first) + k] = impl_->Resolve(rays[size_t(first) + k], batch[k]);
    }
  });
  return out;
}

}  // namespace r3pm
