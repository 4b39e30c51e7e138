#include "eval/report_view3d.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "core/error.h"
#include "core/fs.h"
#include "core/hair.h"
#include "core/hair_io.h"
#include "core/log.h"
#include "core/ply.h"
#include "eval/html.h"
#include "eval/point_errors.h"

namespace fs = std::filesystem;

namespace hairlab {

void View3dOptions::Check() const {
  HAIRLAB_CHECK(max_true_points >= 0, "max_true_points must be >= 0, got ", max_true_points);
  HAIRLAB_CHECK(std::isfinite(true_step_mm) && true_step_mm > 0 && true_step_mm <= 100,
                "true_step_mm must be in (0, 100], got ", true_step_mm);
  HAIRLAB_CHECK(max_child_points >= 0, "max_child_points must be >= 0, got ", max_child_points);
  HAIRLAB_CHECK(max_cloud_points >= 0, "max_cloud_points must be >= 0, got ", max_cloud_points);
  HAIRLAB_CHECK(std::isfinite(max_error_mm) && max_error_mm > 0, "max_error_mm must be > 0, got ",
                max_error_mm);
}

namespace {

template <class T>
std::string Bytes(const std::vector<T>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

// A layer's positions, 16 bits per axis over its bounding box.
void PutPositions(const std::vector<Eigen::Vector3f>& points, Json* layer) {
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(0), hi = Eigen::Vector3f::Constant(0);
  if (!points.empty()) {
    lo = hi = points[0];
    for (const auto& p : points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  }
  Eigen::Vector3f step = (hi - lo) / 65535.0f;
  for (int c = 0; c < 3; ++c)
    if (!(step[c] > 0)) step[c] = 1e-9f;
  std::vector<uint16_t> q(points.size() * 3);
  for (size_t i = 0; i < points.size(); ++i)
    for (int c = 0; c < 3; ++c)
      q[3 * i + c] = static_cast<uint16_t>(
          std::clamp(std::lround((points[i][c] - lo[c]) / step[c]), 0L, 65535L));
  (*layer)["min"] = {lo.x(), lo.y(), lo.z()};
  (*layer)["step"] = {step.x(), step.y(), step.z()};
  (*layer)["max"] = {hi.x(), hi.y(), hi.z()};
  (*layer)["count"] = points.size();
  (*layer)["pos"] = Base64(Bytes(q));
}

void PutStrands(const HairModel& h, Json* layer) {
  std::vector<uint32_t> counts;
  for (int64_t s = 0; s < h.NumStrands(); ++s)
    if (h.StrandSize(s) > 0) counts.push_back(static_cast<uint32_t>(h.StrandSize(s)));
  (*layer)["kind"] = "lines";
  (*layer)["strands"] = counts.size();
  (*layer)["counts"] = Base64(Bytes(counts));
  PutPositions(h.points, layer);
}

// Every k-th strand, resampled every `step_m` (0: their points as stored),
// with k chosen so that at most about `max_points` remain.
HairModel SubsampleStrands(const HairModel& hair, double step_m, int64_t max_points,
                           int64_t* stride) {
  const double points = step_m > 0 ? hair.TotalLength() / step_m + hair.NumStrands()
                                   : static_cast<double>(hair.NumPoints());
  *stride = std::max<int64_t>(
      1, static_cast<int64_t>(std::ceil(points / std::max<int64_t>(1, max_points))));
  HairModel picked;
  for (int64_t s = 0; s < hair.NumStrands(); s += *stride) picked.AddStrand(hair.Strand(s));
  return step_m > 0 ? ResampleByArcLength(picked, step_m) : picked;
}

// "all of N" or "1 strand in k of N", and how many are shown.
std::string StrandsShown(int64_t stride, int64_t total, int64_t shown) {
  return StrCat(stride == 1 ? std::string("all of ") : StrCat("1 strand in ", stride, " of "),
                total, " (", shown, " shown)");
}

// x y z of a PLY point cloud (any format), every `stride`-th point.
std::vector<Eigen::Vector3f> ReadCloud(const fs::path& path, int64_t max_points, int64_t* total,
                                       int64_t* stride) {
  const std::string where = path.string();
  const std::string bytes = ReadFileBytes(path);
  const PlyHeader header = ParsePlyHeader(bytes, where);
  const PlyElement* vertex = nullptr;
  for (const PlyElement& e : header.elements) {
    HAIRLAB_CHECK(e.name == "vertex" || e.count == 0, where,
                  ": expected a point cloud (element vertex only), found element ", e.name);
    if (e.name == "vertex") vertex = &e;
  }
  HAIRLAB_CHECK(vertex != nullptr, where, ": no element vertex");
  const int x = vertex->Find("x"), y = vertex->Find("y"), z = vertex->Find("z");
  HAIRLAB_CHECK(x >= 0 && y >= 0 && z >= 0, where, ": element vertex needs x, y and z");
  HAIRLAB_CHECK(static_cast<uint64_t>(vertex->count) <= bytes.size(), where,
                ": truncated file: ", vertex->count, " points announced");
  *total = vertex->count;
  *stride = std::max<int64_t>(
      1, (vertex->count + std::max<int64_t>(1, max_points) - 1) / std::max<int64_t>(1, max_points));
  std::vector<Eigen::Vector3f> out;
  out.reserve(vertex->count / *stride + 1);
  PlyValueReader reader(bytes, header, where);
  Eigen::Vector3f p;
  for (int64_t i = 0; i < vertex->count; ++i) {
    for (int k = 0; k < static_cast<int>(vertex->props.size()); ++k) {
      const PlyProperty& prop = vertex->props[k];
      HAIRLAB_CHECK(!prop.is_list, where, ": unexpected list property ", prop.name);
      const double v = reader.Next(prop.type, prop.name);
      if (k == x) p.x() = static_cast<float>(v);
      if (k == y) p.y() = static_cast<float>(v);
      if (k == z) p.z() = static_cast<float>(v);
    }
    if (i % *stride == 0 && p.allFinite()) out.push_back(p);
  }
  return out;
}

// A Wavefront .obj's v and f records (polygons fan-triangulated).
void ReadObjMesh(const fs::path& path, std::vector<Eigen::Vector3f>* vertices,
                 std::vector<uint32_t>* triangles) {
  std::ifstream in(path);
  HAIRLAB_CHECK(in.good(), path.string(), ": cannot open the head mesh");
  std::string line;
  int64_t number = 0;
  while (std::getline(in, line)) {
    ++number;
    std::istringstream ls(line);
    std::string tag;
    ls >> tag;
    if (tag == "v") {
      Eigen::Vector3f v;
      ls >> v.x() >> v.y() >> v.z();
      HAIRLAB_CHECK(!ls.fail() && v.allFinite(), path.string(), ":", number,
                    ": a vertex needs three finite numbers");
      vertices->push_back(v);
    } else if (tag == "f") {
      std::vector<int64_t> idx;
      std::string token;
      while (ls >> token) {
        const int64_t i = std::strtoll(token.c_str(), nullptr, 10);
        const int64_t n = static_cast<int64_t>(vertices->size());
        const int64_t k = i > 0 ? i - 1 : n + i;
        HAIRLAB_CHECK(i != 0 && k >= 0 && k < n, path.string(), ":", number, ": face index ", token,
                      " outside the ", n, " vertices so far");
        idx.push_back(k);
      }
      HAIRLAB_CHECK(idx.size() >= 3, path.string(), ":", number, ": a face needs 3 vertices");
      for (size_t k = 1; k + 1 < idx.size(); ++k)
        for (int64_t v : {idx[0], idx[k], idx[k + 1]})
          triangles->push_back(static_cast<uint32_t>(v));
    }
  }
}

std::string Fixed(double v, int digits) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

const char* kViewStyle =
    "<style>#hl-view3d canvas{width:100%;height:640px;display:block;border:1px solid #ccc;"
    "background:#1d2126;cursor:grab}#hl-view3d .controls label{margin-right:1.2em;"
    "white-space:nowrap}#hl-view3d .legend{display:inline-block;width:220px;height:12px;"
    "vertical-align:middle;background:linear-gradient(to right,#1a4dff,#19e0e0,#f5e31a,"
    "#ff1a0d)}#hl-view3d .swatch{display:inline-block;width:10px;height:10px;margin-right:4px;"
    "border:1px solid #888}#hl-view3d .note{font-size:90%;color:#444}</style>\n";

// The view: layers from HL_VIEW (see View3dHtml), three.js r111's API (the
// renamed setAttribute with a fallback to addAttribute; VertexColors).
const char* kViewScript = R"JS(
(function () {
  'use strict';
  const view = window.HL_VIEW;
  const canvas = document.getElementById('hl-canvas');
  const status = document.getElementById('hl-status');
  function bytes(s) {
    const bin = atob(s), out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; ++i) out[i] = bin.charCodeAt(i);
    return out.buffer;
  }
  function setAttr(g, name, a) { if (g.setAttribute) g.setAttribute(name, a); else g.addAttribute(name, a); }
  function positions(layer) {
    const q = new Uint16Array(bytes(layer.pos)), p = new Float32Array(q.length);
    for (let i = 0; i < q.length; ++i) p[i] = layer.min[i % 3] + q[i] * layer.step[i % 3];
    return p;
  }
  // 0 blue, 1/3 cyan, 2/3 yellow, 1 red; no value (NaN, 65535) grey.
  const stops = [[0.10, 0.30, 1.00], [0.10, 0.88, 0.88], [0.96, 0.89, 0.10], [1.00, 0.10, 0.05]];
  function errorColors(layer) {
    const e = new Uint16Array(bytes(layer.err)), c = new Float32Array(e.length * 3);
    for (let i = 0; i < e.length; ++i) {
      if (e[i] === 65535) { c[3 * i] = c[3 * i + 1] = c[3 * i + 2] = 0.6; continue; }
      const t = Math.min(e[i] * 0.01 / view.max_error_mm, 1) * 3, k = Math.min(Math.floor(t), 2), f = t - k;
      for (let j = 0; j < 3; ++j) c[3 * i + j] = stops[k][j] * (1 - f) + stops[k + 1][j] * f;
    }
    return c;
  }
  function build(layer) {
    const g = new THREE.BufferGeometry();
    setAttr(g, 'position', new THREE.BufferAttribute(positions(layer), 3));
    const color = new THREE.Color(layer.color[0], layer.color[1], layer.color[2]);
    if (layer.kind === 'lines') {
      const counts = new Uint32Array(bytes(layer.counts));
      let segments = 0;
      for (let s = 0; s < counts.length; ++s) segments += Math.max(counts[s] - 1, 0);
      const index = new Uint32Array(2 * segments);
      let o = 0, k = 0;
      for (let s = 0; s < counts.length; ++s) {
        for (let i = 1; i < counts[s]; ++i) { index[k++] = o + i - 1; index[k++] = o + i; }
        o += counts[s];
      }
      g.setIndex(new THREE.BufferAttribute(index, 1));
      let material;
      if (layer.err) {
        setAttr(g, 'color', new THREE.BufferAttribute(errorColors(layer), 3));
        material = new THREE.LineBasicMaterial({vertexColors: THREE.VertexColors !== undefined ? THREE.VertexColors : true});
      } else {
        material = new THREE.LineBasicMaterial({color: color, transparent: layer.opacity < 1, opacity: layer.opacity});
      }
      return new THREE.LineSegments(g, material);
    }
    if (layer.kind === 'points')
      return new THREE.Points(g, new THREE.PointsMaterial({color: color, size: 2, sizeAttenuation: false}));
    g.setIndex(new THREE.BufferAttribute(new Uint32Array(bytes(layer.index)), 1));
    g.computeVertexNormals();
    return new THREE.Mesh(g, new THREE.MeshLambertMaterial({color: color, side: THREE.DoubleSide}));
  }
  const renderer = new THREE.WebGLRenderer({canvas: canvas, antialias: true, preserveDrawingBuffer: true});
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  const background = new THREE.Color(0x1d2126);
  const scene = new THREE.Scene();
  scene.background = background;
  const camera = new THREE.PerspectiveCamera(35, 1, 0.001, 100);
  scene.add(new THREE.AmbientLight(0xffffff, 0.45));
  const sun = new THREE.DirectionalLight(0xffffff, 0.75);
  camera.add(sun);
  sun.position.set(0.3, 0.6, 1);
  scene.add(camera);
  // Layers hidden at first are decoded when first shown: the first frame
  // waits only for what it draws.
  const objects = view.layers.map(function () { return null; });
  function show(i, visible) {
    if (!objects[i] && !visible) return;
    if (!objects[i]) { objects[i] = build(view.layers[i]); scene.add(objects[i]); }
    objects[i].visible = visible;
  }
  view.layers.forEach(function (layer, i) { show(i, layer.visible); });
  // Frame the layers shown at first (all when none is).
  const lo = new THREE.Vector3(Infinity, Infinity, Infinity), hi = lo.clone().negate();
  view.layers.forEach(function (layer) {
    if (!layer.frame || layer.count === 0) return;
    lo.min(new THREE.Vector3().fromArray(layer.min));
    hi.max(new THREE.Vector3().fromArray(layer.max));
  });
  if (!isFinite(lo.x)) { lo.set(-0.15, -0.15, -0.15); hi.set(0.15, 0.15, 0.15); }
  const centre = lo.clone().add(hi).multiplyScalar(0.5), radius = Math.max(hi.distanceTo(lo) / 2, 0.01);
  // From behind, above and to the head's left (hairlab: +y up, +x the head's left, the face looks along +z).
  const dir = new THREE.Vector3(0.55, 0.35, -0.76).normalize();
  camera.position.copy(centre).addScaledVector(dir, radius / Math.sin(17.5 * Math.PI / 180) * 0.85);
  camera.near = radius / 50;
  camera.far = radius * 50;
  const controls = new THREE.OrbitControls(camera, canvas);
  controls.target.copy(centre);
  controls.update();
  function countVertices() {
    let n = 0;
    scene.traverseVisible(function (o) {
      if (!o.geometry) return;
      n += o.geometry.index ? o.geometry.index.count : o.geometry.attributes.position.count;
    });
    return n;
  }
  function countPixels() {
    const gl = renderer.getContext(), w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
    const px = new Uint8Array(w * h * 4);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
    const r = Math.round(background.r * 255), g = Math.round(background.g * 255), b = Math.round(background.b * 255);
    let n = 0;
    for (let i = 0; i < px.length; i += 4)
      if (Math.abs(px[i] - r) + Math.abs(px[i + 1] - g) + Math.abs(px[i + 2] - b) > 6) ++n;
    return n;
  }
  function resize() {
    const w = canvas.clientWidth || 800, h = canvas.clientHeight || 640;
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  }
  // Counting pixels reads the frame back (a GPU stall): on the first frame
  // and after a toggle, not while orbiting.
  function render(count_pixels) {
    renderer.render(scene, camera);
    const gl = renderer.getContext(), error = gl.getError();
    if (error !== gl.NO_ERROR) console.error('hairlab view: WebGL error ' + error);
    canvas.setAttribute('data-drawn-vertices', String(countVertices()));
    if (count_pixels) canvas.setAttribute('data-drawn-pixels', String(countPixels()));
  }
  controls.addEventListener('change', function () { render(false); });
  window.addEventListener('resize', function () { resize(); render(true); });
  document.querySelectorAll('#hl-view3d input[data-layer]').forEach(function (box) {
    box.addEventListener('change', function () {
      show(Number(box.getAttribute('data-layer')), box.checked);
      render(true);
    });
  });
  resize();
  render(true);
  // Milliseconds from the start of navigation to the first frame drawn.
  canvas.setAttribute('data-first-frame-ms', String(Math.round(performance.now())));
  status.textContent = 'drag: orbit, wheel: zoom, right-drag: pan';
})();
)JS";

}  // namespace

std::string View3dHtml(const View3dInputs& in, const View3dOptions& options) {
  options.Check();
  const fs::path three = options.three_dir / "three.min.js";
  const fs::path orbit = options.three_dir / "examples" / "js" / "controls" / "OrbitControls.js";
  for (const fs::path& p : {three, orbit})
    HAIRLAB_CHECK(fs::exists(p), p.string(),
                  ": missing; the report's 3D view inlines three.js from Debian's libjs-three "
                  "(apt-get install libjs-three; scripts/setup.sh does)");
  Json layers = Json::array();
  std::ostringstream toggles, notes;
  // Each toggle with a swatch of its layer's colour (the error-coloured
  // guides have the legend instead).
  auto add = [&](Json layer, const std::string& label) {
    toggles << "<label><input type=checkbox data-layer=" << layers.size()
            << (layer["visible"].get<bool>() ? " checked" : "") << "> ";
    if (!layer.contains("err")) {
      const Json& c = layer["color"];
      toggles << "<span class=swatch style=\"background:rgb("
              << std::lround(255 * c[0].get<double>()) << ","
              << std::lround(255 * c[1].get<double>()) << ","
              << std::lround(255 * c[2].get<double>()) << ")\"></span>";
    }
    toggles << HtmlEscape(label) << "</label>\n";
    layers.push_back(std::move(layer));
  };

  auto not_shown = [&](const char* what, const fs::path& file) {
    notes << "<li>" << what << ": not shown ("
          << (in.capture.empty() ? std::string("no capture given")
                                 : HtmlEscape(file.string()) + " is absent")
          << ")</li>\n";
  };

  // Guides: the errors file's points (coloured), else guides.hair.
  std::error_code ec;
  Json guides = {{"name", "guides"},
                 {"visible", true},
                 {"frame", true},
                 {"opacity", 1.0},
                 {"color", {0.85, 0.62, 0.35}}};
  if (!in.errors_ply.empty()) {
    const PointErrors e = ReadPointErrors(in.errors_ply);
    PutStrands(e.points, &guides);
    std::vector<uint16_t> q(e.error_mm.size());
    std::vector<float> sorted;
    int64_t within[3] = {0, 0, 0};
    for (size_t i = 0; i < q.size(); ++i) {
      const float v = e.error_mm[i];
      q[i] = std::isfinite(v)
                 ? static_cast<uint16_t>(std::clamp(std::lround(v * 100.0f), 0L, 65534L))
                 : 65535;
      if (std::isfinite(v)) sorted.push_back(v);
      for (int k = 0; k < 3; ++k) within[k] += v <= 2.0f + k;
    }
    guides["err"] = Base64(Bytes(q));
    std::sort(sorted.begin(), sorted.end());
    const double n = std::max<size_t>(1, q.size());
    notes << "<li>guides: " << e.points.NumStrands() << " strands, " << e.points.NumPoints()
          << " points (" << HtmlEscape(in.errors_ply.filename().string())
          << "), each coloured by its distance to the nearest true sample, 0 (blue) to "
          << Fixed(options.max_error_mm, 1)
          << " mm and beyond (red) <span class=legend></span>; median "
          << (sorted.empty() ? std::string("n/a") : Fixed(sorted[sorted.size() / 2], 2))
          << " mm, within 2 / 3 / 4 mm: " << Fixed(100 * within[0] / n, 1) << " / "
          << Fixed(100 * within[1] / n, 1) << " / " << Fixed(100 * within[2] / n, 1) << " %</li>\n";
    add(std::move(guides), "guides (coloured by error)");
  } else if (fs::exists(in.recon_dir / "guides.hair", ec)) {
    const HairModel h = ReadHair(in.recon_dir / "guides.hair");
    PutStrands(h, &guides);
    notes << "<li>guides: " << h.NumStrands() << " strands, " << h.NumPoints()
          << " points (guides.hair; no per-point errors given: `hairlab report --errors FILE.ply` "
             "colours them)</li>\n";
    add(std::move(guides), "guides");
  }

  // The true strands, subsampled.
  const fs::path truth_file = in.capture / "truth" / "strands.hair";
  if (!in.capture.empty() && fs::exists(truth_file, ec)) {
    const HairModel truth = ReadHair(truth_file);
    int64_t stride = 1;
    const HairModel shown =
        SubsampleStrands(truth, options.true_step_mm * 1e-3, options.max_true_points, &stride);
    Json layer = {{"name", "truth"},
                  {"visible", false},
                  {"frame", false},
                  {"opacity", 0.55},
                  {"color", {0.75, 0.75, 0.78}}};
    PutStrands(shown, &layer);
    notes << "<li>true strands: " << StrandsShown(stride, truth.NumStrands(), shown.NumStrands())
          << ", resampled every " << Fixed(options.true_step_mm, 1) << " mm: " << shown.NumPoints()
          << " of the " << truth.NumPoints() << " points of " << HtmlEscape(truth_file.string())
          << "</li>\n";
    add(std::move(layer), "true strands (subsampled)");
  } else {
    not_shown("true strands", truth_file);
  }

  // The child strands of the reconstruction, subsampled like the truth but
  // with their points as stored (they are as coarse as the guides).
  const fs::path children_file = in.recon_dir / "strands.hair";
  if (fs::exists(children_file, ec)) {
    const HairModel children = ReadHair(children_file);
    int64_t stride = 1;
    const HairModel shown = SubsampleStrands(children, 0.0, options.max_child_points, &stride);
    Json layer = {{"name", "children"},
                  {"visible", false},
                  {"frame", false},
                  {"opacity", 0.5},
                  {"color", {0.78, 0.60, 1.00}}};  // violet: outside the error scale
    PutStrands(shown, &layer);
    notes << "<li>child strands: "
          << StrandsShown(stride, children.NumStrands(), shown.NumStrands())
          << ", their points as stored: " << shown.NumPoints() << " of the " << children.NumPoints()
          << " points of " << HtmlEscape(children_file.string()) << "</li>\n";
    add(std::move(layer), "child strands (subsampled)");
  } else {
    notes << "<li>child strands: not shown (" << HtmlEscape(children_file.string())
          << " is absent)</li>\n";
  }

  // Each sensor's aligned cloud.
  const fs::path clouds = in.recon_dir / "clouds";
  if (fs::is_directory(clouds, ec)) {
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(clouds))
      if (e.path().extension() == ".ply") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    static const float kTints[][3] = {
        {0.35f, 0.75f, 1.0f}, {0.55f, 1.0f, 0.45f}, {1.0f, 0.5f, 0.85f}, {1.0f, 0.8f, 0.3f}};
    for (size_t i = 0; i < files.size(); ++i) {
      int64_t total = 0, stride = 1;
      const std::vector<Eigen::Vector3f> pts =
          ReadCloud(files[i], options.max_cloud_points, &total, &stride);
      const float* t = kTints[i % 4];
      Json layer = {{"name", "cloud " + files[i].stem().string()},
                    {"kind", "points"},
                    {"visible", false},
                    {"frame", false},
                    {"opacity", 1.0},
                    {"color", {t[0], t[1], t[2]}}};
      PutPositions(pts, &layer);
      notes << "<li>cloud " << HtmlEscape(files[i].stem().string()) << ": "
            << (stride == 1 ? std::string("every point, ") : StrCat("1 point in ", stride, ", "))
            << pts.size() << " of " << total << "</li>\n";
      add(std::move(layer), "cloud " + files[i].stem().string());
    }
  }

  // The head the capture was rendered with.
  const fs::path head = in.capture / "truth" / "head.obj";
  if (!in.capture.empty() && fs::exists(head, ec)) {
    std::vector<Eigen::Vector3f> vertices;
    std::vector<uint32_t> triangles;
    ReadObjMesh(head, &vertices, &triangles);
    Json layer = {{"name", "head"}, {"kind", "mesh"}, {"visible", true},
                  {"frame", false}, {"opacity", 1.0}, {"color", {0.80, 0.66, 0.56}}};
    PutPositions(vertices, &layer);
    layer["index"] = Base64(Bytes(triangles));
    notes << "<li>head: " << HtmlEscape(head.string()) << ", " << triangles.size() / 3
          << " triangles</li>\n";
    add(std::move(layer), "head");
  } else {
    not_shown("head", head);
  }
  HAIRLAB_CHECK(!layers.empty(), in.recon_dir.string(),
                ": nothing to show in 3D (no guides.hair, no errors file, no clouds, no truth)");

  Json view = {{"layers", layers}, {"max_error_mm", options.max_error_mm}};
  std::string data = view.dump();
  // "</" would end the script element early (a name could hold it).
  for (size_t p = data.find("</"); p != std::string::npos; p = data.find("</", p + 2))
    data.replace(p, 2, "<\\/");
  std::ostringstream os;
  os << kViewStyle << "<section id=hl-view3d><h2>3D view</h2>\n<div class=controls>"
     << toggles.str() << "</div>\n<canvas id=hl-canvas></canvas>\n<p class=note id=hl-status>"
     << "the 3D view needs JavaScript and WebGL</p>\n<ul class=note>" << notes.str()
     << "<li>positions are quantised to 16 bits per axis over each layer's box; frame: "
        "hairlab's world (metres, +y up, the face looks along +z); three.js r111 from "
        "Debian's libjs-three, inlined</li></ul>\n"
     << "<script>" << ReadFileBytes(three) << "\n</script>\n<script>" << ReadFileBytes(orbit)
     << "\n</script>\n<script>window.HL_VIEW = " << data << ";</script>\n<script>" << kViewScript
     << "</script></section>\n";
  return os.str();
}

}  // namespace hairlab
