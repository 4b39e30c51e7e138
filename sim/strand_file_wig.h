// The wig of one or more strand files (WigOptions::strand_file or
// strand_files, e.g. the two layers of Ruby's hair or the four parts of the
// TressFX ponytail), with interpolated children for real density
// (sim/wig_children.h).
//
// Every file is read in strand_units and placed by
//   world = strand_translation_m + R_xyz(strand_rotation_deg) * (strand_scale * unit * file);
// strands of fewer than 2 points are dropped; with orient_roots a strand whose
// last point is nearer the head surface than its first is reversed (point 0
// is the root). The guides keep the files' shapes (no growth, no collision);
// wisp ids come from the k-means of ClusterRoots over all guides' roots and
// root directions; each child takes its parent guide's wisp id. The wig's
// strands are the guides (in file order) followed by the children (guide by
// guide), so the truth holds every rendered fibre.
#pragma once

#include <cstdint>
#include <filesystem>

#include "sim/head.h"
#include "sim/wig.h"

namespace hairlab {

Wig StrandFileWig(const WigOptions& options, const Head& head, uint64_t seed,
                  const std::filesystem::path& base_dir);

}  // namespace hairlab
