// bench_sim_capture_diff OLD NEW: how much two simulated captures of the same
// scene and seed differ, for simulator changes that are not byte-identical
// (how far a new simulator model version moves a capture). Per sensor:
//   depth   share of pixels with identical values, valid pixels in each, and
//           mean / max |difference|, mean signed difference and share within
//           1 mm, where both are valid
//   ir      mean |difference| (amplitude units) and share identical
//   color   PSNR (dB) of the JPEGs
//   truth   hair-mask agreement, orientation mean |difference| (deg) where both
//           are hair, truth depth max |difference| (m)
// and the share of identical bytes of truth/visibility.bin.
//
//   bench_sim_capture_diff OLD_CAPTURE NEW_CAPTURE   (two captures of one scene and seed)
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"

namespace hairlab {
namespace {

cv::Mat Read(const std::filesystem::path& p, int flags = cv::IMREAD_UNCHANGED) {
  cv::Mat m = cv::imread(p.string(), flags);
  HAIRLAB_CHECK(!m.empty(), "cannot read ", p.string());
  return m;
}

void Depth(const std::string& what, const cv::Mat& a, const cv::Mat& b) {
  int64_t same = 0, va = 0, vb = 0, both = 0;
  double sum = 0, mx = 0, signed_sum = 0;
  int64_t within1 = 0;
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x) {
      const int p = a.at<uint16_t>(y, x), q = b.at<uint16_t>(y, x);
      same += p == q;
      va += p > 0;
      vb += q > 0;
      if (p > 0 && q > 0) {
        ++both;
        const double d = std::abs(p - q);
        sum += d;
        signed_sum += q - p;
        within1 += d <= 1;
        mx = std::max(mx, d);
      }
    }
  const double n = static_cast<double>(a.total());
  std::printf(
      "  %s: identical %.4f, valid %ld -> %ld, both %ld, mean |d| %.3f, mean d (new - old) %.3f, "
      "within 1 mm %.4f, max |d| %.0f\n",
      what.c_str(), same / n, static_cast<long>(va), static_cast<long>(vb), static_cast<long>(both),
      both ? sum / both : 0.0, both ? signed_sum / both : 0.0,
      both ? within1 / static_cast<double>(both) : 0.0, mx);
}

int Run(int argc, char** argv) {
  HAIRLAB_CHECK(argc == 3, "usage: bench_sim_capture_diff OLD_CAPTURE NEW_CAPTURE");
  const std::filesystem::path oldc = argv[1], newc = argv[2];
  for (const char* s : {"back", "left", "right"}) {
    std::printf("%s\n", s);
    Depth("depth mm", Read(oldc / s / "depth.png"), Read(newc / s / "depth.png"));
    {
      const cv::Mat a = Read(oldc / s / "ir.png"), b = Read(newc / s / "ir.png");
      cv::Mat d;
      cv::absdiff(a, b, d);
      std::printf("  ir: identical %.4f, mean |d| %.3f (old mean %.1f)\n",
                  1.0 - cv::countNonZero(d) / static_cast<double>(d.total()), cv::mean(d)[0],
                  cv::mean(a)[0]);
    }
    {
      const cv::Mat a = Read(oldc / s / "color.jpg", cv::IMREAD_COLOR);
      const cv::Mat b = Read(newc / s / "color.jpg", cv::IMREAD_COLOR);
      std::printf("  color: PSNR %.2f dB\n", cv::PSNR(a, b));
    }
    {
      const std::filesystem::path t = std::filesystem::path("truth") / s;
      const cv::Mat ma = Read(oldc / t / "hair_mask.png"), mb = Read(newc / t / "hair_mask.png");
      const cv::Mat oa = Read(oldc / t / "orientation.exr"), ob = Read(newc / t / "orientation.exr");
      const cv::Mat da = Read(oldc / t / "depth.exr"), db = Read(newc / t / "depth.exr");
      int64_t agree = 0, ha = 0, hb = 0, both = 0;
      double osum = 0;
      for (int y = 0; y < ma.rows; ++y)
        for (int x = 0; x < ma.cols; ++x) {
          const bool a = ma.at<uint8_t>(y, x) > 127, b = mb.at<uint8_t>(y, x) > 127;
          agree += a == b;
          ha += a;
          hb += b;
          const float p = oa.at<float>(y, x), q = ob.at<float>(y, x);
          if (std::isfinite(p) && std::isfinite(q)) {
            double d = std::abs(p - q);
            d = std::min(d, M_PI - d);
            osum += d;
            ++both;
          }
        }
      cv::Mat dd;
      cv::absdiff(da, db, dd);
      double dmax = 0;
      cv::minMaxLoc(dd, nullptr, &dmax);
      std::printf(
          "  truth: mask agree %.5f (%ld -> %ld hair px), orientation mean |d| %.4f deg, depth "
          "max |d| %.2e m\n",
          agree / static_cast<double>(ma.total()), static_cast<long>(ha), static_cast<long>(hb),
          both ? osum / both * 180 / M_PI : 0.0, dmax);
    }
  }
  auto bytes = [](const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    HAIRLAB_CHECK(in.good(), "cannot read ", p.string());
    return std::vector<char>(std::istreambuf_iterator<char>(in), {});
  };
  const std::vector<char> va = bytes(oldc / "truth" / "visibility.bin");
  const std::vector<char> vb = bytes(newc / "truth" / "visibility.bin");
  int64_t same = 0;
  for (size_t i = 0; i < std::min(va.size(), vb.size()); ++i) same += va[i] == vb[i];
  std::printf("visibility.bin: %zu / %zu bytes, identical %.6f\n", va.size(), vb.size(),
              same / static_cast<double>(std::max<size_t>(1, va.size())));
  return 0;
}

}  // namespace
}  // namespace hairlab

int main(int argc, char** argv) {
  try {
    return hairlab::Run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
