#include "core/options.h"

#include <gtest/gtest.h>

#include "core/fs.h"
#include "core/log.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

struct InnerOptions {
  double a = 5.0;  // the paper's a
  int count = 3;
  bool enabled = true;
  std::string mode = "fast";
  template <class V>
  void Fields(V& v) {
    v("a", a, "slope coefficient");
    v("count", count);
    v("enabled", enabled);
    v("mode", mode);
  }
  void Check() const {
    CheckRange("count", count, 1, 100);
    if (mode != "fast" && mode != "exact") Fail("mode must be fast or exact, got '", mode, "'");
  }
};

struct Point {
  double x = 0, y = 0;
  template <class V>
  void Fields(V& v) {
    v("x", x);
    v("y", y);
  }
};

struct OuterOptions {
  InnerOptions connect3d;
  InnerOptions flattened;  // listed at the top level by its Fields()
  std::vector<double> weights{1.0, 2.0};
  std::array<double, 3> translation_m{0, 0, 0};
  std::vector<Point> points;
  uint32_t seed = 7;
  template <class V>
  void Fields(V& v) {
    v("connect3d", connect3d);
    v("weights", weights);
    v("translation_m", translation_m);
    v("points", points);
    v("seed", seed);
  }
};

TEST(Options, RoundTripThroughJson) {
  OuterOptions o;
  o.connect3d.a = 2.5;
  o.points = {{1, 2}, {3, 4}};
  const Json j = OptionsToJson(o);
  EXPECT_EQ(j["connect3d"]["a"], 2.5);
  OuterOptions back;
  OptionsFromJson(j, &back, "test");
  EXPECT_EQ(OptionsToJson(back), j);
  EXPECT_EQ(back.points.size(), 2u);
  EXPECT_EQ(back.points[1].y, 4);
}

TEST(Options, PartialJsonKeepsDefaults) {
  OuterOptions o;
  OptionsFromJson(ParseJson(R"({"connect3d": {"count": 9}})", "t"), &o, "t");
  EXPECT_EQ(o.connect3d.count, 9);
  EXPECT_EQ(o.connect3d.a, 5.0);
}

TEST(Options, UnknownKeyListsClosestValidKeys) {
  OuterOptions o;
  try {
    OptionsFromJson(ParseJson(R"({"connect3d": {"cuont": 9}})", "t"), &o, "study.json");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("study.json"), std::string::npos) << m;
    EXPECT_NE(m.find("connect3d.cuont"), std::string::npos) << m;
    // "count" is the closest and comes first.
    EXPECT_LT(m.find("count"), m.find("enabled")) << m;
  }
}

TEST(Options, WrongTypesAreErrors) {
  OuterOptions o;
  EXPECT_THROW(OptionsFromJson(ParseJson(R"({"connect3d": {"count": 2.5}})", "t"), &o, "t"), Error);
  EXPECT_THROW(OptionsFromJson(ParseJson(R"({"connect3d": {"count": "x"}})", "t"), &o, "t"), Error);
  EXPECT_THROW(OptionsFromJson(ParseJson(R"({"connect3d": {"a": null}})", "t"), &o, "t"), Error);
  EXPECT_THROW(OptionsFromJson(ParseJson(R"({"connect3d": 3})", "t"), &o, "t"), Error);
  EXPECT_THROW(OptionsFromJson(ParseJson(R"({"translation_m": [1, 2]})", "t"), &o, "t"), Error);
  EXPECT_THROW(OptionsFromJson(ParseJson(R"({"seed": -1})", "t"), &o, "t"), Error);
  EXPECT_THROW(OptionsFromJson(ParseJson(R"({"seed": 99999999999})", "t"), &o, "t"), Error);
  // An integral float is accepted for an integer option.
  OptionsFromJson(ParseJson(R"({"connect3d": {"count": 4.0}})", "t"), &o, "t");
  EXPECT_EQ(o.connect3d.count, 4);
}

TEST(Options, DottedSet) {
  OuterOptions o;
  SetOption(&o, "connect3d.a=40");
  SetOption(&o, "connect3d.enabled=false");
  SetOption(&o, "connect3d.mode=exact");
  SetOption(&o, "weights=[0.5, 0.25, 1]");
  EXPECT_EQ(o.connect3d.a, 40.0);
  EXPECT_FALSE(o.connect3d.enabled);
  EXPECT_EQ(o.connect3d.mode, "exact");
  EXPECT_EQ(o.weights.size(), 3u);
  EXPECT_THROW(SetOption(&o, "connect3d.b=1"), Error);
  EXPECT_THROW(SetOption(&o, "connect3d.a.x=1"), Error);
  EXPECT_THROW(SetOption(&o, "connect3d.a=abc"), Error);
  EXPECT_THROW(SetOption(&o, "noequals"), Error);
  EXPECT_THROW(SetOption(&o, "=3"), Error);
  try {
    SetOption(&o, "conect3d.a=1");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("connect3d"), std::string::npos);
  }
}

// A --set value beyond a double ("7e600", an input of the options fuzzer,
// tests/fuzz/) is a plain string: a numeric option refuses it by name, a
// string option takes it.
TEST(Options, SetValueBeyondADoubleIsAString) {
  EXPECT_EQ(ParseSetValue("7e600"), Json("7e600"));
  EXPECT_EQ(ParseSetValue("-1e309"), Json("-1e309"));
  EXPECT_EQ(ParseSetValue("1e308"), Json(1e308));
  OuterOptions o;
  try {
    SetOption(&o, "connect3d.a=7e600");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("option 'connect3d.a' expects a number, got a string"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(SetOption(&o, "connect3d.count=1e400"), Error);
  SetOption(&o, "connect3d.mode=7e600");
  EXPECT_EQ(o.connect3d.mode, "7e600");
  // Not UTF-8 (an options fuzzer input): the type error still names the option.
  EXPECT_THROW(SetOption(&o, "connect3d.count=2\xff\xff"), Error);
}

TEST(Options, CheckPrefixesThePath) {
  OuterOptions o;
  o.connect3d.count = 0;
  try {
    CheckOptions(o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "option 'connect3d': count must be in [1, 100], got 0");
  }
}

TEST(Options, ResolveAppliesFilesThenSets) {
  testing::ScratchDir dir;
  AtomicWriteFile(dir / "c.json", R"({"connect3d": {"a": 1, "count": 5}})");
  OuterOptions o;
  ResolveOptions(&o, {(dir / "c.json").string()}, {"connect3d.a=2"});
  EXPECT_EQ(o.connect3d.a, 2.0);
  EXPECT_EQ(o.connect3d.count, 5);
  AtomicWriteFile(dir / "bad.json", R"({"connect3d": {"count": 500}})");
  EXPECT_THROW(ResolveOptions(&o, {(dir / "bad.json").string()}, {}), Error);
  AtomicWriteFile(dir / "broken.json", "{\n  \"connect3d\": {\"a\": 1,,}\n}");
  try {
    ResolveOptions(&o, {(dir / "broken.json").string()}, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("broken.json:2:"), std::string::npos) << e.what();
  }
}

struct MovedOptions {
  InnerOptions inner;
  InnerOptions moved;  // was outer.old
  std::vector<double> weights{1.0};
  static constexpr RenamedOption kRenamedOptions[] = {{"inner.old", "moved"}};
  template <class V>
  void Fields(V& v) {
    v("inner", inner);
    v("moved", moved);
    v("weights", weights);
  }
};

TEST(Options, RenamedPathsKeepWorkingWithAWarning) {
  testing::ScratchDir dir;
  const auto log = dir / "log.txt";
  SetLogFile(log);
  MovedOptions o;
  OptionsFromJson(Json::parse(R"({"inner": {"old": {"a": 2, "count": 4}, "a": 3}})"), &o, "c.json");
  EXPECT_EQ(o.moved.a, 2.0);
  EXPECT_EQ(o.moved.count, 4);
  EXPECT_EQ(o.inner.a, 3.0);
  SetOption(&o, "inner.old.a=7");
  EXPECT_EQ(o.moved.a, 7.0);
  SetOption(&o, "moved.count=9");  // the new path, no warning
  EXPECT_EQ(o.moved.count, 9);
  SetLogFile("");
  const std::string text = ReadFileBytes(log);
  EXPECT_NE(text.find("c.json: option 'inner.old' is deprecated; use 'moved'"), std::string::npos)
      << text;
  EXPECT_NE(text.find("option 'inner.old.a' is deprecated; use 'moved.a'"), std::string::npos)
      << text;
  EXPECT_EQ(text.find("moved.count"), std::string::npos) << text;
  // The old and the new path together are refused.
  try {
    OptionsFromJson(Json::parse(R"({"inner": {"old": {"a": 2}}, "moved": {"a": 1}})"), &o, "both.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("both.json: options 'inner.old' (deprecated) and 'moved'"),
              std::string::npos)
        << e.what();
  }
  // A misspelled path is still an unknown key.
  EXPECT_THROW(SetOption(&o, "inner.olde.a=1"), Error);
}

TEST(Options, DescribeListsLeaves) {
  OuterOptions o;
  const auto rows = DescribeOptions(o);
  ASSERT_FALSE(rows.empty());
  EXPECT_EQ(rows[0][0], "connect3d.a");
  EXPECT_EQ(rows[0][1], "5.0");
  EXPECT_EQ(rows[0][2], "slope coefficient");
}

TEST(Options, ClosestNames) {
  const auto names = ClosestNames("cone_angle", {"a", "cone_angle_deg", "b", "angle_test_deg"});
  EXPECT_EQ(names.front(), "cone_angle_deg");
}

}  // namespace
}  // namespace hairlab
