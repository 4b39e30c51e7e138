// Self-contained HTML reports (issue 8) that open offline in a browser: the
// metrics table (with the null model beside), every figure of a
// reconstruction embedded as base64 PNG, the resolved config, the per-stage
// timings; and for a sweep, its rows as a table with the best point per metric.
#pragma once

#include <filesystem>

#include "core/json_io.h"

namespace hairlab {

// `evaluation` may be null (no truth): then no metrics table.
void WriteReconstructionReport(const std::filesystem::path& recon_dir, const Json& evaluation,
                               const std::filesystem::path& html);

// Reads DIR/rows.jsonl and writes DIR/report.html.
void WriteSweepReport(const std::filesystem::path& sweep_dir, const std::filesystem::path& html);

}  // namespace hairlab
