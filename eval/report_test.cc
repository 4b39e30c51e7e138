#include "eval/report.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/fs.h"
#include "core/hair_io.h"
#include "eval/point_errors.h"
#include "eval/strand_metrics.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;

HairModel Strands(float dx) {
  HairModel hair;
  for (int i = 0; i < 3; ++i) {
    std::vector<Eigen::Vector3f> pts;
    for (int k = 0; k <= 50; ++k) pts.emplace_back(0.02f * i + dx, -0.002f * k, 0.0f);
    hair.AddStrand(pts);
  }
  return hair;
}

// A reconstruction folder with guides, child strands, a figure and a cloud; a capture with
// true strands and a head; the per-point errors; stand-ins for three.js
// (the real files are Debian's; tests/tools/ opens the report in Chromium).
struct Fixture {
  testing::ScratchDir dir;
  fs::path recon = dir / "recon", capture = dir / "capture", three = dir / "three";
  fs::path errors = dir / "errors.ply";
  Fixture() {
    fs::create_directories(recon / "figures");
    fs::create_directories(recon / "clouds");
    fs::create_directories(capture / "truth");
    fs::create_directories(three / "examples" / "js" / "controls");
    WriteHair(recon / "guides.hair", Strands(0.001f));
    WriteHair(recon / "strands.hair", Strands(0.0005f));
    const HairModel truth = Strands(0.0f);
    WriteHair(capture / "truth" / "strands.hair", truth);
    AtomicWriteFile(capture / "truth" / "head.obj", "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\n");
    AtomicWriteFile(recon / "clouds" / "back.ply",
                    "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                    "property float z\nend_header\n0 0 0\n0.1 0.1 0.1\n");
    cv::Mat figure(40, 60, CV_8UC3, cv::Scalar(30, 120, 200));
    cv::imwrite((recon / "figures" / "fig6.png").string(), figure);
    const StrandMetricsTruth prepared(truth, {});
    WritePointErrors(errors, ComputePointErrors(ReadHair(recon / "guides.hair"), prepared));
    AtomicWriteFile(three / "three.min.js", "/* three stand-in */");
    AtomicWriteFile(three / "examples" / "js" / "controls" / "OrbitControls.js", "/* orbit */");
  }
  ReconstructionReportOptions Options() const {
    ReconstructionReportOptions o;
    o.errors_ply = errors;
    o.capture = capture;
    o.view3d.three_dir = three;
    return o;
  }
};

int Count(const std::string& s, const std::string& what) {
  int n = 0;
  for (size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

TEST(Report, ReconstructionReportHasThe3dViewAndJpegFigures) {
  Fixture f;
  const fs::path html = f.dir / "report.html";
  WriteReconstructionReport(f.recon, Json(nullptr), html, f.Options());
  const std::string page = ReadFileBytes(html);
  EXPECT_NE(page.find("<canvas id=hl-canvas>"), std::string::npos);
  EXPECT_NE(page.find("/* three stand-in */"), std::string::npos);  // inlined, not linked
  EXPECT_NE(page.find("/* orbit */"), std::string::npos);
  EXPECT_EQ(page.find("<script src"), std::string::npos);
  EXPECT_EQ(page.find("http"), std::string::npos) << "the report must open offline";
  // The layers: guides with errors, truth, the child strands, the cloud, the head.
  EXPECT_NE(page.find("\"name\":\"guides\""), std::string::npos);
  EXPECT_NE(page.find("\"err\":"), std::string::npos);
  EXPECT_NE(page.find("\"name\":\"truth\""), std::string::npos);
  EXPECT_NE(page.find("\"name\":\"children\""), std::string::npos);
  EXPECT_NE(page.find("\"name\":\"cloud back\""), std::string::npos);
  EXPECT_NE(page.find("\"name\":\"head\""), std::string::npos);
  EXPECT_EQ(Count(page, "data-layer="), 5);
  EXPECT_NE(page.find("child strands: all of 3 (3 shown), their points as stored: 153 of the 153"),
            std::string::npos);
  EXPECT_NE(page.find("guides: 3 strands, 153 points"), std::string::npos);
  EXPECT_NE(page.find("within 2 / 3 / 4 mm: 100.0 / 100.0 / 100.0 %"), std::string::npos);
  // Figures as JPEG, and the page says so.
  EXPECT_EQ(Count(page, "data:image/jpeg;base64,"), 1);
  EXPECT_EQ(page.find("data:image/png;base64,"), std::string::npos);
  EXPECT_NE(page.find("JPEG (quality 85) re-encodings"), std::string::npos);
  EXPECT_NE(page.find("figures/fig6.png"), std::string::npos);
}

TEST(Report, ChildStrandsOverTheBudgetAreSubsampledByWholeStrandsAndThePageSaysSo) {
  Fixture f;
  ReconstructionReportOptions o = f.Options();
  o.view3d.max_child_points = 60;  // 3 strands of 51 points: every 3rd strand
  const fs::path html = f.dir / "report.html";
  WriteReconstructionReport(f.recon, Json(nullptr), html, o);
  const std::string page = ReadFileBytes(html);
  EXPECT_NE(page.find("child strands: 1 strand in 3 of 3 (1 shown), their points as stored: 51 "
                      "of the 153"),
            std::string::npos);
  // Hidden at first, so the first frame's vertex count does not include them.
  EXPECT_NE(page.find("data-layer=2> <span class=swatch style=\"background:rgb(199,153,255)\">"
                      "</span>child strands (subsampled)"),
            std::string::npos);
  o.view3d.max_child_points = -1;
  EXPECT_ERROR_HAS(WriteReconstructionReport(f.recon, Json(nullptr), html, o), "max_child_points");
}

TEST(Report, WithoutErrorsOrCaptureTheViewShowsTheGuidesAndSaysWhatIsMissing) {
  Fixture f;
  ReconstructionReportOptions o = f.Options();
  o.errors_ply.clear();
  o.capture.clear();
  const fs::path html = f.dir / "report.html";
  WriteReconstructionReport(f.recon, Json(nullptr), html, o);
  const std::string page = ReadFileBytes(html);
  EXPECT_NE(page.find("\"name\":\"guides\""), std::string::npos);
  EXPECT_EQ(page.find("\"err\":"), std::string::npos);
  EXPECT_NE(page.find("true strands: not shown (no capture given)"), std::string::npos);
  EXPECT_NE(page.find("head: not shown (no capture given)"), std::string::npos);
}

TEST(Report, MissingThreeJsIsAClearError) {
  Fixture f;
  ReconstructionReportOptions o = f.Options();
  o.view3d.three_dir = f.dir / "nowhere";
  EXPECT_ERROR_HAS(WriteReconstructionReport(f.recon, Json(nullptr), f.dir / "r.html", o),
                   "libjs-three");
  EXPECT_FALSE(fs::exists(f.dir / "r.html"));
  o.view3d.enabled = false;
  WriteReconstructionReport(f.recon, Json(nullptr), f.dir / "r.html", o);
  EXPECT_EQ(ReadFileBytes(f.dir / "r.html").find("hl-canvas"), std::string::npos);
}

TEST(Report, SweepReportInlinesThePlotsAndSortsItsTable) {
  testing::ScratchDir dir;
  AtomicWriteFile(dir / "rows.jsonl",
                  "{\"config_hash\":\"h1\",\"status\":\"ok\",\"scene\":\"a\",\"seed\":1,"
                  "\"options\":{\"connect3d.a\":5},"
                  "\"strands.f1.3mm_30deg\":0.5}\n"
                  "{\"config_hash\":\"h2\",\"status\":\"ok\",\"scene\":\"a\",\"seed\":1,"
                  "\"options\":{\"connect3d.a\":10},"
                  "\"strands.f1.3mm_30deg\":0.6}\n");
  WriteSweepReport(dir.path(), dir / "report.html");
  std::string page = ReadFileBytes(dir / "report.html");
  EXPECT_NE(page.find("<table class=sortable>"), std::string::npos);
  EXPECT_NE(page.find("<thead>"), std::string::npos);
  EXPECT_NE(page.find("No plots"), std::string::npos);
  fs::create_directories(dir / "summary" / "plots");
  cv::imwrite((dir / "summary" / "plots" / "f1.png").string(),
              cv::Mat(20, 20, CV_8UC3, cv::Scalar(0)));
  WriteSweepReport(dir.path(), dir / "report.html");
  page = ReadFileBytes(dir / "report.html");
  EXPECT_EQ(Count(page, "data:image/png;base64,"), 1);
  EXPECT_NE(page.find("summary/plots/f1.png"), std::string::npos);
}

}  // namespace
}  // namespace hairlab
