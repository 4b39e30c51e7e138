#include "core/hair_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "core/error.h"
#include "core/fs.h"
#include "core/hair_io_testing.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;
using Eigen::Vector3f;
using testing::ScratchDir;

// A model with uneven strand sizes; colors are multiples of 1/255 so that
// PLY's uchar colors keep them exactly.
HairModel MakeModel(bool attributes) {
  HairModel h;
  for (int s = 0; s < 7; ++s) {
    const int n = 2 + 3 * s;
    std::vector<Vector3f> p;
    std::vector<float> r;
    std::vector<Vector3f> c;
    for (int k = 0; k < n; ++k) {
      p.emplace_back(0.01f * s + 0.001f * k, 0.1f * std::sin(0.3f * k + s),
                     -0.05f + 0.002f * k * k);
      r.push_back(1e-5f * (1 + k));
      c.emplace_back((17 * s + k) % 256 / 255.0f, (5 * k) % 256 / 255.0f, (200 + s) / 255.0f);
    }
    if (attributes) {
      h.AddStrand(p, r, c);
    } else {
      h.AddStrand(p);
    }
  }
  return h;
}

void WriteBytes(const fs::path& path, std::string_view bytes) {
  // Unlink first: truncating a file that holds data makes ext4 flush it on
  // close (auto_da_alloc), which turns the truncation corpus into seconds of I/O.
  fs::remove(path);
  std::ofstream f(path, std::ios::binary);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

template <class T>
void Append(std::string* s, const T& v) {
  s->append(reinterpret_cast<const char*>(&v), sizeof(T));
}

void ExpectSame(const HairModel& a, const HairModel& b, float tol, const std::string& what) {
  ASSERT_EQ(a.offsets, b.offsets) << what;
  ASSERT_EQ(a.NumPoints(), b.NumPoints()) << what;
  for (int64_t k = 0; k < a.NumPoints(); ++k)
    ASSERT_LE((a.points[k] - b.points[k]).cwiseAbs().maxCoeff(), tol) << what << " point " << k;
}

// Reads `path` and expects an Error naming the file and containing `expect`.
void ExpectReadError(const fs::path& path, const std::string& expect) {
  try {
    ReadHair(path);
    ADD_FAILURE() << path << ": expected an error containing \"" << expect << "\"";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path.string()), std::string::npos) << msg;
    EXPECT_NE(msg.find(expect), std::string::npos) << "expected \"" << expect << "\" in: " << msg;
  }
}

TEST(HairFormats, Registry) {
  int readable = 0, writable = 0;
  for (const HairFormatInfo& f : HairFormats()) {
    EXPECT_EQ(f.extension[0], '.');
    readable += f.can_read;
    writable += f.can_write;
  }
  EXPECT_EQ(readable, 5);  // hair data ply bin tfx
  EXPECT_EQ(writable, 6);  // hair data ply tfx (text v2) obj usda
}

TEST(HairIo, RoundTripCyHairKeepsRadiusAndColors) {
  ScratchDir dir;
  const HairModel h = MakeModel(true);
  WriteHair(dir / "a.hair", h);
  const HairModel back = ReadHair(dir / "a.hair");
  ExpectSame(h, back, 0, "hair");
  EXPECT_EQ(back.radius, h.radius);
  EXPECT_EQ(back.colors, h.colors);
  // Without attributes, none come back.
  WriteHair(dir / "b.HAIR", MakeModel(false));
  const HairModel plain = ReadHair(dir / "b.HAIR");
  EXPECT_FALSE(plain.HasRadius());
  EXPECT_FALSE(plain.HasColors());
  ExpectSame(MakeModel(false), plain, 0, "hair plain");
}

TEST(HairIo, RoundTripUscData) {
  ScratchDir dir;
  HairModel h = MakeModel(false);
  h.AddStrand(std::vector<Vector3f>{{1, 2, 3}});  // single-point strands are legal in .data
  WriteHair(dir / "a.data", h);
  EXPECT_EQ(fs::file_size(dir / "a.data"), 4u + 4u * h.NumStrands() + 12u * h.NumPoints());
  ExpectSame(h, ReadHair(dir / "a.data"), 0, "data");
}

TEST(HairIo, RoundTripPlyBinaryAndAscii) {
  ScratchDir dir;
  for (bool attributes : {false, true}) {
    const HairModel h = MakeModel(attributes);
    for (bool ascii : {false, true}) {
      const fs::path path = dir / (ascii ? "a.ply" : "b.ply");
      HairWriteOptions opt;
      opt.ply_ascii = ascii;
      WriteHair(path, h, opt);
      const std::string bytes = ReadFileBytes(path);
      EXPECT_NE(bytes.find(ascii ? "format ascii 1.0" : "format binary_little_endian 1.0"),
                std::string::npos);
      const HairModel back = ReadHair(path);
      ExpectSame(h, back, 0, ascii ? "ascii ply" : "binary ply");
      EXPECT_EQ(back.radius, h.radius);
      ASSERT_EQ(back.HasColors(), attributes);
      for (int64_t k = 0; k < back.NumPoints() && attributes; ++k)
        EXPECT_LE((back.colors[k] - h.colors[k]).cwiseAbs().maxCoeff(), 1e-6f) << k;
    }
  }
}

TEST(HairIo, PlyIgnoresOtherElementsAndBigEndian) {
  ScratchDir dir;
  // A big-endian file with double coordinates, a list element before the
  // strands and an element after them.
  std::string s =
      "ply\nformat binary_big_endian 1.0\ncomment made by hand\nelement vertex 3\n"
      "property double x\nproperty double y\nproperty double z\nproperty float confidence\n"
      "element face 1\nproperty list uchar int vertex_indices\n"
      "element strand 1\nproperty int nsegs\nelement edge 2\nproperty int a\nproperty int b\n"
      "end_header\n";
  auto put_be = [&s](auto v) {
    char tmp[sizeof(v)];
    std::memcpy(tmp, &v, sizeof(v));
    for (size_t i = 0; i < sizeof(v); ++i) s += tmp[sizeof(v) - 1 - i];
  };
  for (int k = 0; k < 3; ++k) {
    put_be(1.0 * k);
    put_be(2.0);
    put_be(-0.5 * k);
    put_be(0.25f);
  }
  s += static_cast<char>(3);
  put_be(int32_t{0});
  put_be(int32_t{1});
  put_be(int32_t{2});
  put_be(int32_t{2});
  for (int k = 0; k < 4; ++k) put_be(int32_t{k});
  WriteBytes(dir / "be.ply", s);
  const HairModel h = ReadHair(dir / "be.ply");
  ASSERT_EQ(h.NumStrands(), 1);
  ASSERT_EQ(h.NumPoints(), 3);
  EXPECT_EQ(h.points[2], Vector3f(2, 2, -1));
}

TEST(HairIo, UnitsScaleOnReadAndWrite) {
  ScratchDir dir;
  const HairModel h = MakeModel(true);
  for (const char* ext : {".hair", ".data", ".ply"}) {
    const fs::path path = dir / (std::string("mm") + ext);
    HairWriteOptions opt;
    opt.metres_per_unit = 0.001;
    WriteHair(path, h, opt);
    const HairModel raw = ReadHair(path);  // file units, read as metres
    EXPECT_NEAR(raw.points[5].x(), h.points[5].x() * 1000, 1e-3) << ext;
    const HairModel back = ReadHair(path, 0.001);
    ExpectSame(h, back, 1e-7f, ext);
    if (back.HasRadius()) {
      EXPECT_NEAR(back.radius[3], h.radius[3], 1e-10) << ext;
    }
  }
  EXPECT_THROW(ReadHair(dir / "mm.hair", 0.0), Error);
  EXPECT_THROW(ReadHair(dir / "mm.hair", -1.0), Error);
}

TEST(HairIo, ObjAndUsdaAreReadable) {
  ScratchDir dir;
  HairModel h = MakeModel(true);
  HairWriteOptions opt;
  opt.metres_per_unit = 0.01;
  WriteHair(dir / "a.obj", h, opt);
  WriteHair(dir / "a.usda", h, opt);
  {
    std::istringstream in(ReadFileBytes(dir / "a.obj"));
    std::string line;
    int64_t v = 0, l = 0, l_points = 0;
    double first_x = 0;
    while (std::getline(in, line)) {
      if (line.starts_with("v ")) {
        if (v == 0) first_x = std::stod(line.substr(2));
        ++v;
      }
      if (line.starts_with("l ")) {
        ++l;
        std::istringstream ls(line.substr(2));
        int64_t idx;
        while (ls >> idx) {
          EXPECT_GE(idx, 1);
          EXPECT_LE(idx, h.NumPoints());
          ++l_points;
        }
      }
    }
    EXPECT_EQ(v, h.NumPoints());
    EXPECT_EQ(l, h.NumStrands());
    EXPECT_EQ(l_points, h.NumPoints());
    EXPECT_NEAR(first_x, h.points[0].x() * 100, 1e-5);
  }
  {
    const std::string usda = ReadFileBytes(dir / "a.usda");
    EXPECT_TRUE(usda.starts_with("#usda 1.0"));
    EXPECT_NE(usda.find("metersPerUnit = 0.01"), std::string::npos);
    EXPECT_NE(usda.find("uniform token type = \"linear\""), std::string::npos);
    auto array_of = [&usda](const std::string& key) {
      const size_t at = usda.find(key);
      EXPECT_NE(at, std::string::npos) << key;
      const size_t open = usda.find('[', at + key.size()), close = usda.find(']', open);
      return usda.substr(open + 1, close - open - 1);
    };
    std::istringstream counts(array_of("int[] curveVertexCounts"));
    int64_t total = 0, curves = 0;
    std::string tok;
    while (std::getline(counts, tok, ',')) {
      total += std::stoll(tok);
      ++curves;
    }
    EXPECT_EQ(curves, h.NumStrands());
    EXPECT_EQ(total, h.NumPoints());
    const std::string pts = array_of("point3f[] points");
    EXPECT_EQ(std::count(pts.begin(), pts.end(), '('), h.NumPoints());
    const std::string widths = array_of("float[] widths");
    EXPECT_EQ(std::count(widths.begin(), widths.end(), ',') + 1, h.NumPoints());
    EXPECT_NEAR(std::stod(widths), 2 * h.radius[0] * 100, 1e-8);
    const std::string colors = array_of("color3f[] primvars:displayColor");
    EXPECT_EQ(std::count(colors.begin(), colors.end(), '('), h.NumPoints());
  }
}

TEST(HairIo, TressFxV3AndV4Synthetic) {
  ScratchDir dir;
  WriteBytes(dir / "v3.tfx", MakeTfx(3, 5, 8));
  WriteBytes(dir / "v4.tfx", MakeTfx(4, 5, 8));
  for (const char* name : {"v3.tfx", "v4.tfx"}) {
    const HairModel h = ReadHair(dir / name);
    ASSERT_EQ(h.NumStrands(), 5) << name;
    ASSERT_EQ(h.NumPoints(), 40) << name;
    EXPECT_EQ(h.points[17], Vector3f(8.5f, 1.0f, -4.25f)) << name;
  }
}

// A TressFX text v2 file as AMD's exporter writes it (the header keys of
// ruby_long_hair.tfx, its "texcoord 0.000000 000000"), strands of 3 and 2 points.
constexpr char kTfxText[] =
    "version 2.0\nscale 1.0\nrotation 0 0 0\ntranslation 0 0 0\nbothEndsImmovable 0\n"
    "maxNumVerticesInStrand 3\nnumFollowHairsPerGuideHair 4\nmaxRadiusAroundGuideHair 1.5\n"
    "numStrands 2\nis sorted 1\n"
    "strand 0 numVerts 3 texcoord 0.000000 000000\n26.3373 71.6581 18.5575\n"
    "28.5977 65.2961 15.3119\n30.7579 58.8934 12.0782\n"
    "strand 1 numVerts 2 texcoord 0.000000 000000\n11.0466 67.702 -33.2118\n"
    "10.6417 61.241 -35.2456\n";

TEST(HairIo, TressFxTextIsToldFromBinaryByItsContent) {
  ScratchDir dir;
  WriteBytes(dir / "text.tfx", kTfxText);
  const HairModel h = ReadHair(dir / "text.tfx", 0.01);
  ASSERT_EQ(h.NumStrands(), 2);
  EXPECT_EQ(h.offsets, (std::vector<int64_t>{0, 3, 5}));
  EXPECT_NEAR(h.points[0].y(), 0.716581f, 1e-6f);
  EXPECT_NEAR(h.points[4].z(), -0.352456f, 1e-6f);
  // The header's scale and translation apply; a rotation is refused.
  std::string scaled = kTfxText;
  scaled.replace(scaled.find("scale 1.0"), 9, "scale 2.0");
  scaled.replace(scaled.find("translation 0 0 0"), 17, "translation 1 0 0");
  WriteBytes(dir / "scaled.tfx", scaled);
  EXPECT_NEAR(ReadHair(dir / "scaled.tfx").points[0].x(), 2 * 26.3373f + 1, 1e-4f);
  std::string rotated = kTfxText;
  rotated.replace(rotated.find("rotation 0 0 0"), 14, "rotation 0 90 0");
  WriteBytes(dir / "rotated.tfx", rotated);
  ExpectReadError(dir / "rotated.tfx", "rotation is not supported");
}

TEST(HairIo, TressFxTextRoundTripsAgainstTheSameStrandsAsData) {
  ScratchDir dir;
  const HairModel model = MakeModel(false);
  WriteHair(dir / "m.data", model);
  WriteHair(dir / "m.tfx", model);
  EXPECT_EQ(ReadFileBytes(dir / "m.tfx").rfind("version 2.0\n", 0), 0u);
  const HairModel from_data = ReadHair(dir / "m.data");
  const HairModel from_tfx = ReadHair(dir / "m.tfx");
  ExpectSame(from_data, from_tfx, 0, "text v2 against .data");
  ExpectSame(model, from_tfx, 0, "text v2 against the model");
  // Through a file unit, too (written in cm, read back in cm).
  HairWriteOptions cm;
  cm.metres_per_unit = 0.01;
  WriteHair(dir / "cm.tfx", model, cm);
  WriteHair(dir / "cm.data", model, cm);
  ExpectSame(ReadHair(dir / "cm.data", 0.01), ReadHair(dir / "cm.tfx", 0.01), 0, "cm");
}

// ---- real files (../shared/data/hair) ----

TEST(HairIoSharedData, BangsSameInEveryFormat) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  const fs::path dir = testing::SharedDataDir() / "hair";
  const HairModel ref = ReadHair(dir / "Bangs_100.hair");
  EXPECT_EQ(ref.NumStrands(), 100);
  EXPECT_EQ(ref.NumPoints(), 1165);
  for (const char* name :
       {"Bangs_100.data", "Bangs_100.bin", "Bangs_100_ascii.ply", "Bangs_100_binary.ply"}) {
    const HairModel h = ReadHair(dir / name);
    EXPECT_EQ(h.NumStrands(), 100) << name;
    EXPECT_EQ(h.NumPoints(), 1165) << name;
    ExpectSame(ref, h, 1e-5f, name);
  }
  // The two PLY files carry different random per-strand colors (as their
  // first vertex rows show); each must come back as its file holds it.
  const HairModel bin = ReadHair(dir / "Bangs_100_binary.ply");
  const HairModel ascii = ReadHair(dir / "Bangs_100_ascii.ply");
  ASSERT_TRUE(bin.HasColors());
  ASSERT_TRUE(ascii.HasColors());
  EXPECT_EQ(bin.colors[0], Vector3f(118, 95, 24) / 255.0f);
  EXPECT_EQ(ascii.colors[0], Vector3f(40, 139, 94) / 255.0f);
  for (const HairModel* h : {&bin, &ascii}) {
    for (int64_t i = 0; i < h->NumStrands(); ++i)
      for (int64_t k = h->offsets[i]; k < h->offsets[i + 1]; ++k)
        ASSERT_EQ(h->colors[k], h->colors[h->offsets[i]]) << "strand " << i;
  }
}

TEST(HairIoSharedData, BangsRoundTripsThroughEveryWritableFormat) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  ScratchDir scratch;
  const HairModel ref = ReadHair(testing::SharedDataDir() / "hair" / "Bangs_100_binary.ply", 0.001);
  for (const char* name : {"b.hair", "b.data", "b.ply"}) {
    WriteHair(scratch / name, ref);
    ExpectSame(ref, ReadHair(scratch / name), 0, name);
  }
  EXPECT_EQ(ReadHair(scratch / "b.ply").colors, ref.colors);
  EXPECT_EQ(ReadHair(scratch / "b.hair").colors, ref.colors);
}

TEST(HairIoSharedData, TressFxCounts) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  const fs::path dir = testing::SharedDataDir() / "hair";
  const std::pair<const char*, int64_t> files[] = {{"sintel_hair.tfx", 228},
                                                   {"tressfx3_ponytail_back.tfx", 517},
                                                   {"tressfx3_ponytail_front_top.tfx", 876},
                                                   {"tressfx3_ponytail_side.tfx", 3066},
                                                   {"tressfx3_ponytail_tail.tfx", 474}};
  for (const auto& [name, strands] : files) {
    const HairModel h = ReadHair(dir / name);
    const int64_t per = std::string(name) == "sintel_hair.tfx" ? 32 : 16;
    EXPECT_EQ(h.NumStrands(), strands) << name;
    EXPECT_EQ(h.NumPoints(), strands * per) << name;
    for (int64_t i = 0; i < h.NumStrands(); ++i) ASSERT_EQ(h.StrandSize(i), per) << name;
    // Neighbouring points of a strand are close (a wrong stride would scatter them).
    const HairStats st = ComputeHairStats(h);
    const double diag = (st.bounds.max() - st.bounds.min()).norm();
    EXPECT_LT(st.max_length_m, 3 * diag) << name;
    EXPECT_GT(st.min_length_m, 0) << name;
  }
}

TEST(HairIoSharedData, RubyTressFxTextLayers) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  ScratchDir scratch;
  const fs::path dir = testing::SharedDataDir() / "hair";
  for (const auto& [name, strands] : {std::pair<const char*, int64_t>{"ruby_long_hair.tfx", 3000},
                                      {"ruby_short_hair.tfx", 1867}}) {
    const HairModel h = ReadHair(dir / name);
    EXPECT_EQ(h.NumStrands(), strands) << name;
    EXPECT_EQ(h.NumPoints(), strands * 16) << name;
    // The same strands through .data and back.
    WriteHair(scratch / "r.data", h);
    ExpectSame(h, ReadHair(scratch / "r.data"), 0, name);
    WriteHair(scratch / "r.tfx", h);
    ExpectSame(h, ReadHair(scratch / "r.tfx"), 0, name);
  }
}

// ---- bad-input corpus, generated here ----

class HairBadInput : public ::testing::Test {
 protected:
  fs::path Put(const std::string& name, std::string_view bytes) {
    const fs::path p = dir_ / name;
    WriteBytes(p, bytes);
    return p;
  }
  std::string Valid(const char* ext, bool attributes = true, bool ascii = false) {
    const fs::path p = dir_ / (std::string("valid") + ext);
    HairWriteOptions opt;
    opt.ply_ascii = ascii;
    WriteHair(p, MakeModel(attributes), opt);
    return ReadFileBytes(p);
  }
  ScratchDir dir_;
};

TEST_F(HairBadInput, EmptyFiles) {
  for (const char* ext : {".hair", ".data", ".bin", ".tfx", ".ply"})
    ExpectReadError(Put(std::string("empty") + ext, ""), "empty file");
}

TEST_F(HairBadInput, EveryTruncationOfBinaryFilesFails) {
  const std::pair<const char*, std::string> files[] = {{".hair", Valid(".hair")},
                                                       {".data", Valid(".data")},
                                                       {".ply", Valid(".ply")},
                                                       {".tfx", MakeTfx(3, 3, 4)},
                                                       {".tfx", MakeTfx(4, 3, 4)}};
  // .bin: the .data layout with 7 floats a point.
  std::string bin;
  Append(&bin, int32_t{2});
  for (int s = 0; s < 2; ++s) {
    Append(&bin, int32_t{3});
    for (int k = 0; k < 21; ++k) Append(&bin, 0.1f * k);
  }
  EXPECT_EQ(ReadHair(Put("ok.bin", bin)).NumPoints(), 6);
  int cases = 0;
  for (const auto& [ext, bytes] : files) {
    for (size_t n = 0; n < bytes.size(); ++n) {
      const fs::path p = Put(std::string("cut") + ext, std::string_view(bytes).substr(0, n));
      EXPECT_THROW(ReadHair(p), Error) << ext << " cut at " << n << " of " << bytes.size();
      ++cases;
    }
  }
  for (size_t n = 0; n < bin.size(); ++n)
    EXPECT_THROW(ReadHair(Put("cut.bin", std::string_view(bin).substr(0, n))), Error) << n;
  EXPECT_GT(cases, 1000);
  ExpectReadError(Put("t.hair", Valid(".hair").substr(0, 200)), "truncated");
  ExpectReadError(Put("t.data", Valid(".data").substr(0, 50)), "truncated");
  ExpectReadError(Put("t.ply", Valid(".ply").substr(0, Valid(".ply").size() - 5)), "truncated");
}

TEST_F(HairBadInput, EveryTruncationOfTressFxTextFails) {
  const std::string text = kTfxText;
  for (size_t n = 0; n < text.size(); ++n) {
    const fs::path p = Put("cut.tfx", std::string_view(text).substr(0, n));
    try {
      ReadHair(p);
      ADD_FAILURE() << "cut at " << n << " of " << text.size() << " read without an error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
    }
  }
  // The messages say where and what.
  ExpectReadError(Put("nl.tfx", text.substr(0, text.size() - 1)), "no newline");
  ExpectReadError(Put("verts.tfx", text.substr(0, text.rfind("10.6417"))),
                  "announces 2 vertices, but the file ends after 1");
  ExpectReadError(Put("strands.tfx", text.substr(0, text.find("strand 1 "))), ":14: truncated");
  ExpectReadError(Put("hdr.tfx", text.substr(0, text.find("strand 0 "))), "no 'strand' line");
}

TEST_F(HairBadInput, TressFxTextBadCountsAndNumbers) {
  const std::string text = kTfxText;
  auto with = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    const size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return t.replace(at, from.size(), to);
  };
  ExpectReadError(Put("nan.tfx", with("28.5977", "nan")), ":13: a vertex coordinate is not finite");
  ExpectReadError(Put("inf.tfx", with("28.5977", "-inf")), "not finite");
  ExpectReadError(Put("word.tfx", with("28.5977", "x28")), ":13: expected a number");
  ExpectReadError(Put("two.tfx", with("28.5977 ", "")), "got 2 values");
  ExpectReadError(Put("more.tfx", with("numStrands 2", "numStrands 3")),
                  "announces 3 strands, but the file holds 2");
  ExpectReadError(Put("fewer.tfx", with("numStrands 2", "numStrands 1")),
                  "more strands than the header's numStrands 1");
  ExpectReadError(Put("neg.tfx", with("numStrands 2", "numStrands -2")), "expected a count");
  ExpectReadError(Put("huge.tfx", with("numStrands 2", "numStrands 99999999999")),
                  "expected a count");
  ExpectReadError(Put("nostrands.tfx", with("numStrands 2\n", "")), "no 'numStrands N'");
  ExpectReadError(Put("maxv.tfx", with("strand 0 numVerts 3", "strand 0 numVerts 4")),
                  "from 0 to 3 for numVerts");
  ExpectReadError(Put("order.tfx", with("strand 1 ", "strand 0 ")), "out of order");
  ExpectReadError(Put("ver.tfx", with("version 2.0", "version 5.0")), "not supported");
  ExpectReadError(Put("extra.tfx", text + "1 2 3\n"), "expected 'strand 2");
}

TEST_F(HairBadInput, TruncatedAsciiPly) {
  const std::string ply = Valid(".ply", true, true);
  const size_t header_end = ply.find("end_header\n");
  // Inside the header, and inside the vertex rows.
  ExpectReadError(Put("h.ply", ply.substr(0, header_end)), "end_header");
  ExpectReadError(Put("v.ply", ply.substr(0, header_end + 40)), "truncated");
}

TEST_F(HairBadInput, TrailingGarbage) {
  for (const char* ext : {".hair", ".data", ".ply"})
    ExpectReadError(Put(std::string("trail") + ext, Valid(ext) + "garbage!"), "trailing");
  ExpectReadError(Put("trail_ascii.ply", Valid(".ply", true, true) + "1 2 3\n"), "after the last");
}

TEST_F(HairBadInput, WrongMagic) {
  std::string hair = Valid(".hair");
  hair[0] = 'X';
  ExpectReadError(Put("m.hair", hair), "wrong magic");
  ExpectReadError(Put("m.ply", "plyx\nformat ascii 1.0\nend_header\n"), "wrong magic");
  ExpectReadError(Put("m.tfx", std::string(400, '\0')), "wrong magic");
  std::string tfx = MakeTfx(4, 2, 4);
  const float v = 7.5f;
  std::memcpy(tfx.data(), &v, 4);
  ExpectReadError(Put("m7.tfx", tfx), "version 3 or 4");
  // A .hair file given the .data extension: its counts make no sense.
  EXPECT_THROW(ReadHair(Put("hair_as.data", Valid(".hair"))), Error);
  // A PLY without the strand convention.
  ExpectReadError(Put("mesh.ply",
                      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                      "property float y\nproperty float z\nend_header\n0 0 0\n"),
                  "element strand");
  ExpectReadError(Put("fmt.ply", "ply\nformat binary_middle_endian 1.0\nend_header\n"),
                  "unknown format");
  ExpectReadError(Put("kw.ply", "ply\nformat ascii 1.0\nelephant 3\nend_header\n"),
                  "unknown header keyword");
}

TEST_F(HairBadInput, AbsurdAndNegativeCounts) {
  // 2^31 - 1 strands announced in a 100-byte file: must fail before allocating.
  std::string data(100, '\0');
  const int32_t huge = std::numeric_limits<int32_t>::max();
  std::memcpy(data.data(), &huge, 4);
  ExpectReadError(Put("huge.data", data), "more than");
  ExpectReadError(Put("huge.bin", data), "more than");
  const int32_t neg = -5;
  std::memcpy(data.data(), &neg, 4);
  ExpectReadError(Put("neg.data", data), "negative");
  // One strand claiming 2^31 - 1 points.
  std::string one;
  Append(&one, int32_t{1});
  Append(&one, huge);
  one.append(40, '\0');
  ExpectReadError(Put("hugestrand.data", one), "truncated");
  std::string negpts;
  Append(&negpts, int32_t{1});
  Append(&negpts, int32_t{-3});
  ExpectReadError(Put("negstrand.data", negpts), "negative");

  // .hair announcing 4 billion points.
  std::string hair = Valid(".hair");
  const uint32_t big = 0xffffffffu;
  std::memcpy(hair.data() + 8, &big, 4);
  ExpectReadError(Put("huge.hair", hair), "truncated");
  std::memcpy(hair.data() + 4, &big, 4);
  ExpectReadError(Put("huge2.hair", hair), "truncated");
  // .hair whose segments disagree with the point count.
  hair = Valid(".hair", false);
  uint16_t seg;
  std::memcpy(&seg, hair.data() + 128, 2);
  seg += 1;
  std::memcpy(hair.data() + 128, &seg, 2);
  ExpectReadError(Put("seg.hair", hair), "add up to");
  // .hair without a segments array announcing 536,871,423 strands of one
  // point and no points (a fuzzer's input): must fail before allocating.
  std::string nosegs(128, '\0');
  std::memcpy(nosegs.data(), "HAIR", 4);
  const uint32_t many = 0x200001ffu, no_points = 0, points_only = 2;
  std::memcpy(nosegs.data() + 4, &many, 4);
  std::memcpy(nosegs.data() + 8, &no_points, 4);
  std::memcpy(nosegs.data() + 12, &points_only, 4);
  ExpectReadError(Put("nosegs.hair", nosegs), "default segments");

  // TressFX announcing 2^32 - 1 strands of 2^32 - 1 points.
  std::string tfx = MakeTfx(4, 2, 4);
  std::memcpy(tfx.data() + 4, &big, 4);
  std::memcpy(tfx.data() + 8, &big, 4);
  ExpectReadError(Put("huge.tfx", tfx), "truncated");
  tfx = MakeTfx(3, 2, 4);
  const uint32_t bad_offset = 100;  // inside the header
  std::memcpy(tfx.data() + 144, &bad_offset, 4);
  ExpectReadError(Put("off.tfx", tfx), "overlap the header");

  // PLY with absurd element counts, negative counts, and strands that do not
  // add up to the vertex count.
  ExpectReadError(Put("huge.ply",
                      "ply\nformat binary_little_endian 1.0\nelement vertex 2147483648\n"
                      "property float x\nproperty float y\nproperty float z\n"
                      "element strand 1\nproperty ushort nsegs\nend_header\n0123456789"),
                  "more than");
  ExpectReadError(Put("huge_ascii.ply",
                      "ply\nformat ascii 1.0\nelement vertex 9223372036854775807\n"
                      "property float x\nproperty float y\nproperty float z\n"
                      "element strand 1\nproperty ushort nsegs\nend_header\n0 0 0\n0\n"),
                  "more than");
  ExpectReadError(Put("negcount.ply", "ply\nformat ascii 1.0\nelement vertex -1\nend_header\n"),
                  "non-negative");
  ExpectReadError(Put("sum.ply",
                      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                      "property float y\nproperty float z\nelement strand 1\n"
                      "property int nsegs\nend_header\n0 0 0\n1 1 1\n2 2 2\n5\n"),
                  "hold");
  ExpectReadError(Put("negseg.ply",
                      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                      "property float y\nproperty float z\nelement strand 1\n"
                      "property int nsegs\nend_header\n0 0 0\n-7\n"),
                  "invalid count");
  ExpectReadError(Put("word.ply",
                      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                      "property float y\nproperty float z\nelement strand 1\n"
                      "property int nsegs\nend_header\n0 zero 0\n0\n"),
                  "not a number");
}

TEST_F(HairBadInput, NanAndInfiniteCoordinates) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (float bad : {nan, inf, -inf}) {
    // Patch the first point's y in each binary format.
    std::string hair = Valid(".hair", false);
    const size_t hair_points = 128 + 2 * 7;
    std::memcpy(hair.data() + hair_points + 4, &bad, 4);
    ExpectReadError(Put("nan.hair", hair), "non-finite");
    std::string data = Valid(".data");
    std::memcpy(data.data() + 8 + 4, &bad, 4);
    ExpectReadError(Put("nan.data", data), "non-finite");
    std::string ply = Valid(".ply", false);
    std::memcpy(ply.data() + ply.find("end_header\n") + 11 + 4, &bad, 4);
    ExpectReadError(Put("nan.ply", ply), "non-finite");
  }
  ExpectReadError(Put("nan.tfx", MakeTfx(4, 2, 4, 5)), "non-finite");
  ExpectReadError(Put("nan3.tfx", MakeTfx(3, 2, 4, 0)), "non-finite");
  std::string ascii = Valid(".ply", false, true);
  const size_t row = ascii.find("end_header\n") + 11;
  ExpectReadError(
      Put("nan_ascii.ply", ascii.substr(0, row) + "nan" + ascii.substr(ascii.find(' ', row))),
      "non-finite");
  ExpectReadError(
      Put("inf_ascii.ply", ascii.substr(0, row) + "1e999" + ascii.substr(ascii.find(' ', row))),
      "out of range");
  // Writing a model with a NaN refuses and leaves no file behind.
  HairModel h = MakeModel(false);
  h.points[3].z() = nan;
  EXPECT_THROW(WriteHair(dir_ / "out.hair", h), Error);
  EXPECT_FALSE(fs::exists(dir_ / "out.hair"));
}

TEST_F(HairBadInput, ExtensionsAndMissingFiles) {
  ExpectReadError(Put("a.xyz", "whatever"), "expected one of .hair, .data, .ply, .bin, .tfx");
  ExpectReadError(Put("noext", "whatever"), "cannot read");
  ExpectReadError(Put("a.obj", "v 0 0 0\n"), "cannot read");
  EXPECT_THROW(ReadHair(dir_ / "missing.hair"), Error);
  for (const char* name : {"a.bin", "a.xyz"}) {
    try {
      WriteHair(dir_ / name, MakeModel(false));
      ADD_FAILURE() << name;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("cannot write"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace hairlab
