#include "eval/evaluate.h"

#include <filesystem>
#include <limits>
#include <numbers>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/hair_io.h"
#include "core/image_io.h"
#include "core/json_io.h"
#include "core/strands2d.h"
#include "eval/point_errors.h"
#include "eval/test_capture.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;
using hairlab::testing::ScratchDir;

// The leaves of a JSON object as dotted paths.
void Leaves(const Json& j, const std::string& prefix, std::set<std::string>* out) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string path = prefix.empty() ? it.key() : prefix + "." + it.key();
    if (it.value().is_object())
      Leaves(it.value(), path, out);
    else
      out->insert(path);
  }
}

// docs/formats.md, Evaluation JSON: the strands block's keys.
std::set<std::string> DesignStrandKeys() {
  std::set<std::string> keys;
  for (const char* t : {"2mm_20deg", "3mm_30deg", "4mm_40deg", "4mm_90deg"}) {
    for (const char* m : {"precision", "recall", "recall_visible", "f1", "f1_visible"})
      keys.insert(std::string(m) + "." + t);
    for (const char* m : {"precision", "recall", "f1"})
      keys.insert(std::string("directed.") + m + "." + t);
  }
  for (const char* m : {"mean_error_mm", "median_error_mm"})
    for (const char* d : {"pred_to_true", "true_to_pred"}) keys.insert(std::string(m) + "." + d);
  keys.insert("strand_consistency");
  keys.insert("true_length_covered");
  for (const char* c : {"pred_strands", "true_strands", "pred_points", "true_points"})
    keys.insert(std::string("counts.") + c);
  return keys;
}

// What strands adds beyond docs/formats.md (documented in strand_metrics.h).
std::set<std::string> ExtraStrandKeys() {
  return {"length_mm.pred_mean", "length_mm.pred_median", "length_mm.pred_total",
          "length_mm.true_mean", "length_mm.true_median", "length_mm.true_total"};
}

struct Fixture {
  ScratchDir scratch;
  fs::path capture = scratch / "capture";
  fs::path truth_file = scratch / "truth_copy.hair";
  Fixture() {
    testing::WriteTestCapture(capture);
    WriteHair(truth_file, testing::TestTruthStrands());
  }
  // A reconstruction folder: summary.json, optionally guides and 2D outputs.
  fs::path Recon(const std::string& name, const std::string& capture_id, bool guides) {
    const fs::path dir = scratch / name;
    fs::create_directories(dir);
    WriteJsonFile(dir / "summary.json", Json{{"capture_id", capture_id}});
    if (guides) WriteHair(dir / "guides.hair", testing::TestTruthStrands());
    return dir;
  }
};

TEST(Evaluate, StrandsFileGivesExactlyTheDesignKeysAndTheNullModelBeside) {
  Fixture f;
  const EvaluationResult r = EvaluateStrandsFile(f.capture, f.truth_file, 1.0, {});
  const Json& j = r.json;
  EXPECT_EQ(j["format"], "hairlab.evaluation");
  EXPECT_EQ(j["capture_id"], "test-capture");
  std::set<std::string> keys, null_keys;
  Leaves(j["strands"], "", &keys);
  Leaves(j["null_model"], "", &null_keys);
  std::set<std::string> expected = DesignStrandKeys();
  for (const auto& k : ExtraStrandKeys()) expected.insert(k);
  EXPECT_EQ(keys, expected);
  EXPECT_EQ(null_keys, expected);
  EXPECT_FALSE(j.contains("sensors"));
  EXPECT_FALSE(j.contains("alignment"));
  // The truth against itself.
  for (const char* t : {"2mm_20deg", "3mm_30deg", "4mm_40deg", "4mm_90deg"}) {
    EXPECT_NEAR(j["strands"]["precision"][t].get<double>(), 1, 1e-9) << t;
    EXPECT_NEAR(j["strands"]["recall_visible"][t].get<double>(), 1, 1e-9) << t;
  }
  EXPECT_EQ(j["strands"]["counts"]["true_strands"], 13);
  EXPECT_EQ(j["strands"]["counts"]["true_points"], 13 * 141);
  EXPECT_EQ(j["details"]["visible_true_points"], 13 * 141);
  // The null model: as many strands as the prediction, vertical on the wall,
  // so on this wall of straight vertical hair it scores high precision too.
  EXPECT_EQ(j["null_model"]["counts"]["pred_strands"].get<int64_t>(),
            j["details"]["null_model"]["strands_built"].get<int64_t>());
  EXPECT_GE(j["details"]["null_model"]["strands_built"].get<int64_t>(), 10);
  EXPECT_GT(j["null_model"]["precision"]["4mm_90deg"].get<double>(), 0.5);
  EXPECT_LT(j["null_model"]["strand_consistency"].get<double>(), 1.0);
  // The table lists every metric with the null model beside.
  EXPECT_NE(r.table.find("precision.3mm_30deg"), std::string::npos);
  EXPECT_NE(r.table.find("null model"), std::string::npos);
}

TEST(Evaluate, UnitsScaleTheStrandFile) {
  Fixture f;
  HairWriteOptions mm;
  mm.metres_per_unit = 0.001;
  const fs::path in_mm = f.scratch / "truth_mm.hair";
  WriteHair(in_mm, testing::TestTruthStrands(), mm);  // a file in mm
  EvaluateOptions o;
  o.null_model.enabled = false;
  const Json j = EvaluateStrandsFile(f.capture, in_mm, 0.001, o).json;
  EXPECT_NEAR(j["strands"]["precision"]["2mm_20deg"].get<double>(), 1, 1e-9);
  EXPECT_FALSE(j.contains("null_model"));
  // Read as centimetres, the same file lies 10 times too far out: nothing matches.
  const Json wrong = EvaluateStrandsFile(f.capture, in_mm, 0.01, o).json;
  EXPECT_NEAR(wrong["strands"]["precision"]["4mm_90deg"].get<double>(), 0, 1e-9);
}

TEST(Evaluate, ReconstructionFolderScoresSensorsAndAlignment) {
  Fixture f;
  const fs::path recon = f.Recon("recon", "test-capture", /*guides=*/true);
  // back: an orientation map 10 degrees off and the true mask; side: nothing.
  const TruthSensorImages t =
      ReadTruthSensor(f.capture / "truth", testing::TestSensor("back", 0.0));
  cv::Mat orientation = t.orientation.clone();
  for (int y = 0; y < orientation.rows; ++y)
    for (int x = 0; x < orientation.cols; ++x)
      if (std::isfinite(orientation.at<float>(y, x)))
        orientation.at<float>(y, x) += static_cast<float>(10 * std::numbers::pi / 180);
  WriteExr(recon / "back" / "orientation.exr", orientation);
  WritePng(recon / "back" / "mask.png", t.hair_mask);
  Strands2D s2;
  s2.sensor = "back";
  s2.image_width = 160;
  s2.image_height = 128;
  WriteStrands2D(recon / "back" / "strands2d.json", s2);
  // rig.json: side off by 3 mm.
  RigPoses rig = ReadRigPoses(f.capture / "truth" / "rig.json");
  rig.sensors["side"].world_from_depth.translation += Eigen::Vector3d(0, 0.003, 0);
  WriteRigPoses(recon / "rig.json", rig);

  EvaluateOptions o;
  o.null_model.enabled = false;
  const EvaluationResult r = EvaluateReconstruction(f.capture, recon, o);
  const Json& j = r.json;
  EXPECT_NEAR(j["strands"]["f1"]["2mm_20deg"].get<double>(), 1, 1e-9);
  ASSERT_TRUE(j.contains("sensors"));
  EXPECT_FALSE(j["sensors"].contains("side"));
  const Json& back = j["sensors"]["back"];
  std::set<std::string> keys;
  Leaves(back, "", &keys);
  EXPECT_EQ(keys, (std::set<std::string>{"orientation_error_deg.mean", "orientation_error_deg.median",
                                         "orientation_error_deg.share_below_10", "mask_iou",
                                         "strands2d_on_hair_share", "connections",
                                         "connection_correct_share"}));
  EXPECT_NEAR(back["orientation_error_deg"]["mean"].get<double>(), 10, 1e-3);
  EXPECT_NEAR(back["mask_iou"].get<double>(), 1, 1e-12);
  EXPECT_EQ(back["connections"], 0);
  EXPECT_TRUE(back["connection_correct_share"].is_null());
  EXPECT_TRUE(back["strands2d_on_hair_share"].is_null());
  ASSERT_TRUE(j.contains("alignment"));
  EXPECT_FALSE(j["alignment"].contains("back"));  // the reference
  EXPECT_NEAR(j["alignment"]["side"]["translation_error_mm"].get<double>(), 3, 1e-6);
  EXPECT_NEAR(j["alignment"]["side"]["rotation_error_deg"].get<double>(), 0, 1e-6);
  EXPECT_NE(r.table.find("side.translation_error_mm"), std::string::npos);
}

TEST(Evaluate, NullModelTakesTheReconstructionsRegistration) {
  Fixture f;
  // The capture's written calibration puts the side sensor 5 mm off its
  // true pose; the reconstruction's rig.json has the true one (as ICP would).
  Json info = ReadJsonFile(f.capture / "capture.json");
  for (Json& s : info["sensors"])
    if (s["name"] == "side") {
      // Sideways, half the strands' spacing: the baseline's strands run along gravity.
      const double x = s["world_from_depth"]["translation_m"][0].get<double>();
      s["world_from_depth"]["translation_m"][0] = x + 0.005;
    }
  WriteJsonFile(f.capture / "capture.json", info);
  const fs::path recon = f.Recon("recon", "test-capture", /*guides=*/true);
  WriteRigPoses(recon / "rig.json", ReadRigPoses(f.capture / "truth" / "rig.json"));
  EvaluateOptions o;
  o.sensors = false;
  o.alignment = false;
  const Json by_recon = EvaluateReconstruction(f.capture, recon, o).json;
  o.null_model.registration = "capture";
  const Json by_capture = EvaluateReconstruction(f.capture, recon, o).json;
  EXPECT_EQ(by_recon["details"]["null_model"]["registration"], "recon");
  EXPECT_EQ(by_capture["details"]["null_model"]["registration"], "capture");
  // The side view's baseline strands land 5 mm off the truth with the
  // capture's calibration and on it with the reconstruction's.
  const double p_recon = by_recon["null_model"]["precision"]["2mm_20deg"].get<double>();
  const double p_capture = by_capture["null_model"]["precision"]["2mm_20deg"].get<double>();
  EXPECT_GT(p_recon, p_capture + 0.03);  // 0.454 against 0.396
  // The prediction's block does not depend on it.
  EXPECT_EQ(by_recon["strands"], by_capture["strands"]);
  o.null_model.registration = "truth";
  EXPECT_THROW(EvaluateReconstruction(f.capture, recon, o), Error);
}

TEST(Evaluate, TwoDOnlyReconstructionHasNoStrandsBlock) {
  Fixture f;
  const fs::path recon = f.Recon("recon2d", "test-capture", /*guides=*/false);
  const TruthSensorImages t =
      ReadTruthSensor(f.capture / "truth", testing::TestSensor("side", 0.05));
  WritePng(recon / "side" / "mask.png", t.hair_mask);
  const Json j = EvaluateReconstruction(f.capture, recon, {}).json;
  EXPECT_FALSE(j.contains("strands"));
  EXPECT_FALSE(j.contains("null_model"));
  EXPECT_NEAR(j["sensors"]["side"]["mask_iou"].get<double>(), 1, 1e-12);
  EXPECT_TRUE(j["sensors"]["side"]["orientation_error_deg"]["mean"].is_null());
}

TEST(Evaluate, ReconstructionOfAnotherCaptureIsRefused) {
  Fixture f;
  const fs::path recon = f.Recon("other", "another-capture", /*guides=*/true);
  try {
    EvaluateReconstruction(f.capture, recon, {});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("another-capture"), std::string::npos) << what;
    EXPECT_NE(what.find("test-capture"), std::string::npos) << what;
  }
  // A folder without summary.json is not a reconstruction.
  fs::create_directories(f.scratch / "empty");
  EXPECT_THROW(EvaluateReconstruction(f.capture, f.scratch / "empty", {}), Error);
}

TEST(Evaluate, PerPointErrorsLeaveTheJsonAsItIsAndCoverEveryGuidePoint) {
  Fixture f;
  const fs::path recon = f.Recon("recon", "test-capture", /*guides=*/true);
  HairModel guides = ReadHair(recon / "guides.hair");
  for (auto& p : guides.points) p.x() += 0.0015f;  // 1.5 mm off the truth
  WriteHair(recon / "guides.hair", guides);
  const Json without = EvaluateReconstruction(f.capture, recon, {}).json;
  const fs::path errors = f.scratch / "errors.ply";
  const Json with = EvaluateReconstruction(f.capture, recon, {}, errors).json;
  EXPECT_EQ(without.dump(), with.dump());
  const PointErrors e = ReadPointErrors(errors);
  ASSERT_EQ(e.points.NumPoints(), guides.NumPoints());
  EXPECT_EQ(e.points.points, guides.points);
  double mean = 0;
  for (float v : e.error_mm) mean += v / e.error_mm.size();
  EXPECT_NEAR(mean, with["strands"]["mean_error_mm"]["pred_to_true"].get<double>(), 0.1);
  // Nothing to write errors for: a clear error, no file.
  const fs::path recon2d = f.Recon("recon2d", "test-capture", /*guides=*/false);
  EXPECT_ERROR_HAS(EvaluateReconstruction(f.capture, recon2d, {}, f.scratch / "e2.ply"),
                   "no guides to write errors for");
  EXPECT_FALSE(fs::exists(f.scratch / "e2.ply"));
}

TEST(Evaluate, EmptyTruthIsAnError) {
  Fixture f;
  TruthStrands empty;
  WriteTruthStrands(f.capture / "truth", empty);
  try {
    EvaluateStrandsFile(f.capture, f.truth_file, 1.0, {});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no strands"), std::string::npos) << e.what();
  }
}

TEST(Evaluate, CommandWritesTheJson) {
  const fs::path bin = hairlab::testing::HairlabBinary();
  std::string out;
  if (!fs::exists(bin) || hairlab::testing::RunHairlab("evaluate --help", &out) != 0)
    GTEST_SKIP() << "the hairlab executable with `evaluate` is not built (" << bin << ")";
  Fixture f;
  const fs::path json = f.scratch / "eval.json";
  const std::string args = "evaluate --truth " + f.capture.string() + " --strands " +
                           f.truth_file.string() + " --json " + json.string() +
                           " --set null_model.seed=3 --quiet";
  ASSERT_EQ(hairlab::testing::RunHairlab(args, &out), 0) << out;
  EXPECT_NE(out.find("precision.3mm_30deg"), std::string::npos) << out;
  const Json j = ReadJsonFile(json);
  EXPECT_NEAR(j["strands"]["recall"]["3mm_30deg"].get<double>(), 1, 1e-9);
  EXPECT_EQ(j["details"]["null_model"]["seed"], 3);
  const fs::path recon = f.Recon("other", "another-capture", true);
  EXPECT_EQ(hairlab::testing::RunHairlab(
                "evaluate --truth " + f.capture.string() + " --recon " + recon.string(), &out),
            1)
      << out;
  EXPECT_NE(out.find("another-capture"), std::string::npos) << out;
}

}  // namespace
}  // namespace hairlab
