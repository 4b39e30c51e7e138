// Hand-built strand files for the readers' tests and the fuzzers' seeds
// (core/hair_io_test.cc, tests/fuzz/make_seeds.cc): the same bytes in both,
// so a seed is a file the bad-input tests know.
#pragma once

#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

namespace hairlab {

// A binary TressFX file: v3 (296-byte header, float3) or v4 (160-byte
// header, float4), `strands` strands of `per` points; point `nan_at` (when
// >= 0) has a NaN y.
inline std::string MakeTfx(int version, uint32_t strands, uint32_t per, float nan_at = -1) {
  auto append = [](std::string* s, float v) {
    s->append(reinterpret_cast<const char*>(&v), sizeof v);
  };
  std::string s;
  const uint32_t header = version == 3 ? 296 : 160;
  s.assign(header, '\0');
  const float v = static_cast<float>(version);
  std::memcpy(s.data(), &v, 4);
  std::memcpy(s.data() + 4, &strands, 4);
  std::memcpy(s.data() + 8, &per, 4);
  std::memcpy(s.data() + (version == 3 ? 144 : 12), &header, 4);
  for (uint32_t i = 0; i < strands * per; ++i) {
    append(&s, 0.5f * i);
    const bool nan = nan_at >= 0 && i == static_cast<uint32_t>(nan_at);
    append(&s, nan ? std::numeric_limits<float>::quiet_NaN() : 1.0f);
    append(&s, -0.25f * i);
    if (version == 4) append(&s, 1.0f);
  }
  return s;
}

}  // namespace hairlab
