#include "sim/strand_file_wig.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/hair_io.h"
#include "core/log.h"
#include "core/units.h"
#include "sim/wig_children.h"

namespace hairlab {

Wig StrandFileWig(const WigOptions& o, const Head& head, uint64_t seed,
                  const std::filesystem::path& base_dir) {
  std::vector<std::string> files = o.strand_files;
  if (!o.strand_file.empty()) files.insert(files.begin(), o.strand_file);
  HAIRLAB_CHECK(!files.empty(), "wig: no strand file (wig.strand_file or wig.strand_files)");
  const double unit = MetresPerUnit(o.strand_units, "strand_units");
  const Placement place =
      MakePlacement(o.strand_translation_m, o.strand_rotation_deg, o.strand_scale);
  Wig wig;
  std::vector<int32_t> layer;
  std::vector<Eigen::Vector3f> pts;
  std::vector<float> radius;
  std::vector<Eigen::Vector3f> colors;
  bool any_radius = false, any_colors = false;
  std::vector<HairModel> read(files.size());
  for (size_t f = 0; f < files.size(); ++f) {
    std::filesystem::path path = files[f];
    if (path.is_relative()) path = base_dir / path;
    read[f] = ReadHair(path, unit);
    any_radius |= read[f].HasRadius();
    any_colors |= read[f].HasColors();
  }
  // Attributes must be all or none across the files (HairModel::AddStrand):
  // drop radius or colors unless every file has them.
  bool all_radius = true, all_colors = true;
  for (const HairModel& h : read) {
    all_radius &= h.HasRadius();
    all_colors &= h.HasColors();
  }
  if (any_radius && !all_radius) LogInfo("wig: not every strand file has radii; radii dropped");
  if (any_colors && !all_colors) LogInfo("wig: not every strand file has colors; colors dropped");
  for (size_t f = 0; f < files.size(); ++f) {
    const HairModel& file = read[f];
    int64_t kept = 0;
    for (int64_t i = 0; i < file.NumStrands(); ++i) {
      if (file.StrandSize(i) < 2) continue;
      const auto s = file.Strand(i);
      pts.assign(s.begin(), s.end());
      for (auto& p : pts) p = place * p;
      const int64_t b = file.offsets[i], e = file.offsets[i + 1];
      radius.clear();
      colors.clear();
      if (all_radius)
        for (int64_t j = b; j < e; ++j)
          radius.push_back(static_cast<float>(file.radius[j] * place.scale));
      if (all_colors) colors.assign(file.colors.begin() + b, file.colors.begin() + e);
      if (o.orient_roots &&
          std::abs(head.SignedDistance(pts.back())) < std::abs(head.SignedDistance(pts.front()))) {
        std::reverse(pts.begin(), pts.end());
        std::reverse(radius.begin(), radius.end());
        std::reverse(colors.begin(), colors.end());
      }
      if (o.strand_clearance_m >= 0) {
        const float clearance = static_cast<float>(o.strand_clearance_m);
        for (auto& p : pts) p = PushOutFully(head, p, clearance);
      }
      wig.strands.AddStrand(pts, radius, colors);
      layer.push_back(static_cast<int32_t>(f));
      ++kept;
    }
    HAIRLAB_CHECK(kept > 0, files[f], ": no strands with 2 or more points");
  }
  wig.strands.Validate(files.front());
  const int64_t num_guides = wig.strands.NumStrands();
  std::vector<Eigen::Vector3f> roots(num_guides), dirs(num_guides);
  for (int64_t i = 0; i < num_guides; ++i) {
    const auto s = wig.strands.Strand(i);
    roots[i] = s[0];
    size_t k = 1;
    while (k + 1 < s.size() && (s[k] - s[0]).norm() < 0.02f) ++k;
    const Eigen::Vector3f d = s[k] - s[0];
    dirs[i] = d.norm() > 0 ? Eigen::Vector3f(d.normalized()) : Eigen::Vector3f::Zero();
  }
  wig.wisp_id = ClusterRoots(roots, dirs, o.wisp_direction_weight_m, o.wisp_size,
                             o.kmeans_iterations, seed, o.wisp_elongation);

  // Children, appended after the guides with their parents' wisp ids. Radii
  // and colors of the files (when every file has them) follow the parent.
  std::vector<int64_t> parent;
  HairModel children = MakeChildren(wig.strands, layer, o.children, head, seed, &parent);
  if (children.NumStrands() > 0) {
    if (wig.strands.HasRadius() || wig.strands.HasColors()) {
      for (int64_t c = 0; c < children.NumStrands(); ++c) {
        const int64_t g = parent[c];
        const int64_t b = wig.strands.offsets[g], e = wig.strands.offsets[g + 1];
        if (wig.strands.HasRadius())
          children.radius.insert(children.radius.end(), wig.strands.radius.begin() + b,
                                 wig.strands.radius.begin() + e);
        if (wig.strands.HasColors())
          children.colors.insert(children.colors.end(), wig.strands.colors.begin() + b,
                                 wig.strands.colors.begin() + e);
      }
    }
    wig.strands.Append(children);
    wig.wisp_id.reserve(wig.wisp_id.size() + parent.size());
    for (int64_t g : parent) wig.wisp_id.push_back(wig.wisp_id[g]);
  }
  return wig;
}

}  // namespace hairlab
