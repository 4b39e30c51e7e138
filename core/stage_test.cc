// Tests of the typed stage summaries: JSON keys, reports, summing over sensors.
#include "core/stage.h"

#include <gtest/gtest.h>

#include "core/math.h"

namespace hairlab {
namespace {

struct FakeSummary : Summary<FakeSummary> {
  FakeSummary() : Summary("fake") {}
  int64_t points = 0;
  double threshold_mm = 0;
  double error_deg = 0;
  template <class V>
  void Fields(V& v) {
    v("points", points, "points kept");
    v("threshold_mm", threshold_mm, "threshold used", Combine::kMax);
    v("error_deg", error_deg, "smallest error", Combine::kMin);
  }
};

struct OtherSummary : Summary<OtherSummary> {
  OtherSummary() : Summary("other") {}
  double length_px = 0;
  template <class V>
  void Fields(V& v) {
    v("length_px", length_px, "total length");
  }
};

struct Group {
  FakeSummary fake;
  OtherSummary other;
  template <class V>
  void Fields(V& v) {
    v("fake", fake);
    v("other", other);
  }
};

FakeSummary Fake(int64_t points, double threshold, double error, double seconds) {
  FakeSummary s;
  s.points = points;
  s.threshold_mm = threshold;
  s.error_deg = error;
  s.seconds = seconds;
  return s;
}

TEST(StageSummary, JsonHoldsEnabledSecondsAndEveryFieldInDeclarationOrder) {
  const Json j = Fake(12, 1.5, 0.25, 0.5).ToJson();
  std::vector<std::string> keys;
  for (auto it = j.begin(); it != j.end(); ++it) keys.push_back(it.key());
  EXPECT_EQ(keys, (std::vector<std::string>{"enabled", "seconds", "points", "threshold_mm", "error_deg"}));
  EXPECT_EQ(j["points"], 12);
  EXPECT_TRUE(j["points"].is_number_integer());
  EXPECT_EQ(j["threshold_mm"], 1.5);
  EXPECT_EQ(j["seconds"], 0.5);
  EXPECT_EQ(j["enabled"], true);
}

TEST(StageSummary, NonFiniteFieldsAreNullInJson) {
  FakeSummary s = Fake(1, std::numeric_limits<double>::quiet_NaN(), 0, 0);
  EXPECT_TRUE(s.ToJson()["threshold_mm"].is_null());
}

TEST(StageSummary, BriefReportListsFieldsAndSaysOffWhenDisabled) {
  FakeSummary s = Fake(12, 1.5, 0.25, 0.1234);
  EXPECT_EQ(s.BriefReport(), "fake: 0.123 s, points=12, threshold_mm=1.5, error_deg=0.25");
  s.enabled = false;
  EXPECT_EQ(s.BriefReport(), "fake: off");
}

TEST(StageSummary, FullReportGivesOneLinePerFieldWithItsDoc) {
  const std::string r = Fake(12, 1.5, 0.25, 0.1234).FullReport();
  EXPECT_EQ(r.substr(0, r.find('\n')), "fake: 0.123 s");
  EXPECT_NE(r.find("  points = 12"), std::string::npos);
  EXPECT_NE(r.find("points kept"), std::string::npos);
  EXPECT_NE(r.find("threshold used"), std::string::npos);
  EXPECT_EQ(std::count(r.begin(), r.end(), '\n'), 4);
}

TEST(StageSummary, SummingOverSensorsAddsCountsAndKeepsExtremesWhereDeclared) {
  const FakeSummary total = SumSummaries<FakeSummary>(
      {Fake(10, 2.0, 0.5, 1.0), Fake(5, 3.0, 0.75, 2.0), Fake(1, 1.0, 0.25, 0.5)});
  EXPECT_EQ(total.name, "fake");
  EXPECT_EQ(total.points, 16);
  EXPECT_EQ(total.threshold_mm, 3.0);
  EXPECT_EQ(total.error_deg, 0.25);
  EXPECT_EQ(total.seconds, 3.5);
  FakeSummary plus = Fake(1, 1, 1, 1);
  plus += Fake(2, 5, 0.5, 1);
  EXPECT_EQ(plus.points, 3);
  EXPECT_EQ(plus.threshold_mm, 5);
  EXPECT_EQ(plus.error_deg, 0.5);
}

TEST(StageSummary, SummingASkippedStageWithARunOneIsEnabled) {
  FakeSummary off = Fake(0, 0, 0, 0);
  off.enabled = false;
  AddSummary(&off, Fake(3, 0, 0, 0));
  EXPECT_TRUE(off.enabled);
  EXPECT_EQ(off.points, 3);
}

TEST(StageSummary, GroupsGiveNestedJsonOneReportLinePerStageAndSumAtOnce) {
  Group a, b;
  a.fake = Fake(10, 2, 1, 0.25);
  a.other.length_px = 7.5;
  b.fake = Fake(4, 6, 2, 0.5);
  b.other.length_px = 2.5;
  const Json j = SummaryJson(a);
  EXPECT_EQ(j["fake"]["points"], 10);
  EXPECT_EQ(j["other"]["length_px"], 7.5);
  EXPECT_EQ(j["other"]["enabled"], true);
  std::vector<std::string> lines;
  AppendReports(a, &lines, "kinect0 ");
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[1], "kinect0 other: 0.000 s, length_px=7.5");
  const Group total = SumSummaries<Group>({a, b});
  EXPECT_EQ(total.fake.points, 14);
  EXPECT_EQ(total.fake.threshold_mm, 6);
  EXPECT_EQ(total.other.length_px, 10);
  EXPECT_EQ(total.fake.seconds, 0.75);
}

TEST(StageSummary, ABareSummaryReportsItsNameAndSeconds) {
  StageSummary s;
  s.name = "calibrate";
  s.seconds = 0.5;
  EXPECT_EQ(s.BriefReport(), "calibrate: 0.500 s");
  EXPECT_EQ(s.ToJson(), Json({{"enabled", true}, {"seconds", 0.5}}));
}

TEST(Math, MedianAveragesTheMiddlePairAndMedianHighPicksAValue) {
  EXPECT_EQ(Median(std::vector<double>{3, 1, 2}), 2);
  EXPECT_EQ(Median(std::vector<float>{4, 1, 3, 2}), 2.5);
  EXPECT_TRUE(std::isnan(Median(std::vector<double>{})));
  EXPECT_EQ(MedianHigh(std::vector<float>{4, 1, 3, 2}), 3.0f);
  EXPECT_EQ(MedianHigh(std::vector<int>{5}), 5);
}

TEST(Math, DegreesAndRadiansRoundTrip) {
  EXPECT_DOUBLE_EQ(Radians(180), M_PI);
  EXPECT_DOUBLE_EQ(Degrees(M_PI / 2), 90);
  EXPECT_DOUBLE_EQ(Degrees(Radians(37.5)), 37.5);
  EXPECT_EQ(Radians(20.0), 20.0 * M_PI / 180.0);
}

}  // namespace
}  // namespace hairlab
