#include "recon/connect3d.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/error.h"

namespace hairlab {
namespace {

// A straight strand of n points, root first, from `root` along `dir` at 2 mm.
Strand3D Line(Eigen::Vector3f root, Eigen::Vector3f dir, int n = 10) {
  Strand3D s;
  for (int k = 0; k < n; ++k) s.points.push_back(root + dir.normalized() * (0.002f * k));
  return s;
}

const Eigen::Vector3f kDown(0, -1, 0);

// A target ending (tail) at `tail`, running down along `dir`.
Strand3D EndingAt(Eigen::Vector3f tail, Eigen::Vector3f dir, int n = 10) {
  return Line(tail - dir.normalized() * (0.002f * (n - 1)), dir, n);
}

TEST(Connect3D, EndSlopeAndCurvature) {
  const Strand3D s = Line({0, 0, 0}, kDown);
  const StrandEnd h = HeadEnd(s.points, 4), t = TailEnd(s.points, 4);
  EXPECT_NEAR((h.tangent - kDown).norm(), 0, 1e-6);
  EXPECT_NEAR((t.tangent - kDown).norm(), 0, 1e-6);
  EXPECT_NEAR(h.curvature, 0, 1e-9);
  // A circle of radius 0.05 m has curvature 20 / m.
  Strand3D c;
  for (int k = 0; k < 10; ++k)
    c.points.emplace_back(0.05f * std::cos(0.04f * k), 0.05f * std::sin(0.04f * k), 0);
  EXPECT_NEAR(HeadEnd(c.points, 4).curvature, 20.0, 0.1);
}

TEST(Connect3D, ConeAcceptsInsideFifteenDegreesRejectsOutside) {
  Connect3DOptions o;
  const StrandEnd head = HeadEnd(Line({0, 0, 0}, kDown).points, o.end_points);
  auto at_angle = [](double deg) {
    const double a = deg * M_PI / 180;
    return Eigen::Vector3f(0.02f * std::sin(a), 0.02f * std::cos(a), 0);
  };
  EXPECT_TRUE(InCone(head, at_angle(0), o));
  EXPECT_TRUE(InCone(head, at_angle(10), o));
  EXPECT_TRUE(InCone(head, at_angle(14.5), o));
  EXPECT_FALSE(InCone(head, at_angle(15.5), o));
  EXPECT_FALSE(InCone(head, at_angle(25), o));
  EXPECT_FALSE(InCone(head, -at_angle(0), o));  // behind the head
  // Widening the angle test alone does not widen the cone, and vice versa.
  o.angle_test_deg = 30;
  EXPECT_FALSE(InCone(head, at_angle(20), o));
  o.cone_angle_deg = 60;
  EXPECT_TRUE(InCone(head, at_angle(20), o));
}

TEST(Connect3D, WeightFollowsThePaperFormula) {
  Connect3DOptions o;
  const StrandEnd head = HeadEnd(Line({0, 0, 0}, kDown).points, o.end_points);
  const StrandEnd tail = TailEnd(EndingAt({0, 0.01f, 0}, kDown).points, o.end_points);
  // Same slope and curvature: dS = dK = 0, d = 10 mm.
  const double w = ConnectionWeight(head, tail, o);
  EXPECT_NEAR(w, 5 / 0.01 + 40 / (10 + 0.1) + 0.5 / 0.1, 1e-3);
}

TEST(Connect3D, LongConnectionPicksTheHighestWeight) {
  Connect3DOptions o;
  o.short_enabled = false;
  o.bridge_step_m = 0;  // the joined strand is the two pieces' points
  Strands3D s;
  s.push_back(Line({0, 0, 0}, kDown));  // reference
  // Candidate 1: in the cone, 20 mm up, tilted 25 degrees.
  s.push_back(EndingAt({0.002f, 0.02f, 0}, Eigen::Vector3f(0.47f, -1, 0)));
  // Candidate 2: in the cone, 20 mm up, parallel: higher slope term.
  s.push_back(EndingAt({-0.002f, 0.02f, 0}, kDown));
  // Not a candidate: outside the cone.
  s.push_back(EndingAt({0.015f, 0.01f, 0}, kDown));
  Connect3DSummary sum;
  const Strands3D out = Connect3D(s, o, &sum);
  EXPECT_EQ(sum.long_connections, 1);
  ASSERT_EQ(out.size(), 3u);
  bool found = false;
  for (const auto& st : out) {
    if (st.points.size() != 20) continue;
    found = true;
    EXPECT_NEAR(st.points.front().x(), -0.002f, 1e-6);  // candidate 2 was chosen
    EXPECT_NEAR(st.points.back().y(), -0.018f, 1e-6);   // the reference's tip
  }
  EXPECT_TRUE(found);
}

// A gap of 40 mm between a target (above) and a reference (below), both
// running down; observed hair lies 8 mm beside the gap's middle (its ends
// outside the reference's cone), either along the chord or across it.
Strands3D GapWithHairBetween(const Eigen::Vector3f& between_dir) {
  Strands3D s;
  s.push_back(Line({0, 0, 0}, kDown));                // reference: head at the origin
  s.push_back(EndingAt({0, 0.04f, 0}, kDown));        // target: tail 40 mm above
  const Eigen::Vector3f centre(0.008f, 0.02f, 0);
  s.push_back(Line(centre - between_dir.normalized() * 0.014f, between_dir, 15));
  return s;
}

TEST(Connect3D, SupportCheckRefusesABridgeAcrossHairThatRunsAnotherWay) {
  Connect3DOptions o;
  o.bridge_step_m = 0;
  o.support_radius_m = 0.01;
  Connect3DSummary along_sum, across_sum, off_sum;
  // Along the chord: the bridge is supported and made.
  Connect3D(GapWithHairBetween(kDown), o, &along_sum);
  EXPECT_EQ(along_sum.long_connections, 1);
  EXPECT_EQ(along_sum.long_refused, 0);
  // Across it (60 degrees off): refused.
  Connect3D(GapWithHairBetween(Eigen::Vector3f(0.87f, -0.5f, 0)), o, &across_sum);
  EXPECT_EQ(across_sum.long_connections, 0);
  EXPECT_EQ(across_sum.long_refused, 1);
  // The check off: the paper's connection, whatever lies between.
  o.support_radius_m = 0;
  Connect3D(GapWithHairBetween(Eigen::Vector3f(0.87f, -0.5f, 0)), o, &off_sum);
  EXPECT_EQ(off_sum.long_connections, 1);
  // Absurd values are refused.
  Connect3DOptions bad;
  bad.support_max_contradiction = 1.5;
  EXPECT_THROW(bad.Check(), Error);
  bad = Connect3DOptions();
  bad.support_step_m = 0;
  EXPECT_THROW(bad.Check(), Error);
}

TEST(Connect3D, SupportCheckLetsABridgeThroughUnobservedSpace) {
  Connect3DOptions o;
  o.bridge_step_m = 0;
  o.support_radius_m = 0.002;
  Strands3D s{Line({0, 0, 0}, kDown), EndingAt({0, 0.04f, 0}, kDown),
              Line({0.02f, 0.03f, 0}, Eigen::Vector3f(1, 0, 0))};  // 20 mm away: unseen
  Connect3DSummary sum;
  Connect3D(s, o, &sum);
  EXPECT_EQ(sum.long_connections, 1);
  EXPECT_EQ(sum.long_refused, 0);
}

TEST(Connect3D, ShortDistanceCases) {
  Connect3DOptions o;
  o.short_enabled = true;
  o.long_enabled = false;
  struct Case {
    Eigen::Vector3f tail;
    ShortCase kind;
    size_t joined_size;
  };
  const std::vector<Case> cases{
      {{0.0005f, -0.002f, 0}, ShortCase::kOverlapped, 20 - 6},  // passed each other
      {{0.003f, 0.001f, 0}, ShortCase::kMissed, 20 - 3},         // beside, off line
      {{0, 0.002f, 0}, ShortCase::kRegular, 20},                 // in line, separated
  };
  for (const Case& c : cases) {
    Strands3D s{EndingAt(c.tail, kDown), Line({0, 0, 0}, kDown)};
    EXPECT_EQ(ClassifyShort(TailEnd(s[0].points, o.end_points), HeadEnd(s[1].points, o.end_points), o),
              c.kind);
    Connect3DSummary sum;
    const Strands3D out = Connect3D(s, o, &sum);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].points.size(), c.joined_size);
    EXPECT_EQ(sum.overlapped + sum.missed + sum.regular, 1);
  }
}

TEST(Connect3D, NearestTailWinsAndEachEndIsUsedOnce) {
  Connect3DOptions o;
  o.short_enabled = true;
  o.long_enabled = false;
  // Two targets end near one reference head; the nearer one is joined.
  Strands3D s{EndingAt({0.001f, 0.003f, 0}, kDown), EndingAt({0, 0.002f, 0}, kDown),
              Line({0, 0, 0}, kDown)};
  Connect3DSummary sum;
  const Strands3D out = Connect3D(s, o, &sum);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(sum.regular + sum.missed + sum.overlapped, 1);
  for (const auto& st : out)
    if (st.points.size() > 10) {
      EXPECT_NEAR(st.points.front().x(), 0.0f, 1e-6);
    }
  o.a = -1;
  EXPECT_THROW(o.Check(), Error);
}

TEST(Connect3D, LongBridgesFollowTheEndTangents) {
  // Two pieces of one strand on a circle of radius 10 cm (hair over a
  // head), a 20 degree gap between them: the straight chord across the gap
  // runs 1.5 mm inside the circle at its middle, the Hermite bridge from the
  // two end tangents stays on it (within the end tangents' error, the chord
  // over the last 4 points: ~0.03 rad).
  const float R = 0.1f, d = 0.02f;  // 2 mm steps
  auto arc = [&](float from_deg, int n) {
    Strand3D s;
    for (int k = 0; k < n; ++k) {
      const float a = from_deg * static_cast<float>(M_PI) / 180 - d * k;
      s.points.emplace_back(R * std::cos(a), R * std::sin(a), 0.0f);
    }
    return s;
  };
  const int n = 18;  // 20 degrees of arc
  const Strands3D in{arc(60, n), arc(20, n)};
  Connect3DOptions o;
  o.bridge_step_m = 0.002;
  Connect3DSummary sum;
  const Strands3D out = Connect3D(in, o, &sum);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(sum.long_connections, 1);
  const auto& p = out[0].points;
  // 34.7 mm of gap at 2 mm: 17 inner points.
  EXPECT_EQ(p.size(), 2u * n + 17u);
  for (const auto& q : p) EXPECT_NEAR(q.norm(), R, 0.5e-3);
  // The straight chord: no inner points, and its middle 1.5 mm inside.
  o.bridge_step_m = 0;
  const Strands3D chord = Connect3D(in, o);
  ASSERT_EQ(chord.size(), 1u);
  EXPECT_EQ(chord[0].points.size(), 2u * n);
  const Eigen::Vector3f mid = 0.5f * (chord[0].points[n - 1] + chord[0].points[n]);
  EXPECT_NEAR(R - mid.norm(), R * (1 - std::cos(10 * M_PI / 180)), 0.2e-3);
}

TEST(Connect3D, SnappedBridgesLieOnTheObservedHair) {
  // The same 20 degree gap on a circle of radius 10 cm, with observed
  // neighbours beside it: arcs of the same circle 3 mm above and below the
  // plane (z = +-3 mm) spanning the gap. The chord's middle runs 1.5 mm
  // inside the circle; each snapped sample moves to the centroid of the
  // neighbours within 8 mm, on the circle.
  const float R = 0.1f, step = 0.002f;
  auto arc = [&](float from_deg, float to_deg, float z) {
    Strand3D s;
    const float a0 = from_deg * static_cast<float>(M_PI) / 180,
                a1 = to_deg * static_cast<float>(M_PI) / 180;
    const int n = static_cast<int>(std::round(R * (a0 - a1) / step)) + 1;
    for (int k = 0; k < n; ++k) {
      const float a = a0 + (a1 - a0) * k / (n - 1);
      s.points.emplace_back(R * std::cos(a), R * std::sin(a), z);
    }
    return s;
  };
  // The neighbours' ends lie outside the cones of the two pieces' ends.
  const Strands3D in{arc(60, 40, 0), arc(20, 0, 0), arc(45, 15, 0.003f), arc(45, 15, -0.003f)};
  Connect3DOptions o;
  o.bridge_snap_radius_m = 0.008;
  Connect3DSummary sum;
  const Strands3D out = Connect3D(in, o, &sum);
  EXPECT_EQ(sum.long_connections, 1);
  const Strand3D* joined = nullptr;
  for (const auto& st : out)
    if (std::abs(st.points.front().z()) < 1e-6 && st.points.size() > 30) joined = &st;
  ASSERT_NE(joined, nullptr);
  int inner = 0;
  for (const auto& q : joined->points) {
    EXPECT_NEAR(q.norm(), R, 0.4e-3);
    const float deg = std::atan2(q.y(), q.x()) * 180 / static_cast<float>(M_PI);
    inner += deg > 21 && deg < 39;
  }
  EXPECT_GE(inner, 10);  // the bridge is sampled, not a chord
}

}  // namespace
}  // namespace hairlab
