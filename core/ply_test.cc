#include "core/ply.h"

#include <cstring>
#include <string>

#include <gtest/gtest.h>

#include "core/error.h"

namespace hairlab {
namespace {

std::string ErrorOf(const std::string& bytes) {
  try {
    ParsePlyHeader(bytes, "f.ply");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Ply, HeaderListsElementsPropertiesAndRowLayout) {
  const std::string text =
      "ply\nformat binary_little_endian 1.0\ncomment made by hand\n"
      "element vertex 2\nproperty float x\nproperty uchar red\nproperty double w\n"
      "element face 1\nproperty list uint8 int32 vertex_indices\nend_header\n";
  const PlyHeader h = ParsePlyHeader(text, "f.ply");
  EXPECT_EQ(h.format, PlyFormat::kBinaryLe);
  EXPECT_EQ(h.data_start, text.size());
  ASSERT_EQ(h.elements.size(), 2u);
  const PlyElement& v = h.elements[0];
  EXPECT_EQ(v.count, 2);
  EXPECT_TRUE(v.fixed);
  EXPECT_EQ(v.stride, 4u + 1u + 8u);
  EXPECT_EQ(v.props[2].offset, 5u);
  EXPECT_EQ(v.Find("red"), 1);
  EXPECT_EQ(v.Find("green"), -1);
  EXPECT_FALSE(h.elements[1].fixed);
  EXPECT_EQ(h.elements[1].props[0].count_type, PlyType::kUint8);
  EXPECT_EQ(h.elements[1].props[0].type, PlyType::kInt32);
}

TEST(Ply, BrokenHeadersNameTheFileAndWhatWasExpected) {
  EXPECT_NE(ErrorOf("").find("f.ply: empty file"), std::string::npos);
  EXPECT_NE(ErrorOf("obj\n").find("wrong magic"), std::string::npos);
  EXPECT_NE(ErrorOf("ply\nformat ascii 1.0\nelement vertex 3\n").find("no \"end_header\""),
            std::string::npos);
  EXPECT_NE(ErrorOf("ply\nformat ascii 1.0\nelement vertex 3\nproperty half x\nend_header\n")
                .find("line 4 \"property half x\": unknown property type"),
            std::string::npos);
  EXPECT_NE(ErrorOf("ply\nelement vertex 3\nend_header\n").find("no \"format\" line"),
            std::string::npos);
  EXPECT_NE(ErrorOf("ply\nformat ascii 1.0\nelement vertex -1\nend_header\n")
                .find("non-negative element count"),
            std::string::npos);
}

TEST(Ply, CountsBeyondTheBodyAreRefused) {
  const std::string text =
      "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\n"
      "element face 3\nproperty list uchar int vertex_indices\nend_header\n";
  const PlyHeader h = ParsePlyHeader(text, "f.ply");
  // Each element on its own must fit: 2 rows of 4 bytes, 3 lists of at least
  // their count byte.
  EXPECT_NO_THROW(CheckPlyCountsFitBody(h, 8, "f.ply"));
  try {
    CheckPlyCountsFitBody(h, 7, "f.ply");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("f.ply: truncated file: element vertex announces 2 rows"),
              std::string::npos)
        << e.what();
  }
  PlyHeader ascii = h;
  ascii.format = PlyFormat::kAscii;  // a digit and a separator a property
  EXPECT_NO_THROW(CheckPlyCountsFitBody(ascii, 6, "f.ply"));
  EXPECT_THROW(CheckPlyCountsFitBody(ascii, 5, "f.ply"), Error);
}

TEST(Ply, ValueReaderReadsAsciiAndBothByteOrders) {
  const std::string head = "element v 1\nproperty short a\nproperty float b\nend_header\n";
  {
    const std::string f = "ply\nformat ascii 1.0\n" + head + "-7 0.1\n";
    const PlyHeader h = ParsePlyHeader(f, "a.ply");
    PlyValueReader r(f, h, "a.ply");
    EXPECT_EQ(r.Next(PlyType::kInt16, "a"), -7);
    EXPECT_EQ(r.Next(PlyType::kFloat32, "b"), static_cast<double>(0.1f));  // float-exact
    EXPECT_TRUE(r.AtEnd());
    try {
      r.Next(PlyType::kFloat32, "c");
      ADD_FAILURE();
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("a.ply: truncated PLY data: expected c"),
                std::string::npos);
    }
  }
  for (const bool big : {false, true}) {
    std::string f = std::string("ply\nformat ") +
                    (big ? "binary_big_endian" : "binary_little_endian") + " 1.0\n" + head;
    unsigned char a[2] = {0xf9, 0xff};  // -7, little endian
    const float b = 2.5f;
    unsigned char bb[4];
    std::memcpy(bb, &b, 4);
    if (big) {
      std::swap(a[0], a[1]);
      std::swap(bb[0], bb[3]);
      std::swap(bb[1], bb[2]);
    }
    f.append(reinterpret_cast<const char*>(a), 2).append(reinterpret_cast<const char*>(bb), 4);
    const PlyHeader h = ParsePlyHeader(f, "b.ply");
    PlyValueReader r(f, h, "b.ply");
    EXPECT_EQ(r.Next(PlyType::kInt16, "a"), -7) << big;
    EXPECT_EQ(r.Next(PlyType::kFloat32, "b"), 2.5) << big;
    EXPECT_TRUE(r.AtEnd());
  }
}

TEST(Ply, AsciiValueThatIsNotANumberIsNamed) {
  const std::string f = "ply\nformat ascii 1.0\nelement v 1\nproperty float x\nend_header\n1.5x\n";
  PlyValueReader r(f, ParsePlyHeader(f, "c.ply"), "c.ply");
  try {
    r.Next(PlyType::kFloat32, "x");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("c.ply: PLY value \"1.5x\" for x is not a number"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace hairlab
