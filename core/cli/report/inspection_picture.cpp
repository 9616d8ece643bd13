// The inspection picture (inspection_picture.h). The CAD is shaded by casting
// one orthographic ray per sample (3 x 3 per pixel) through Embree
// (r3pm/inspection/ray_caster.h), not by sorting cairo triangles: a simplified
// CAD mesh has large flat triangles, and a scan point on such a face sorted
// against the face's centroid lands behind it about half the time. Each ray's
// first hit gives the depth (which scan points the part hides), the normal (the
// shading) and the triangle (the creases), without a hand-written rasteriser to
// keep correct. A CAD cloud is cast as a sphere per point. Everything 2D
// (points, text, colour bar, histogram) is cairo.

#include "report/inspection_picture.h"

#include <cairo.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <string_view>

#include "r3pm/common/error.h"
#include "r3pm/inspection/colour_map.h"
#include "r3pm/inspection/ray_caster.h"

namespace r3pm::report {
namespace {

// Enough points to read the deviation field at this picture's size, few enough
// that a scan of millions still draws in well under a second.
constexpr Eigen::Index kMaxDrawnPoints = 30000;
// Points out of tolerance are what a reader looks for: they get their own share
// of the budget so that a handful among millions is never thinned away.
constexpr Eigen::Index kMaxDrawnOutOfTolerance = 10000;
constexpr Eigen::Index kMaxCadPoints = 60000;
constexpr int kSupersample = 3;  // samples per pixel along each axis: smooth edges
constexpr float kEmpty = -std::numeric_limits<float>::infinity();

struct SurfaceDeleter {
  void operator()(cairo_surface_t* surface) const { cairo_surface_destroy(surface); }
};
struct ContextDeleter {
  void operator()(cairo_t* cr) const { cairo_destroy(cr); }
};
using SurfacePtr = std::unique_ptr<cairo_surface_t, SurfaceDeleter>;
using ContextPtr = std::unique_ptr<cairo_t, ContextDeleter>;

void CheckCairo(cairo_status_t status, const std::string& name, const char* what) {
  if (status != CAIRO_STATUS_SUCCESS)
    throw Error(ErrorCode::kInternal,
                name + ": cairo failed " + what + ": " + cairo_status_to_string(status));
}

// ---------------------------------------------------------------------------
// Numbers as the reader sees them, the same in the picture and the HTML.

std::string Fixed(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value);
  std::string text = buffer;
  // "-0.000" reads as a deviation below the surface that is not there.
  if (text.find_first_not_of("-0.") == std::string::npos && text[0] == '-') text.erase(0, 1);
  return text;
}

std::string Count(uint64_t n) {
  std::string digits = std::to_string(n), text;
  for (size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) text += ',';
    text += digits[i];
  }
  return text;
}

std::string Percent(double share) {
  return Fixed(100.0 * share, 1) + " %";
}

// Lengths share one precision, three digits at the tolerance's scale, so that
// figures of one report line up and compare at a glance.
struct Lengths {
  int decimals = 3;
  std::string unit;
  const char* minus = "-";
  bool signs = true;  // false for distances to a CAD cloud: never negative, no sign to show
  std::string operator()(double v) const { return Fixed(v, decimals); }
  // "±" before a half-width, where deviations have a sign.
  std::string HalfWidth(double v) const { return (signs ? "\u00b1" : "") + WithUnit(v); }
  std::string Signed(double v) const {
    if (!signs) return Fixed(v, decimals);
    const std::string text = Fixed(std::abs(v), decimals);
    if (text.find_first_not_of("0.") == std::string::npos) return text;
    return (v < 0 ? minus : "+") + text;
  }
  std::string WithUnit(double v) const { return (*this)(v) + " " + unit; }
  std::string SignedWithUnit(double v) const { return Signed(v) + " " + unit; }
};

Lengths MakeLengths(const InspectionPicture& picture, const char* minus) {
  Lengths lengths;
  lengths.decimals =
      std::clamp(2 - static_cast<int>(std::floor(std::log10(picture.tolerance))), 0, 6);
  lengths.unit = picture.unit;
  lengths.minus = minus;
  lengths.signs = picture.report.reference != SurfaceKind::kPoints;
  return lengths;
}

constexpr const char* kMinusSign = "\u2212";  // the typographic minus, for the picture

// ---------------------------------------------------------------------------
// What is drawn, checked and sorted once for every view.

enum class PointKind { kNone, kInTolerance, kOutOfTolerance };

struct DrawnPoint {
  Eigen::Vector3f position;
  float deviation;
  PointKind kind;
};

bool Unrelated(const InspectionPicture& picture, float deviation) {
  return picture.report.max_deviation > 0 && std::abs(deviation) > picture.report.max_deviation;
}

void Validate(const InspectionPicture& picture, const std::string& name) {
  const auto bad = [&](const std::string& what) {
    throw Error(ErrorCode::kInvalidArgument, name + ": " + what);
  };
  if (picture.deviations.size() != static_cast<size_t>(picture.scan.cols()))
    bad(std::to_string(picture.deviations.size()) + " deviations for " +
        std::to_string(picture.scan.cols()) + " scan points (one per point, NaN for none)");
  if (!std::isfinite(picture.colour_limit) || picture.colour_limit <= 0)
    bad("colour_limit must be finite and > 0, got " + std::to_string(picture.colour_limit));
  if (!std::isfinite(picture.tolerance) || picture.tolerance <= 0)
    bad("tolerance must be finite and > 0, got " + std::to_string(picture.tolerance));
  if (picture.mesh) {
    const TriangleMesh& mesh = *picture.mesh;
    for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f)
      for (int k = 0; k < 3; ++k)
        if (mesh.faces(k, f) < 0 || mesh.faces(k, f) >= mesh.vertices.cols())
          bad("mesh face " + std::to_string(f) + " refers to vertex " +
              std::to_string(mesh.faces(k, f)) + " of " + std::to_string(mesh.vertices.cols()));
  }
}

// An even stride through each kind, so the picture is a fair sample of the scan.
std::vector<DrawnPoint> SelectPoints(const InspectionPicture& picture) {
  std::vector<Eigen::Index> out, rest;
  for (Eigen::Index i = 0; i < picture.scan.cols(); ++i) {
    if (!picture.scan.col(i).allFinite()) continue;
    const float d = picture.deviations[i];
    if (std::isfinite(d) && !Unrelated(picture, d) && std::abs(d) > picture.tolerance)
      out.push_back(i);
    else
      rest.push_back(i);
  }
  const auto stride = [](size_t n, Eigen::Index budget) {
    return std::max<size_t>(1, (n + budget - 1) / std::max<Eigen::Index>(budget, 1));
  };
  const size_t out_stride = stride(out.size(), kMaxDrawnOutOfTolerance);
  const Eigen::Index out_drawn =
      static_cast<Eigen::Index>((out.size() + out_stride - 1) / out_stride);
  const size_t rest_stride = stride(rest.size(), kMaxDrawnPoints - out_drawn);
  std::vector<DrawnPoint> points;
  for (size_t k = 0; k < rest.size(); k += rest_stride) {
    const float d = picture.deviations[rest[k]];
    const bool none = !std::isfinite(d) || Unrelated(picture, d);
    points.push_back(
        {picture.scan.col(rest[k]), d, none ? PointKind::kNone : PointKind::kInTolerance});
  }
  for (size_t k = 0; k < out.size(); k += out_stride)
    points.push_back(
        {picture.scan.col(out[k]), picture.deviations[out[k]], PointKind::kOutOfTolerance});
  return points;
}

// ---------------------------------------------------------------------------
// Views: orthographic cameras, the CAD sampled by one ray per sample.

struct Camera {
  const char* name;
  Eigen::Vector3f right, up, toward;  // toward: from the part to the viewer

  Camera(const char* view_name, const Eigen::Vector3f& to_viewer, const Eigen::Vector3f& up_hint)
      : name(view_name),
        right(up_hint.cross(to_viewer).normalized()),
        up(to_viewer.normalized().cross(right)),
        toward(to_viewer.normalized()) {}
};

// Screen position (pixels inside the panel) and depth (larger = nearer).
struct Projection {
  const Camera* camera;
  float scale = 1, cu = 0, cv = 0, width = 0, height = 0;

  Eigen::Vector3f operator()(const Eigen::Vector3f& p) const {
    return {0.5f * width + (camera->right.dot(p) - cu) * scale,
            0.5f * height - (camera->up.dot(p) - cv) * scale, camera->toward.dot(p)};
  }
  // The point at depth 0 that lands on panel position (x, y).
  Eigen::Vector3f Unproject(float x, float y) const {
    const float u = (x - 0.5f * width) / scale + cu, v = (0.5f * height - y) / scale + cv;
    return u * camera->right + v * camera->up;
  }
};

// What the view's rays met, per sample.
struct DepthImage {
  int width = 0, height = 0;            // samples
  std::vector<float> depth;             // kEmpty where the ray met nothing
  std::vector<float> shade;             // grey level
  std::vector<int32_t> primitive;       // the triangle or CAD point hit
  std::vector<Eigen::Vector3f> normal;  // unit, turned toward the viewer

  DepthImage(int w, int h)
      : width(w),
        height(h),
        depth(size_t(w) * h, kEmpty),
        shade(size_t(w) * h, 0),
        primitive(size_t(w) * h, -1),
        normal(size_t(w) * h, Eigen::Vector3f::Zero()) {}
  size_t Index(int x, int y) const { return size_t(y) * width + x; }
};

struct CadGeometry {
  const TriangleMesh* mesh = nullptr;  // as given: the subtitle's count, the framing
  std::optional<RayCaster> mesh_rays;  // its triangles, for every view
  Points cloud;                        // the CAD cloud, thinned, when there is no mesh
  Eigen::AlignedBox3f box;             // of what is drawn: where the rays start
  float diagonal = 1;
};

// The caster of the mesh's triangles. Faces on a vertex that is not finite have
// no place in a picture: they are left out (the caster refuses them), in a copy
// only when there are any.
std::optional<RayCaster> MeshRays(const TriangleMesh& mesh) {
  std::vector<bool> finite(static_cast<size_t>(mesh.vertices.cols()));
  for (Eigen::Index v = 0; v < mesh.vertices.cols(); ++v)
    finite[size_t(v)] = mesh.vertices.col(v).allFinite();
  if (std::find(finite.begin(), finite.end(), false) == finite.end()) return RayCaster(mesh);
  TriangleMesh kept;
  kept.vertices = mesh.vertices.unaryExpr([](float x) { return std::isfinite(x) ? x : 0.0f; });
  std::vector<Eigen::Index> faces;
  for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f)
    if (finite[mesh.faces(0, f)] && finite[mesh.faces(1, f)] && finite[mesh.faces(2, f)])
      faces.push_back(f);
  if (faces.empty()) return std::nullopt;
  kept.faces.resize(3, static_cast<Eigen::Index>(faces.size()));
  for (size_t k = 0; k < faces.size(); ++k)
    kept.faces.col(static_cast<Eigen::Index>(k)) = mesh.faces.col(faces[k]);
  return RayCaster(kept);
}

CadGeometry PrepareCad(const InspectionPicture& picture, const std::vector<DrawnPoint>& points) {
  CadGeometry cad;
  if (picture.mesh && !picture.mesh->empty()) {
    const TriangleMesh& mesh = *picture.mesh;
    cad.mesh = &mesh;
    for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f)
      for (int k = 0; k < 3; ++k)
        if (mesh.vertices.col(mesh.faces(k, f)).allFinite())
          cad.box.extend(mesh.vertices.col(mesh.faces(k, f)));
    cad.mesh_rays = MeshRays(mesh);
  } else if (picture.cad_points && picture.cad_points->cols() > 0) {
    const Points& all = *picture.cad_points;
    const Eigen::Index stride =
        std::max<Eigen::Index>(1, (all.cols() + kMaxCadPoints - 1) / kMaxCadPoints);
    std::vector<Eigen::Index> kept;
    for (Eigen::Index i = 0; i < all.cols(); i += stride)
      if (all.col(i).allFinite()) kept.push_back(i);
    cad.cloud.resize(3, static_cast<Eigen::Index>(kept.size()));
    for (size_t k = 0; k < kept.size(); ++k) {
      cad.cloud.col(static_cast<Eigen::Index>(k)) = all.col(kept[k]);
      cad.box.extend(all.col(kept[k]));
    }
  }
  Eigen::AlignedBox3f framed = cad.box;
  for (const DrawnPoint& p : points)
    if (p.kind != PointKind::kNone) framed.extend(p.position);
  if (!framed.isEmpty()) cad.diagonal = std::max(framed.diagonal().norm(), 1e-6f);
  return cad;
}

// Fits the CAD (and the inspected scan points) into the panel with a margin.
Projection Fit(const Camera& camera, const CadGeometry& cad, const std::vector<DrawnPoint>& points,
               float width, float height) {
  float u0 = std::numeric_limits<float>::max(), u1 = -u0, v0 = u0, v1 = -u0;
  const auto extend = [&](const Eigen::Vector3f& p) {
    if (!p.allFinite()) return;
    const float u = camera.right.dot(p), v = camera.up.dot(p);
    u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
  };
  if (cad.mesh)
    for (Eigen::Index f = 0; f < cad.mesh->faces.cols(); ++f)
      for (int k = 0; k < 3; ++k) extend(cad.mesh->vertices.col(cad.mesh->faces(k, f)));
  for (Eigen::Index i = 0; i < cad.cloud.cols(); ++i) extend(cad.cloud.col(i));
  for (const DrawnPoint& p : points)
    if (p.kind != PointKind::kNone) extend(p.position);
  Projection projection{&camera};
  projection.width = width;
  projection.height = height;
  if (u0 > u1) return projection;  // nothing to frame
  const float margin = 0.06f * std::min(width, height);
  const float du = std::max(u1 - u0, 1e-6f * cad.diagonal),
              dv = std::max(v1 - v0, 1e-6f * cad.diagonal);
  projection.scale = std::min((width - 2 * margin) / du, (height - 2 * margin) / dv);
  projection.cu = 0.5f * (u0 + u1);
  projection.cv = 0.5f * (v0 + v1);
  return projection;
}

// One ray per sample, straight along the view from in front of the part.
DepthImage CastCad(const CadGeometry& cad, const Projection& projection, int width, int height) {
  DepthImage image(width * kSupersample, height * kSupersample);
  const Camera& camera = *projection.camera;
  const RayCaster* rays = cad.mesh_rays ? &*cad.mesh_rays : nullptr;
  std::optional<RayCaster> cloud_rays;
  float d0 = 0, d1 = 0;
  if (!cad.mesh && cad.cloud.cols() > 0) {
    // A sphere per point, sized in pixels to close the gaps between them, so
    // built per view; nearer points lighter (a cloud's normals would be noise).
    const float area = float(width) * float(height) * 0.35f;
    const float radius = std::clamp(0.8f * std::sqrt(area / cad.cloud.cols()), 1.0f, 4.0f);
    cloud_rays.emplace(cad.cloud, radius / projection.scale);
    rays = &*cloud_rays;
    const Eigen::VectorXf depths = camera.toward.transpose() * cad.cloud;
    d0 = depths.minCoeff(), d1 = depths.maxCoeff();
  }
  if (!rays || cad.box.isEmpty()) return image;
  // Rays start a little in front of the box's nearest corner.
  float front = -std::numeric_limits<float>::infinity();
  for (int c = 0; c < 8; ++c)
    front = std::max(front, camera.toward.dot(cad.box.corner(Eigen::AlignedBox3f::CornerType(c))));
  front += 0.05f * cad.diagonal;
  // A key light from the upper left and a weaker one from the viewer, so that
  // the three faces of a corner all read differently.
  const Eigen::Vector3f key =
      (-0.45f * camera.right + 0.7f * camera.up + 0.55f * camera.toward).normalized();
  // A row at a time: Embree traces neighbouring rays together.
  Points origins(3, image.width), directions(3, image.width);
  directions.colwise() = -camera.toward;
  for (int sy = 0; sy < image.height; ++sy) {
    const float y = (sy + 0.5f) / kSupersample;
    for (int sx = 0; sx < image.width; ++sx)
      origins.col(sx) = projection.Unproject((sx + 0.5f) / kSupersample, y) + front * camera.toward;
    const std::vector<std::optional<RayHit>> hits = rays->CastAll(origins, directions);
    for (int sx = 0; sx < image.width; ++sx) {
      if (!hits[size_t(sx)]) continue;
      const RayHit& hit = *hits[size_t(sx)];
      const size_t i = image.Index(sx, sy);
      // Lit from both sides: an open CAD surface shows its back faces too.
      const Eigen::Vector3f n = hit.normal.dot(camera.toward) < 0 ? -hit.normal : hit.normal;
      image.depth[i] = front - hit.t;
      image.primitive[i] = hit.primitive;
      image.normal[i] = n;
      if (cloud_rays) {
        const float t = d1 > d0 ? std::clamp((image.depth[i] - d0) / (d1 - d0), 0.0f, 1.0f) : 1;
        image.shade[i] = 0.42f + 0.4f * t;
      } else {
        image.shade[i] = std::min(
            0.34f + 0.42f * std::max(0.0f, n.dot(key)) + 0.16f * n.dot(camera.toward), 0.95f);
      }
    }
  }
  return image;
}

struct Panel {
  SurfacePtr shaded;  // the grey part, transparent around it
  SurfacePtr edges;   // its outline, creases and occluding contours, drawn over the scan
  int covered_pixels = 0;
};

SurfacePtr CreateImage(int width, int height, const std::string& name) {
  SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, width, height));
  CheckCairo(cairo_surface_status(surface.get()), name, "to create a view");
  cairo_surface_flush(surface.get());
  return surface;
}

// The depth image as premultiplied ARGB images. The edges go on a layer of
// their own, above the scan points: a surface covered by points otherwise
// loses the lines that make the part recognisable.
Panel ResolvePanel(const DepthImage& image, const CadGeometry& cad, int width, int height,
                   const std::string& name) {
  Panel panel{CreateImage(width, height, name), CreateImage(width, height, name)};
  unsigned char* shaded = cairo_image_surface_get_data(panel.shaded.get());
  unsigned char* edges = cairo_image_surface_get_data(panel.edges.get());
  const int stride = cairo_image_surface_get_stride(panel.shaded.get());
  const float crease = std::cos(std::numbers::pi_v<float> / 6);  // 30 degrees
  const float depth_jump = 0.02f * cad.diagonal;
  constexpr int kReach = 2;  // samples: edges about one pixel wide
  const auto is_edge = [&](int x, int y) {
    // A cloud's spheres overlap at every depth: their steps are noise, not edges.
    if (!cad.mesh_rays) return false;
    const size_t i = image.Index(x, y);
    const int offsets[4][2] = {{kReach, 0}, {-kReach, 0}, {0, kReach}, {0, -kReach}};
    for (const auto& o : offsets) {
      const int nx = x + o[0], ny = y + o[1];
      if (nx < 0 || ny < 0 || nx >= image.width || ny >= image.height) return true;
      const size_t j = image.Index(nx, ny);
      if (image.depth[j] == kEmpty) return true;
      if (std::abs(image.depth[j] - image.depth[i]) > depth_jump) return true;
      if (image.primitive[i] != image.primitive[j] &&
          std::abs(image.normal[i].dot(image.normal[j])) < crease)
        return true;
    }
    return false;
  };
  constexpr float kSamples = kSupersample * kSupersample;
  constexpr float kEdgeGrey = 0.12f;
  for (int y = 0; y < height; ++y) {
    auto* shaded_row = reinterpret_cast<uint32_t*>(shaded + size_t(y) * stride);
    auto* edge_row = reinterpret_cast<uint32_t*>(edges + size_t(y) * stride);
    for (int x = 0; x < width; ++x) {
      float grey = 0, covered = 0, edge = 0;
      for (int sy = y * kSupersample; sy < (y + 1) * kSupersample; ++sy)
        for (int sx = x * kSupersample; sx < (x + 1) * kSupersample; ++sx) {
          const size_t i = image.Index(sx, sy);
          if (image.depth[i] == kEmpty) continue;
          covered += 1;
          grey += image.shade[i];
          edge += is_edge(sx, sy);
        }
      const auto pixel = [](float alpha, float premultiplied) {
        const auto a = static_cast<uint32_t>(std::lround(255.0f * alpha));
        const auto v = static_cast<uint32_t>(std::lround(255.0f * premultiplied));
        return (a << 24) | (v << 16) | (v << 8) | v;
      };
      shaded_row[x] = pixel(covered / kSamples, grey / kSamples);
      edge_row[x] = pixel(edge / kSamples, kEdgeGrey * edge / kSamples);
      if (covered * 2 > kSamples) ++panel.covered_pixels;
    }
  }
  cairo_surface_mark_dirty(panel.shaded.get());
  cairo_surface_mark_dirty(panel.edges.get());
  return panel;
}

// ---------------------------------------------------------------------------
// Drawing helpers.

void SetGrey(cairo_t* cr, double level) {
  cairo_set_source_rgb(cr, level, level, level);
}
void SetColour(cairo_t* cr, Rgb c) {
  cairo_set_source_rgb(cr, c.r / 255.0, c.g / 255.0, c.b / 255.0);
}

enum class Align { kLeft, kCentre, kRight };

void Font(cairo_t* cr, double size, bool bold = false) {
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
}

double TextWidth(cairo_t* cr, const std::string& text) {
  cairo_text_extents_t extents;
  cairo_text_extents(cr, text.c_str(), &extents);
  return extents.x_advance;
}

// With the font already set; y is the baseline.
void Text(cairo_t* cr, double x, double y, const std::string& text, Align align = Align::kLeft) {
  const double width = TextWidth(cr, text);
  const double dx = align == Align::kLeft ? 0 : align == Align::kCentre ? -0.5 * width : -width;
  cairo_move_to(cr, x + dx, y);
  cairo_show_text(cr, text.c_str());
}

// The font size at which `text` fits `width`, at most `size`: a long title shrinks, never clips.
void FitFont(cairo_t* cr, const std::string& text, double size, double width, bool bold) {
  Font(cr, size, bold);
  const double natural = TextWidth(cr, text);
  if (natural > width) Font(cr, std::max(8.0, size * width / natural), bold);
}

void Disc(cairo_t* cr, double x, double y, double radius) {
  cairo_new_sub_path(cr);
  cairo_arc(cr, x, y, radius, 0, 2 * std::numbers::pi);
}

struct Box {
  double x, y, w, h;
};

void PanelFrame(cairo_t* cr, const Box& box) {
  cairo_rectangle(cr, box.x + 0.5, box.y + 0.5, box.w - 1, box.h - 1);
  SetGrey(cr, 0.82);
  cairo_set_line_width(cr, 1);
  cairo_stroke(cr);
}

// The world axes in the view's corner, so a reader can tell the views apart.
void AxisTriad(cairo_t* cr, const Camera& camera, double x, double y) {
  const char* labels[3] = {"x", "y", "z"};
  cairo_set_line_width(cr, 1.5);
  Font(cr, 12);
  for (int a = 0; a < 3; ++a) {
    const Eigen::Vector3f axis = Eigen::Vector3f::Unit(a);
    const double dx = 24 * camera.right.dot(axis), dy = -24 * camera.up.dot(axis);
    SetGrey(cr, 0.3);
    if (std::hypot(dx, dy) < 4) {  // pointing at the viewer
      Disc(cr, x, y, 2.5);
      cairo_fill(cr);
      Text(cr, x + 5, y - 5, labels[a]);
      continue;
    }
    cairo_move_to(cr, x, y);
    cairo_line_to(cr, x + dx, y + dy);
    cairo_stroke(cr);
    const double len = std::hypot(dx, dy);
    Text(cr, x + dx * (len + 8) / len - 3, y + dy * (len + 8) / len + 4, labels[a]);
  }
}

void DrawView(cairo_t* cr, const Box& box, const Camera& camera, const CadGeometry& cad,
              const std::vector<DrawnPoint>& points, const InspectionPicture& picture,
              const std::string& name) {
  const int width = static_cast<int>(box.w), height = static_cast<int>(box.h);
  const Projection projection = Fit(camera, cad, points, box.w, box.h);
  const DepthImage image = CastCad(cad, projection, width, height);
  const Panel panel = ResolvePanel(image, cad, width, height, name);
  const int covered = panel.covered_pixels;

  cairo_save(cr);
  cairo_rectangle(cr, box.x, box.y, box.w, box.h);
  cairo_clip(cr);
  cairo_set_source_surface(cr, panel.shaded.get(), box.x, box.y);
  cairo_paint(cr);

  // A point is hidden when the part lies in front of it by more than the
  // deviations shown: points just under the surface (blue) must stay visible.
  const float slack =
      std::max(2.0f * static_cast<float>(std::max(picture.colour_limit, picture.tolerance)),
               0.01f * cad.diagonal);
  struct Projected {
    float x, y, depth;
    float light;  // the part's shading where the point lies, 1 off the part
    const DrawnPoint* point;
  };
  std::vector<Projected> visible;
  for (const DrawnPoint& p : points) {
    const Eigen::Vector3f s = projection(p.position);
    if (!(s.x() >= 0 && s.y() >= 0 && s.x() < box.w && s.y() < box.h)) continue;
    const int sx = std::min(image.width - 1, static_cast<int>(s.x() * kSupersample));
    const int sy = std::min(image.height - 1, static_cast<int>(s.y() * kSupersample));
    const size_t i = image.Index(sx, sy);
    if (image.depth[i] > s.z() + slack) continue;
    const bool on_part = image.depth[i] != kEmpty && image.depth[i] > s.z() - slack;
    visible.push_back({s.x(), s.y(), s.z(), on_part ? image.shade[i] : 1.0f, &p});
  }
  // By kind, points out of tolerance last (on top); far first within a kind.
  std::sort(visible.begin(), visible.end(), [](const Projected& a, const Projected& b) {
    if (a.point->kind != b.point->kind) return a.point->kind < b.point->kind;
    return a.depth < b.depth;
  });
  // Discs sized to the scan's density in this view, so that they about cover
  // the surface they were measured on: a sparse scan still reads as a surface,
  // a dense one does not smear.
  const double area = std::max(covered, width * height / 20);
  const double per_point = visible.empty() ? area : area / static_cast<double>(visible.size());
  const double radius = std::clamp(1.1 * std::sqrt(per_point), 1.3, 4.5);
  const double outlier_radius = std::max(2.8, 1.6 * radius);
  const auto colour = [&](const DrawnPoint& point) {
    return DeviationColour(
        point.kind == PointKind::kNone ? std::numeric_limits<double>::quiet_NaN() : point.deviation,
        picture.colour_limit);
  };
  const auto first_outlier = std::find_if(visible.begin(), visible.end(), [](const Projected& p) {
    return p.point->kind == PointKind::kOutOfTolerance;
  });
  for (auto p = visible.begin(); p != first_outlier; ++p) {
    // A touch of the part's shading keeps its faces apart under the points;
    // little enough that a colour still reads against the bar.
    const double light = 0.8 + 0.2 * std::clamp((p->light - 0.34) / 0.5, 0.0, 1.0);
    const Rgb c = colour(*p->point);
    cairo_set_source_rgb(cr, light * c.r / 255.0, light * c.g / 255.0, light * c.b / 255.0);
    Disc(cr, box.x + p->x, box.y + p->y,
         p->point->kind == PointKind::kNone ? 0.8 * radius : radius);
    cairo_fill(cr);
  }
  // Points out of tolerance: all dark rims first, then all fills, so that a
  // cluster reads as one outlined patch of colour, a lone point as a ringed dot.
  for (int pass = 0; pass < 2; ++pass)
    for (auto p = first_outlier; p != visible.end(); ++p) {
      if (pass == 0)
        SetGrey(cr, 0.1);
      else
        SetColour(cr, colour(*p->point));
      Disc(cr, box.x + p->x, box.y + p->y, outlier_radius + (pass == 0 ? 1.2 : 0));
      cairo_fill(cr);
    }
  cairo_set_source_surface(cr, panel.edges.get(), box.x, box.y);
  cairo_paint_with_alpha(cr, 0.8);
  cairo_restore(cr);

  PanelFrame(cr, box);
  Font(cr, 14, true);
  SetGrey(cr, 0.25);
  Text(cr, box.x + 10, box.y + 22, camera.name);
  AxisTriad(cr, camera, box.x + 34, box.y + box.h - 30);
}

// ---------------------------------------------------------------------------
// Colour bar, histogram, summary.

// The colour scale's range: the map's limit, or the tolerance if that is wider,
// so that the tolerance always has its place on the bar.
double ScaleRange(const InspectionPicture& picture) {
  return std::max(picture.colour_limit, picture.tolerance);
}

bool Unsigned(const InspectionPicture& picture) {
  return picture.report.reference == SurfaceKind::kPoints;
}

void DrawColourBar(cairo_t* cr, const Box& box, const InspectionPicture& picture,
                   const Lengths& lengths) {
  const double range = ScaleRange(picture);
  const double low = Unsigned(picture) ? 0.0 : -range;
  Font(cr, 15, true);
  SetGrey(cr, 0.15);
  Text(cr, box.x, box.y + 16, "Deviation (" + picture.unit + ")");
  Font(cr, 12);
  SetGrey(cr, 0.4);
  Text(cr, box.x, box.y + 34,
       Unsigned(picture) ? "distance to the CAD points" : "+ outside the part");

  const double bx = box.x + 6, bw = 30, top = box.y + 52, bottom = box.y + box.h - 40;
  const auto y_of = [&](double v) { return bottom - (v - low) / (range - low) * (bottom - top); };
  for (double y = top; y < bottom; y += 1) {
    const double v = range - (y + 0.5 - top) / (bottom - top) * (range - low);
    SetColour(cr, DeviationColour(v, picture.colour_limit));
    cairo_rectangle(cr, bx, y, bw, 1.05);
    cairo_fill(cr);
  }
  cairo_rectangle(cr, bx + 0.5, top + 0.5, bw - 1, bottom - top - 1);
  SetGrey(cr, 0.3);
  cairo_set_line_width(cr, 1);
  cairo_stroke(cr);
  if (!Unsigned(picture)) {
    Font(cr, 12);
    SetGrey(cr, 0.4);
    Text(cr, box.x, bottom + 20, "\u2212 inside the part");
  }

  // The tolerance, the colour limit (the top of the bar, or inside it when the
  // tolerance is wider) and zero, both signs where deviations have one.
  struct Tick {
    double value;
    const char* name;
    bool tolerance;
  };
  std::vector<Tick> ticks = {{picture.tolerance, "tolerance", true}};
  if (picture.colour_limit != picture.tolerance)
    ticks.push_back({picture.colour_limit, "limit", false});
  if (!Unsigned(picture)) {
    const size_t n = ticks.size();
    for (size_t k = 0; k < n; ++k)
      ticks.push_back({-ticks[k].value, ticks[k].name, ticks[k].tolerance});
  }
  ticks.push_back({0.0, "", false});
  // A tolerance narrow against the limit: one label for both signs, at zero.
  const bool tolerances_meet =
      !Unsigned(picture) && y_of(-picture.tolerance) - y_of(picture.tolerance) < 30;
  for (const Tick& tick : ticks) {
    const double y = std::round(y_of(tick.value)) + 0.5;
    SetGrey(cr, 0.1);
    if (tick.tolerance) {
      // The tolerance crosses the bar: the band between is in tolerance.
      const double dashes[] = {4, 3};
      cairo_set_dash(cr, dashes, 2, 0);
      cairo_set_line_width(cr, 1.5);
      cairo_move_to(cr, bx - 4, y);
      cairo_line_to(cr, bx + bw + 8, y);
      cairo_stroke(cr);
      cairo_set_dash(cr, nullptr, 0, 0);
    } else {
      cairo_set_line_width(cr, 1);
      cairo_move_to(cr, bx + bw, y);
      cairo_line_to(cr, bx + bw + 6, y);
      cairo_stroke(cr);
    }
    // A label that would run into the tolerance's is left to its tick alone.
    const bool crowded =
        !tick.tolerance && std::any_of(ticks.begin(), ticks.end(), [&](const Tick& t) {
          return t.tolerance && std::abs(y_of(t.value) - y_of(tick.value)) < 15;
        });
    if (crowded || (tick.tolerance && tolerances_meet)) continue;
    Font(cr, 13, tick.tolerance);
    Text(cr, bx + bw + 12, y + 4.5, lengths.Signed(tick.value) + "  " + tick.name);
  }
  if (tolerances_meet) {
    Font(cr, 13, true);
    Text(cr, bx + bw + 12, std::round(y_of(0.0)) + 5, lengths.HalfWidth(picture.tolerance));
  }
}

void DrawLegend(cairo_t* cr, const Box& box, const InspectionPicture& picture,
                const Lengths& lengths) {
  Font(cr, 13);
  const double x = box.x + 8;
  double y = box.y + 10;
  SetColour(cr, DeviationColour(1e30, picture.colour_limit));
  Disc(cr, x, y, 4.5);
  cairo_fill_preserve(cr);
  SetGrey(cr, 0.1);
  cairo_set_line_width(cr, 0.9);
  cairo_stroke(cr);
  SetGrey(cr, 0.2);
  Text(cr, x + 14, y + 4.5, "|deviation| > " + lengths.WithUnit(picture.tolerance));
  y += 22;
  SetColour(cr, DeviationColour(std::numeric_limits<double>::quiet_NaN(), picture.colour_limit));
  Disc(cr, x, y, 2.5);
  cairo_fill(cr);
  SetGrey(cr, 0.2);
  Text(cr, x + 14, y + 4.5, "no deviation");
  if (picture.report.max_deviation > 0) {
    // Farther than max_deviation: clutter or fixture, left out of the statistics.
    y += 18;
    Text(cr, x + 14, y + 4.5,
         "or beyond " + lengths.WithUnit(picture.report.max_deviation) + ": not the part");
  }
}

// Axis values at 1, 2 or 5 times a power of ten.
double NiceStep(double span, int target) {
  const double raw = span / std::max(target, 1);
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * power >= raw) return m * power;
  return 10 * power;
}

void DrawHistogram(cairo_t* cr, const Box& box, const InspectionPicture& picture,
                   const Lengths& lengths) {
  const double range = ScaleRange(picture);
  const double low = Unsigned(picture) ? 0.0 : -range;
  const int bins = Unsigned(picture) ? 40 : 61;  // odd: zero is a bin's centre
  std::vector<uint64_t> counts(bins, 0);
  uint64_t population = 0, below = 0, above = 0;
  for (float d : picture.deviations) {
    if (!std::isfinite(d) || Unrelated(picture, d)) continue;
    ++population;
    if (d < low)
      ++below;
    else if (d > range)
      ++above;
    else
      counts[std::min(bins - 1, static_cast<int>((d - low) / (range - low) * bins))]++;
  }

  Font(cr, 15, true);
  SetGrey(cr, 0.15);
  Text(cr, box.x, box.y + 16, "Histogram of the deviations");
  Font(cr, 12);
  SetGrey(cr, 0.4);
  std::string note = Count(population) + " points";
  if (below + above > 0)
    note += "; beyond the scale: " + Count(below) + " below, " + Count(above) + " above";
  Text(cr, box.x + box.w, box.y + 16, note, Align::kRight);

  const Box plot{box.x + 64, box.y + 32, box.w - 80, box.h - 32 - 48};
  const auto x_of = [&](double v) { return plot.x + (v - low) / (range - low) * plot.w; };
  // The in-tolerance band behind the bars.
  cairo_set_source_rgb(cr, 0.90, 0.96, 0.90);
  const double t0 = x_of(Unsigned(picture) ? 0.0 : -picture.tolerance),
               t1 = x_of(picture.tolerance);
  cairo_rectangle(cr, t0, plot.y, t1 - t0, plot.h);
  cairo_fill(cr);

  double peak = 0;
  for (uint64_t c : counts) peak = std::max(peak, population ? double(c) / population : 0.0);
  const double step = NiceStep(std::max(peak * 100, 1e-3), 4);
  const double top = std::max(step, std::ceil(peak * 100 / step - 1e-9) * step);  // percent
  const auto y_of = [&](double percent) { return plot.y + plot.h - percent / top * plot.h; };

  Font(cr, 12);
  for (double p = 0; p <= top + 1e-9; p += step) {
    const double y = std::round(y_of(p)) + 0.5;
    SetGrey(cr, 0.88);
    cairo_set_line_width(cr, 1);
    cairo_move_to(cr, plot.x, y);
    cairo_line_to(cr, plot.x + plot.w, y);
    cairo_stroke(cr);
    SetGrey(cr, 0.3);
    Text(cr, plot.x - 6, y + 4, Fixed(p, step < 1 ? (step < 0.1 ? 2 : 1) : 0) + " %",
         Align::kRight);
  }

  const double bin_width = plot.w / bins;
  for (int b = 0; b < bins; ++b) {
    if (counts[b] == 0) continue;
    const double share = double(counts[b]) / population * 100;
    const double x = plot.x + b * bin_width, y = y_of(share);
    SetColour(cr, DeviationColour(low + (b + 0.5) * (range - low) / bins, picture.colour_limit));
    cairo_rectangle(cr, x + 0.5, y, bin_width - 1, plot.y + plot.h - y);
    cairo_fill_preserve(cr);
    SetGrey(cr, 0.35);  // an outline: the bars near zero are white
    cairo_set_line_width(cr, 0.8);
    cairo_stroke(cr);
  }

  // Axis and ticks.
  SetGrey(cr, 0.2);
  cairo_set_line_width(cr, 1);
  cairo_move_to(cr, plot.x, plot.y + plot.h + 0.5);
  cairo_line_to(cr, plot.x + plot.w, plot.y + plot.h + 0.5);
  cairo_stroke(cr);
  std::vector<double> ticks = {low, 0.0, picture.tolerance, range};
  if (!Unsigned(picture)) ticks.push_back(-picture.tolerance);
  std::sort(ticks.begin(), ticks.end());
  ticks.erase(std::unique(ticks.begin(), ticks.end()), ticks.end());
  const bool tolerances_meet =
      !Unsigned(picture) && x_of(picture.tolerance) - x_of(-picture.tolerance) < 60;
  for (double v : ticks) {
    const double x = std::round(x_of(v)) + 0.5;
    const bool tolerance = std::abs(v) == picture.tolerance;
    SetGrey(cr, 0.2);
    cairo_move_to(cr, x, plot.y + plot.h);
    cairo_line_to(cr, x, plot.y + plot.h + 5);
    cairo_stroke(cr);
    if (tolerance) {
      const double dashes[] = {4, 3};
      cairo_set_dash(cr, dashes, 2, 0);
      cairo_set_line_width(cr, 1.5);
      SetGrey(cr, 0.1);
      cairo_move_to(cr, x, plot.y);
      cairo_line_to(cr, x, plot.y + plot.h);
      cairo_stroke(cr);
      cairo_set_dash(cr, nullptr, 0, 0);
      cairo_set_line_width(cr, 1);
    }
    // Labels are about 50 px wide: one close to a tolerance's gives way to it.
    const bool crowded =
        !tolerance && (std::abs(x - x_of(picture.tolerance)) < 56 ||
                       (!Unsigned(picture) && std::abs(x - x_of(-picture.tolerance)) < 56));
    if (crowded || (tolerance && tolerances_meet)) continue;
    Font(cr, 12, tolerance);
    SetGrey(cr, 0.2);
    Text(cr, x, plot.y + plot.h + 19, lengths.Signed(v), Align::kCentre);
  }
  if (tolerances_meet) {
    Font(cr, 12, true);
    SetGrey(cr, 0.2);
    Text(cr, x_of(0.0), plot.y + plot.h + 19, lengths.HalfWidth(picture.tolerance), Align::kCentre);
  }
  Font(cr, 13);
  SetGrey(cr, 0.3);
  Text(
      cr, plot.x + 0.5 * plot.w, plot.y + plot.h + 40,
      "deviation (" + picture.unit + "), dashed: tolerance " + lengths.HalfWidth(picture.tolerance),
      Align::kCentre);
  cairo_save(cr);
  cairo_translate(cr, box.x + 12, plot.y + 0.5 * plot.h);
  cairo_rotate(cr, -std::numbers::pi / 2);
  Text(cr, 0, 0, "share of points", Align::kCentre);
  cairo_restore(cr);
}

struct SummaryRow {
  std::string label, value;
};

std::vector<SummaryRow> SummaryRows(const InspectionPicture& picture, const Lengths& l) {
  const InspectionReport& r = picture.report;
  const DeviationStatistics& s = r.deviation;
  std::vector<SummaryRow> rows;
  rows.push_back({"reference", Unsigned(picture) ? "CAD points (unsigned distance)"
                                                 : "CAD mesh (signed distance)"});
  std::string inspected = Count(r.inspected) + " points";
  if (r.unrelated > 0)
    inspected += " (+ " + Count(r.unrelated) + " beyond " + l.WithUnit(r.max_deviation) + ")";
  rows.push_back({"inspected", inspected});
  rows.push_back({"mean \u00b1 std", l.Signed(s.mean) + " \u00b1 " + l.WithUnit(s.std)});
  rows.push_back({"min / max", l.Signed(s.min) + " / " + l.SignedWithUnit(s.max)});
  rows.push_back({"p50 / p95 / p99",
                  l.Signed(s.p50) + " / " + l.Signed(s.p95) + " / " + l.SignedWithUnit(s.p99)});
  const double out_share = r.inspected ? double(r.out_of_tolerance) / r.inspected : 0.0;
  rows.push_back({"out of tolerance", Count(r.out_of_tolerance) + " (" + Percent(out_share) +
                                          ") beyond " + l.HalfWidth(r.tolerance)});
  rows.push_back({"coverage", Percent(r.coverage) + " of the CAD surface (within " +
                                  l.WithUnit(r.coverage_radius) + ")"});
  return rows;
}

void DrawSummary(cairo_t* cr, const Box& box, const InspectionPicture& picture,
                 const Lengths& lengths) {
  Font(cr, 15, true);
  SetGrey(cr, 0.15);
  Text(cr, box.x, box.y + 16, "Summary");
  double y = box.y + 44;
  const double value_x = box.x + 150;
  for (const SummaryRow& row : SummaryRows(picture, lengths)) {
    Font(cr, 14);
    SetGrey(cr, 0.4);
    Text(cr, box.x, y, row.label);
    FitFont(cr, row.value, 14, box.x + box.w - value_x, false);
    SetGrey(cr, 0.1);
    Text(cr, value_x, y, row.value);
    y += 23;
  }
  // The bands as bars: a share reads faster as a length than as a number.
  if (!picture.report.bands.empty()) {
    Font(cr, 14);
    SetGrey(cr, 0.4);
    Text(cr, box.x, y, "within band");
  }
  const double bar_x = value_x + 100, bar_w = box.x + box.w - bar_x - 70;
  for (const BandShare& band : picture.report.bands) {
    Font(cr, 14);
    SetGrey(cr, 0.1);
    Text(cr, value_x, y, lengths.HalfWidth(band.limit));
    cairo_rectangle(cr, bar_x, y - 11, bar_w, 12);
    SetGrey(cr, 0.9);
    cairo_fill(cr);
    cairo_rectangle(cr, bar_x, y - 11, bar_w * std::clamp(band.share, 0.0, 1.0), 12);
    cairo_set_source_rgb(cr, 0.55, 0.75, 0.55);  // not a deviation colour: a share is unsigned
    cairo_fill_preserve(cr);
    SetGrey(cr, 0.35);
    cairo_set_line_width(cr, 0.8);
    cairo_stroke(cr);
    SetGrey(cr, 0.1);
    Text(cr, box.x + box.w, y, Percent(band.share), Align::kRight);
    y += 21;
  }
}

cairo_status_t AppendBytes(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

std::string Render(const InspectionPicture& picture, const std::string& name) {
  Validate(picture, name);
  const std::vector<DrawnPoint> points = SelectPoints(picture);
  const CadGeometry cad = PrepareCad(picture, points);
  const Lengths lengths = MakeLengths(picture, kMinusSign);

  SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_RGB24, kPictureWidth, kPictureHeight));
  CheckCairo(cairo_surface_status(surface.get()), name, "to create the picture");
  ContextPtr context(cairo_create(surface.get()));
  cairo_t* cr = context.get();
  CheckCairo(cairo_status(cr), name, "to start drawing");

  SetGrey(cr, 1.0);
  cairo_paint(cr);

  // Title and what the picture shows.
  const double page = kPictureWidth - 40;
  SetGrey(cr, 0.1);
  FitFont(cr, picture.title.empty() ? "Inspection" : picture.title, 24, page, true);
  Text(cr, 20, 36, picture.title.empty() ? "Inspection" : picture.title);
  std::string subtitle;
  if (cad.mesh)
    subtitle = "CAD mesh, " + Count(static_cast<uint64_t>(cad.mesh->faces.cols())) + " triangles";
  else
    subtitle =
        "CAD cloud, " + Count(picture.cad_points ? picture.cad_points->cols() : 0) + " points";
  subtitle += "  \u00b7  scan " + Count(static_cast<uint64_t>(picture.scan.cols())) + " points, " +
              Count(points.size()) + " drawn  \u00b7  colours saturate at " +
              lengths.HalfWidth(picture.colour_limit);
  SetGrey(cr, 0.4);
  FitFont(cr, subtitle, 14, page, false);
  Text(cr, 20, 60, subtitle);

  const Camera cameras[3] = {Camera("isometric, front left", {-1, -1, 1}, Eigen::Vector3f::UnitZ()),
                             Camera("isometric, back right", {1, 1, 1}, Eigen::Vector3f::UnitZ()),
                             Camera("top", Eigen::Vector3f::UnitZ(), Eigen::Vector3f::UnitY())};
  constexpr double kViewTop = 76, kViewHeight = 540, kViewWidth = 424, kGap = 10;
  for (int v = 0; v < 3; ++v)
    DrawView(cr, {20 + v * (kViewWidth + kGap), kViewTop, kViewWidth, kViewHeight}, cameras[v], cad,
             points, picture, name);

  const double column = 20 + 3 * (kViewWidth + kGap) + 14;
  DrawColourBar(cr, {column, kViewTop, kPictureWidth - 20 - column, kViewHeight - 70}, picture,
                lengths);
  DrawLegend(cr, {column, kViewTop + kViewHeight - 62, kPictureWidth - 20 - column, 50}, picture,
             lengths);
  constexpr double kBottomTop = kViewTop + kViewHeight + 24;
  const double bottom_height = kPictureHeight - 20 - kBottomTop;
  DrawHistogram(cr, {20, kBottomTop, 880, bottom_height}, picture, lengths);
  DrawSummary(cr, {940, kBottomTop, kPictureWidth - 20 - 940, bottom_height}, picture, lengths);

  CheckCairo(cairo_status(cr), name, "while drawing");
  cairo_surface_flush(surface.get());
  std::string png;
  CheckCairo(cairo_surface_write_to_png_stream(surface.get(), AppendBytes, &png), name,
             "to encode the PNG");
  return png;
}

// Before drawing: a wrong path should not cost a render to find out.
void CheckFolder(const std::filesystem::path& path) {
  const auto parent = path.parent_path();
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw Error(ErrorCode::kInvalidArgument, path.string() + ": is a folder, not a file");
  if (!parent.empty() && !std::filesystem::is_directory(parent, ec))
    throw Error(ErrorCode::kNotFound,
                path.string() + ": folder " + parent.string() + " does not exist");
}

void WriteBytes(const std::filesystem::path& path, std::string_view bytes) {
  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (!file)
    throw Error(ErrorCode::kInternal,
                path.string() + ": cannot open for writing: " + std::strerror(errno));
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), file) == bytes.size();
  const int saved = errno;
  if (std::fclose(file) != 0 || !written)
    throw Error(ErrorCode::kInternal,
                path.string() + ": write failed: " + std::strerror(written ? errno : saved));
}

std::string Base64(std::string_view bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string text;
  text.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t n = uint32_t(static_cast<unsigned char>(bytes[i])) << 16;
    if (i + 1 < bytes.size()) n |= uint32_t(static_cast<unsigned char>(bytes[i + 1])) << 8;
    if (i + 2 < bytes.size()) n |= static_cast<unsigned char>(bytes[i + 2]);
    text += kAlphabet[(n >> 18) & 63];
    text += kAlphabet[(n >> 12) & 63];
    text += i + 1 < bytes.size() ? kAlphabet[(n >> 6) & 63] : '=';
    text += i + 2 < bytes.size() ? kAlphabet[n & 63] : '=';
  }
  return text;
}

std::string Escape(std::string_view text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string Html(const InspectionPicture& picture, const std::string& png) {
  // ASCII minus in the tables: the figures copy into a spreadsheet as numbers.
  const Lengths l = MakeLengths(picture, "-");
  const InspectionReport& r = picture.report;
  const DeviationStatistics& s = r.deviation;
  const std::string title = picture.title.empty() ? "Inspection" : picture.title;
  std::string html;
  const auto row = [&](const std::string& label, const std::string& value) {
    html += "<tr><th>" + Escape(label) + "</th><td>" + Escape(value) + "</td></tr>\n";
  };
  html += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" +
          Escape(title) + "</title>\n";
  html +=
      "<style>\nbody{font-family:'DejaVu Sans',Arial,sans-serif;margin:24px;color:#222}\n"
      "img{max-width:100%;height:auto;border:1px solid #ddd}\n"
      "table{border-collapse:collapse;margin:8px 0 24px}\n"
      "th,td{padding:4px 14px;border-bottom:1px solid #e4e4e4;text-align:left}\n"
      "td{font-variant-numeric:tabular-nums}\nth{font-weight:normal;color:#555}\n</style>\n";
  html += "</head>\n<body>\n<h1>" + Escape(title) + "</h1>\n";
  html += "<img alt=\"deviation map of " + Escape(title) + "\" width=\"" +
          std::to_string(kPictureWidth) + "\" height=\"" + std::to_string(kPictureHeight) +
          "\" src=\"data:image/png;base64," + Base64(png) + "\">\n";
  html += "<h2>Deviation (" + Escape(picture.unit) + ")</h2>\n<table>\n";
  row("reference",
      Unsigned(picture) ? "CAD points (unsigned distance)" : "CAD mesh (signed distance)");
  row("inspected points", Count(r.inspected));
  row("unrelated points (beyond " + l.WithUnit(r.max_deviation) + ")", Count(r.unrelated));
  row("mean", l.Signed(s.mean));
  row("standard deviation", l(s.std));
  row("min", l.Signed(s.min));
  row("max", l.Signed(s.max));
  row("p50", l.Signed(s.p50));
  row("p90", l.Signed(s.p90));
  row("p95", l.Signed(s.p95));
  row("p99", l.Signed(s.p99));
  row("tolerance", l.HalfWidth(r.tolerance));
  const double out_share = r.inspected ? double(r.out_of_tolerance) / r.inspected : 0.0;
  row("out of tolerance", Count(r.out_of_tolerance) + " (" + Percent(out_share) + ")");
  row("coverage of the CAD surface", Percent(r.coverage));
  row("coverage radius", l(r.coverage_radius));
  html += "</table>\n";
  if (!r.bands.empty()) {
    html +=
        "<h2>Tolerance bands</h2>\n<table>\n<tr><th>|deviation| &le;</th><th>points</th>"
        "<th>share</th></tr>\n";
    for (const BandShare& band : r.bands)
      html += "<tr><td>" + Escape(l.WithUnit(band.limit)) + "</td><td>" + Count(band.points) +
              "</td><td>" + Escape(Percent(band.share)) + "</td></tr>\n";
    html += "</table>\n";
  }
  html += "</body>\n</html>\n";
  return html;
}

}  // namespace

std::string RenderInspectionPng(const InspectionPicture& picture) {
  return Render(picture, "inspection picture");
}

void WriteInspectionPng(const std::filesystem::path& path, const InspectionPicture& picture) {
  CheckFolder(path);
  WriteBytes(path, Render(picture, path.string()));
}

void WriteInspectionHtml(const std::filesystem::path& path, const InspectionPicture& picture) {
  CheckFolder(path);
  WriteBytes(path, Html(picture, Render(picture, path.string())));
}

}  // namespace r3pm::report
