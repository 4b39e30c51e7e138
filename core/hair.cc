#include "core/hair.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace hairlab {

void HairModel::Clear() {
  points.clear();
  offsets.assign(1, 0);
  radius.clear();
  colors.clear();
}

void HairModel::Reserve(int64_t strands, int64_t num_points) {
  offsets.reserve(static_cast<size_t>(std::max<int64_t>(strands, 0)) + 1);
  points.reserve(static_cast<size_t>(std::max<int64_t>(num_points, 0)));
  if (HasRadius()) radius.reserve(points.capacity());
  if (HasColors()) colors.reserve(points.capacity());
}

void HairModel::AddStrand(std::span<const Eigen::Vector3f> pts, std::span<const float> r,
                          std::span<const Eigen::Vector3f> c) {
  HAIRLAB_CHECK(r.empty() || r.size() == pts.size(), "HairModel::AddStrand: ", r.size(),
                " radii for ", pts.size(), " points");
  HAIRLAB_CHECK(c.empty() || c.size() == pts.size(), "HairModel::AddStrand: ", c.size(),
                " colors for ", pts.size(), " points");
  // An attribute is present for all points or none; a model without points yet
  // may start one. Empty strands carry nothing either way.
  if (!pts.empty() && !points.empty()) {
    HAIRLAB_CHECK(r.empty() != HasRadius(),
                  "HairModel::AddStrand: radius given for some strands but not others");
    HAIRLAB_CHECK(c.empty() != HasColors(),
                  "HairModel::AddStrand: colors given for some strands but not others");
  }
  points.insert(points.end(), pts.begin(), pts.end());
  radius.insert(radius.end(), r.begin(), r.end());
  colors.insert(colors.end(), c.begin(), c.end());
  offsets.push_back(static_cast<int64_t>(points.size()));
}

void HairModel::Append(const HairModel& other) {
  if (other.NumPoints() > 0 && NumPoints() > 0) {
    HAIRLAB_CHECK(HasRadius() == other.HasRadius(),
                  "HairModel::Append: one model has radius and the other does not");
    HAIRLAB_CHECK(HasColors() == other.HasColors(),
                  "HairModel::Append: one model has colors and the other does not");
  }
  const int64_t base = NumPoints();
  points.insert(points.end(), other.points.begin(), other.points.end());
  radius.insert(radius.end(), other.radius.begin(), other.radius.end());
  colors.insert(colors.end(), other.colors.begin(), other.colors.end());
  offsets.reserve(offsets.size() + other.offsets.size() - 1);
  for (size_t i = 1; i < other.offsets.size(); ++i) offsets.push_back(base + other.offsets[i]);
}

Eigen::AlignedBox3f HairModel::Bounds() const {
  Eigen::AlignedBox3f box;  // empty
  for (const Eigen::Vector3f& p : points) box.extend(p);
  return box;
}

void HairModel::Transform(const Rigid3& t) {
  // Double precision for the product keeps a far-off translation from eating
  // the float mantissa twice.
  for (Eigen::Vector3f& p : points) p = t * p;
}

void HairModel::Scale(double s) {
  const float f = static_cast<float>(s);
  for (Eigen::Vector3f& p : points) p *= f;
  const float fr = std::abs(f);  // a mirroring scale keeps radii non-negative
  for (float& r : radius) r *= fr;
}

std::vector<double> HairModel::StrandLengths() const {
  std::vector<double> lengths(static_cast<size_t>(std::max<int64_t>(NumStrands(), 0)), 0.0);
  for (int64_t i = 0; i < NumStrands(); ++i) {
    double len = 0;
    for (int64_t k = offsets[i] + 1; k < offsets[i + 1]; ++k)
      len += (points[k] - points[k - 1]).cast<double>().norm();
    lengths[i] = len;
  }
  return lengths;
}

double HairModel::TotalLength() const {
  double total = 0;
  for (double l : StrandLengths()) total += l;
  return total;
}

void HairModel::Validate(const std::string& where) const {
  HAIRLAB_CHECK(!offsets.empty(), where, ": hair model has no offsets (expected at least {0})");
  HAIRLAB_CHECK(offsets.front() == 0, where, ": strand offsets must start at 0, got ",
                offsets.front());
  for (size_t i = 1; i < offsets.size(); ++i) {
    HAIRLAB_CHECK(offsets[i] >= offsets[i - 1], where, ": strand offsets decrease at strand ",
                  i - 1, " (", offsets[i - 1], " then ", offsets[i], ")");
  }
  HAIRLAB_CHECK(offsets.back() == NumPoints(), where, ": last strand offset ", offsets.back(),
                " does not equal the point count ", NumPoints());
  HAIRLAB_CHECK(radius.empty() || static_cast<int64_t>(radius.size()) == NumPoints(), where, ": ",
                radius.size(), " radii for ", NumPoints(), " points");
  HAIRLAB_CHECK(colors.empty() || static_cast<int64_t>(colors.size()) == NumPoints(), where, ": ",
                colors.size(), " colors for ", NumPoints(), " points");
  for (size_t k = 0; k < points.size(); ++k) {
    HAIRLAB_CHECK(points[k].allFinite(), where, ": point ", k, " is not finite (", points[k].x(),
                  ", ", points[k].y(), ", ", points[k].z(), ")");
  }
  for (size_t k = 0; k < radius.size(); ++k) {
    HAIRLAB_CHECK(std::isfinite(radius[k]) && radius[k] >= 0, where, ": radius of point ", k,
                  " must be finite and non-negative, got ", radius[k]);
  }
  for (size_t k = 0; k < colors.size(); ++k) {
    HAIRLAB_CHECK(colors[k].allFinite(), where, ": color of point ", k, " is not finite");
  }
}

HairModel ResampleByArcLength(const HairModel& hair, double step) {
  HAIRLAB_CHECK(std::isfinite(step) && step > 0, "ResampleByArcLength: step must be positive, got ",
                step, " m");
  const bool has_r = hair.HasRadius();
  const bool has_c = hair.HasColors();
  HairModel out;
  out.Reserve(hair.NumStrands(), hair.NumPoints());
  std::vector<double> cum;
  std::vector<Eigen::Vector3f> pts;
  std::vector<float> rad;
  std::vector<Eigen::Vector3f> col;
  for (int64_t s = 0; s < hair.NumStrands(); ++s) {
    const int64_t n = hair.StrandSize(s);
    if (n < 2) continue;
    const int64_t o = hair.offsets[s];
    cum.assign(static_cast<size_t>(n), 0.0);
    for (int64_t k = 1; k < n; ++k)
      cum[k] = cum[k - 1] + (hair.points[o + k] - hair.points[o + k - 1]).cast<double>().norm();
    const double total = cum[n - 1];
    pts.clear();
    rad.clear();
    col.clear();
    auto emit_at = [&](int64_t seg, double t) {  // point on segment seg..seg+1 at fraction t
      const int64_t a = o + seg, b = o + std::min(seg + 1, n - 1);
      const Eigen::Vector3d p =
          hair.points[a].cast<double>() * (1 - t) + hair.points[b].cast<double>() * t;
      pts.push_back(p.cast<float>());
      if (has_r) rad.push_back(static_cast<float>(hair.radius[a] * (1 - t) + hair.radius[b] * t));
      if (has_c)
        col.push_back((hair.colors[a].cast<double>() * (1 - t) + hair.colors[b].cast<double>() * t)
                          .cast<float>());
    };
    // Interior samples at k * step for k * step < total, except a sample that
    // falls (within rounding) on the end, which the end point itself provides.
    const double tol = 1e-6 * step + 1e-12;
    int64_t seg = 0;
    for (int64_t k = 0;; ++k) {
      const double target = static_cast<double>(k) * step;
      if (k > 0 && target > total - tol) break;
      while (seg < n - 2 && cum[seg + 1] < target) ++seg;
      const double len = cum[seg + 1] - cum[seg];
      const double t = len > 0 ? std::clamp((target - cum[seg]) / len, 0.0, 1.0) : 0.0;
      emit_at(seg, t);
    }
    emit_at(n - 1, 0.0);  // the end point
    out.AddStrand(pts, rad, col);
  }
  return out;
}

void StrandTangents(std::span<const Eigen::Vector3f> strand,
                    std::vector<Eigen::Vector3f>* tangents) {
  const size_t n = strand.size();
  tangents->assign(n, Eigen::Vector3f::Zero());
  if (n < 2) return;
  for (size_t i = 0; i < n; ++i) {
    const size_t a = i == 0 ? 0 : i - 1;
    const size_t b = i + 1 < n ? i + 1 : n - 1;
    const Eigen::Vector3f d = strand[b] - strand[a];
    const float len = d.norm();
    if (len > 0 && std::isfinite(len)) (*tangents)[i] = d / len;
  }
}

HairStats ComputeHairStats(const HairModel& hair) {
  HairStats st;
  st.strands = hair.NumStrands();
  st.points = hair.NumPoints();
  st.bounds = hair.Bounds();
  if (st.strands <= 0) return st;
  st.min_points = hair.StrandSize(0);
  st.max_points = hair.StrandSize(0);
  for (int64_t i = 0; i < st.strands; ++i) {
    st.min_points = std::min(st.min_points, hair.StrandSize(i));
    st.max_points = std::max(st.max_points, hair.StrandSize(i));
  }
  st.mean_points = static_cast<double>(st.points) / static_cast<double>(st.strands);
  std::vector<double> lengths = hair.StrandLengths();
  for (double l : lengths) st.total_length_m += l;
  st.mean_length_m = st.total_length_m / static_cast<double>(lengths.size());
  std::sort(lengths.begin(), lengths.end());
  st.min_length_m = lengths.front();
  st.max_length_m = lengths.back();
  const size_t m = lengths.size() / 2;
  st.median_length_m = lengths.size() % 2 ? lengths[m] : 0.5 * (lengths[m - 1] + lengths[m]);
  return st;
}

}  // namespace hairlab
