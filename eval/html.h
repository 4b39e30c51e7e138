// Small helpers of the self-contained HTML reports (eval/report.h,
// eval/report_view3d.h): text escaping and base64 for inlined data.
#pragma once

#include <string>
#include <string_view>

namespace hairlab {

// & < > " as entities (safe in element text and in double-quoted attributes).
std::string HtmlEscape(std::string_view s);
// Standard base64 (RFC 4648, with padding), for data: URLs and inlined arrays.
std::string Base64(std::string_view bytes);

}  // namespace hairlab
