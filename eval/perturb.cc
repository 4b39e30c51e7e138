#include "eval/perturb.h"

#include <cmath>
#include <vector>

#include "core/error.h"
#include "core/rng.h"

namespace hairlab {

HairModel JitterStrands(const HairModel& hair, double sigma_mm, double correlation_mm,
                        uint64_t seed) {
  HAIRLAB_CHECK(sigma_mm >= 0 && std::isfinite(sigma_mm), "JitterStrands: sigma_mm must be >= 0, got ",
                sigma_mm);
  HAIRLAB_CHECK(correlation_mm > 0 && std::isfinite(correlation_mm),
                "JitterStrands: correlation_mm must be positive, got ", correlation_mm);
  HairModel out = hair;
  const double sigma = sigma_mm * 1e-3, knot = correlation_mm * 1e-3;
  std::vector<Eigen::Vector3d> knots;
  for (int64_t s = 0; s < hair.NumStrands(); ++s) {
    auto strand = out.MutableStrand(s);
    if (strand.empty()) continue;
    std::vector<double> arc(strand.size(), 0.0);
    for (size_t k = 1; k < strand.size(); ++k)
      arc[k] = arc[k - 1] + (strand[k] - strand[k - 1]).cast<double>().norm();
    const int num_knots = static_cast<int>(std::floor(arc.back() / knot)) + 2;
    Rng rng(seed, {static_cast<uint64_t>(s)});
    knots.resize(num_knots);
    for (auto& k : knots) k = Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()) * sigma;
    for (size_t k = 0; k < strand.size(); ++k) {
      const double u = arc[k] / knot;
      const int a = std::min(static_cast<int>(std::floor(u)), num_knots - 2);
      const double t = u - a;
      strand[k] += (knots[a] * (1 - t) + knots[a + 1] * t).cast<float>();
    }
  }
  return out;
}

HairModel DropStrands(const HairModel& hair, double share, uint64_t seed) {
  HAIRLAB_CHECK(share >= 0 && share <= 1, "DropStrands: share must be in [0, 1], got ", share);
  HairModel out;
  for (int64_t s = 0; s < hair.NumStrands(); ++s) {
    Rng rng(seed, {static_cast<uint64_t>(s)});
    if (rng.Uniform() < share) continue;
    out.AddStrand(hair.Strand(s));
  }
  return out;
}

HairModel CutStrands(const HairModel& hair, double piece_mm) {
  HAIRLAB_CHECK(piece_mm > 0 && std::isfinite(piece_mm), "CutStrands: piece_mm must be positive, got ",
                piece_mm);
  const double piece = piece_mm * 1e-3;
  HairModel out;
  for (int64_t s = 0; s < hair.NumStrands(); ++s) {
    auto strand = hair.Strand(s);
    size_t begin = 0;
    double run = 0;
    for (size_t k = 1; k < strand.size(); ++k) {
      run += (strand[k] - strand[k - 1]).cast<double>().norm();
      if (run >= piece - 1e-9 || k + 1 == strand.size()) {
        out.AddStrand(strand.subspan(begin, k - begin + 1));
        begin = k;
        run = 0;
      }
    }
  }
  return out;
}

HairModel VisibleRuns(const HairModel& hair, std::span<const uint8_t> visible, int min_points) {
  HAIRLAB_CHECK(static_cast<int64_t>(visible.size()) == hair.NumPoints(), "VisibleRuns: ",
                visible.size(), " visibility flags for ", hair.NumPoints(), " points");
  HAIRLAB_CHECK(min_points >= 1, "VisibleRuns: min_points must be at least 1, got ", min_points);
  HairModel out;
  for (int64_t s = 0; s < hair.NumStrands(); ++s) {
    auto strand = hair.Strand(s);
    const int64_t base = hair.offsets[s];
    size_t k = 0;
    while (k < strand.size()) {
      while (k < strand.size() && !visible[base + k]) ++k;
      const size_t begin = k;
      while (k < strand.size() && visible[base + k]) ++k;
      if (k - begin >= static_cast<size_t>(min_points)) out.AddStrand(strand.subspan(begin, k - begin));
    }
  }
  return out;
}

}  // namespace hairlab
