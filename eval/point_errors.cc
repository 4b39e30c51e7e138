#include "eval/point_errors.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <string>

#include "core/error.h"
#include "core/fs.h"
#include "core/ply.h"
#include "eval/point_matcher.h"

namespace hairlab {

namespace fs = std::filesystem;

PointErrors ComputePointErrors(const HairModel& pred, const StrandMetricsTruth& truth) {
  const StrandSamples& target = truth.samples();
  HAIRLAB_CHECK(target.NumPoints() > 0, "per-point errors: the truth has no sample");
  // The prediction's own points as the query: one scored strand per input
  // strand (empty ones included, so indices stay the input's), tangents by
  // central differences as the metrics' samples have them.
  StrandSamples query;
  query.points = pred.points;
  query.tangents.reserve(pred.points.size());
  query.strand.reserve(pred.points.size());
  query.offsets.assign(pred.offsets.begin(), pred.offsets.end());
  std::vector<Eigen::Vector3f> tangents;
  for (int64_t s = 0; s < pred.NumStrands(); ++s) {
    StrandTangents(pred.Strand(s), &tangents);
    query.tangents.insert(query.tangents.end(), tangents.begin(), tangents.end());
    query.strand.insert(query.strand.end(), pred.StrandSize(s), static_cast<int32_t>(s));
  }
  SampleMatcherOptions mo;
  mo.collect_nearest_index = true;
  const SampleMatches m = MatchStrandSamples(query, truth.index(), mo, false);

  PointErrors e;
  e.points.points = pred.points;
  e.points.offsets = pred.offsets;
  const int64_t n = pred.NumPoints();
  e.error_mm.resize(n);
  e.angle_deg.resize(n);
  e.directed_angle_deg.resize(n);
  e.strand = query.strand;
  e.true_strand.resize(n);
  e.matched.resize(n);
  constexpr float kDeg = static_cast<float>(180.0 / std::numbers::pi);
  constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
  for (int64_t i = 0; i < n; ++i) {
    const uint32_t j = m.nearest_index[i];
    e.error_mm[i] = m.nearest_m[i] * 1000.0f;
    e.true_strand[i] = target.strand[j];
    const Eigen::Vector3f& t = query.tangents[i];
    if (t.squaredNorm() > 0) {
      const float dot = std::clamp(t.dot(m.nearest_tangent[i]), -1.0f, 1.0f);
      e.angle_deg[i] = std::acos(std::abs(dot)) * kDeg;
      e.directed_angle_deg[i] = std::acos(dot) * kDeg;
    } else {
      e.angle_deg[i] = e.directed_angle_deg[i] = kNan;
    }
    e.matched[i] = static_cast<uint8_t>(m.flags[i] & ((1u << kNumThresholds) - 1));
  }
  return e;
}

namespace {

template <class T>
void Put(std::string* out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out->append(b, sizeof(T));
}

}  // namespace

void WritePointErrors(const fs::path& path, const PointErrors& e) {
  const HairModel& h = e.points;
  const int64_t n = h.NumPoints();
  HAIRLAB_CHECK(static_cast<int64_t>(e.error_mm.size()) == n &&
                    static_cast<int64_t>(e.angle_deg.size()) == n &&
                    static_cast<int64_t>(e.directed_angle_deg.size()) == n &&
                    static_cast<int64_t>(e.strand.size()) == n &&
                    static_cast<int64_t>(e.true_strand.size()) == n &&
                    static_cast<int64_t>(e.matched.size()) == n,
                path.string(), ": per-point errors of the wrong size for ", n, " points");
  int64_t written_strands = 0;
  for (int64_t s = 0; s < h.NumStrands(); ++s) written_strands += h.StrandSize(s) > 0;
  std::string out = "ply\nformat binary_little_endian 1.0\n";
  out += "comment hairlab per-point errors (eval/point_errors.h): metres, truth world frame\n";
  out += "comment matched bit k: 2mm_20deg, 3mm_30deg, 4mm_40deg, 4mm_90deg\n";
  out += StrCat("element vertex ", n, "\n");
  out +=
      "property float x\nproperty float y\nproperty float z\nproperty float error_mm\n"
      "property float angle_deg\nproperty float directed_angle_deg\nproperty int strand\n"
      "property int true_strand\nproperty uchar matched\n";
  out += StrCat("element strand ", written_strands, "\nproperty uint nsegs\nend_header\n");
  out.reserve(out.size() + n * 33 + written_strands * 4);
  static_assert(std::endian::native == std::endian::little, "the PLY writer assumes little endian");
  for (int64_t i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) Put(&out, h.points[i][c]);
    Put(&out, e.error_mm[i]);
    Put(&out, e.angle_deg[i]);
    Put(&out, e.directed_angle_deg[i]);
    Put(&out, e.strand[i]);
    Put(&out, e.true_strand[i]);
    Put(&out, e.matched[i]);
  }
  for (int64_t s = 0; s < h.NumStrands(); ++s)
    if (h.StrandSize(s) > 0) Put(&out, static_cast<uint32_t>(h.StrandSize(s) - 1));
  AtomicWriteFile(path, out);
}

PointErrors ReadPointErrors(const fs::path& path) {
  const std::string where = path.string();
  HAIRLAB_CHECK(fs::exists(path), where,
                ": no such file (expected the per-point errors that "
                "`hairlab evaluate --errors` writes)");
  const std::string bytes = ReadFileBytes(path);
  const PlyHeader header = ParsePlyHeader(bytes, where);
  const PlyElement* vertex = nullptr;
  const PlyElement* strand = nullptr;
  for (const PlyElement& el : header.elements) {
    if (el.name == "vertex") vertex = &el;
    if (el.name == "strand") strand = &el;
  }
  HAIRLAB_CHECK(vertex && strand, where,
                ": expected elements vertex and strand (a file of `hairlab evaluate --errors`)");
  static const char* kNames[] = {"x",        "y",           "z",
                                 "error_mm", "angle_deg",   "directed_angle_deg",
                                 "strand",   "true_strand", "matched"};
  for (const char* name : kNames)
    HAIRLAB_CHECK(vertex->Find(name) >= 0, where, ": element vertex has no property ", name,
                  " (expected a file of `hairlab evaluate --errors`)");
  HAIRLAB_CHECK(strand->Find("nsegs") >= 0, where, ": element strand has no property nsegs");
  for (const PlyElement& el : header.elements)
    for (const PlyProperty& p : el.props)
      HAIRLAB_CHECK(!p.is_list, where, ": unexpected list property ", p.name);
  // Every row holds at least one byte: bound the counts before allocating.
  const uint64_t body = bytes.size() - header.data_start;
  HAIRLAB_CHECK(
      static_cast<uint64_t>(vertex->count) <= body && static_cast<uint64_t>(strand->count) <= body,
      where, ": truncated file: ", vertex->count, " points and ", strand->count,
      " strands announced in ", body, " bytes");
  PointErrors e;
  const int64_t n = vertex->count;
  e.points.points.resize(n);
  e.error_mm.resize(n);
  e.angle_deg.resize(n);
  e.directed_angle_deg.resize(n);
  e.strand.resize(n);
  e.true_strand.resize(n);
  e.matched.resize(n);
  std::vector<int64_t> sizes;
  PlyValueReader reader(bytes, header, where);
  for (const PlyElement& el : header.elements) {
    for (int64_t r = 0; r < el.count; ++r) {
      for (const PlyProperty& p : el.props) {
        const double v = reader.Next(p.type, p.name);
        if (&el == strand && p.name == "nsegs") {
          HAIRLAB_CHECK(v >= 0 && v < 1e12, where, ": strand ", r, " has nsegs ", v);
          sizes.push_back(static_cast<int64_t>(v) + 1);
        }
        if (&el != vertex) continue;
        const std::string& k = p.name;
        if (k == "x")
          e.points.points[r].x() = static_cast<float>(v);
        else if (k == "y")
          e.points.points[r].y() = static_cast<float>(v);
        else if (k == "z")
          e.points.points[r].z() = static_cast<float>(v);
        else if (k == "error_mm")
          e.error_mm[r] = static_cast<float>(v);
        else if (k == "angle_deg")
          e.angle_deg[r] = static_cast<float>(v);
        else if (k == "directed_angle_deg")
          e.directed_angle_deg[r] = static_cast<float>(v);
        else if (k == "strand")
          e.strand[r] = static_cast<int32_t>(v);
        else if (k == "true_strand")
          e.true_strand[r] = static_cast<int32_t>(v);
        else if (k == "matched")
          e.matched[r] = static_cast<uint8_t>(v);
      }
    }
  }
  HAIRLAB_CHECK(reader.AtEnd(), where, ": unexpected data after the last element");
  e.points.offsets.assign(1, 0);
  for (int64_t s : sizes) e.points.offsets.push_back(e.points.offsets.back() + s);
  HAIRLAB_CHECK(e.points.offsets.back() == n, where, ": the strands hold ", e.points.offsets.back(),
                " points, but element vertex has ", n);
  for (int64_t i = 0; i < n; ++i)
    HAIRLAB_CHECK(e.points.points[i].allFinite() && std::isfinite(e.error_mm[i]), where, ": point ",
                  i, " has a non-finite position or error");
  return e;
}

}  // namespace hairlab
