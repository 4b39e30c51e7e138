#include "core/strands2d.h"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <set>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/fs.h"
#include "core/json_io.h"

namespace hairlab {

namespace {

// A float as the double with the float's shortest decimal form, so the JSON
// reads "12.5" rather than "12.500000953674316" and reads back to the same float.
double ShortFloat(float v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  *r.ptr = '\0';
  return std::strtod(buf, nullptr);
}

std::vector<Eigen::Vector2f> PolylineFromJson(const Json& j, const std::string& where) {
  HAIRLAB_CHECK(j.is_array(), where, " must be a list of [x, y]");
  std::vector<Eigen::Vector2f> out;
  out.reserve(j.size());
  for (size_t i = 0; i < j.size(); ++i) {
    const Json& p = j[i];
    HAIRLAB_CHECK(p.is_array() && p.size() == 2 && p[0].is_number() && p[1].is_number(), where,
                  "[", i, "] must be [x, y], got ", p.dump());
    const double x = p[0].get<double>(), y = p[1].get<double>();
    HAIRLAB_CHECK(std::isfinite(x) && std::isfinite(y) && std::abs(x) < 1e6 && std::abs(y) < 1e6,
                  where, "[", i, "] must be finite pixel coordinates, got ", p.dump());
    out.emplace_back(static_cast<float>(x), static_cast<float>(y));
  }
  return out;
}

void CheckKeys(const Json& j, std::initializer_list<const char*> keys, const std::string& where) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool known = false;
    for (const char* k : keys) known = known || it.key() == k;
    if (!known) {
      std::string valid;
      for (const char* k : keys) valid += valid.empty() ? std::string(k) : StrCat(", ", k);
      Fail(where, ": unknown key '", it.key(), "' (valid: ", valid, ")");
    }
  }
}

int IntField(const Json& j, const char* key, const std::string& where) {
  const int64_t v = JsonInt(JsonAt(j, key, where), StrCat(where, ".", key));
  HAIRLAB_CHECK(v >= 0 && v <= INT32_MAX, where, ".", key, " must be a non-negative int, got ", v);
  return static_cast<int>(v);
}

}  // namespace

int Strands2D::NumConnections() const {
  int n = 0;
  for (const auto& s : strands) n += std::max<int>(0, static_cast<int>(s.segment_ids.size()) - 1);
  return n;
}

namespace {

// The text WriteJsonFile gives the same document (nlohmann's dump(2): two
// spaces an indent level, every array element on its own line, numbers as
// nlohmann formats them), written straight into one string without building
// the JSON tree: the files hold up to a million coordinates.
class PrettyJson {
 public:
  std::string text;

  void Key(const char* key) {
    Separator();
    text += '"';
    text += key;
    text += "\": ";
    pending_value_ = true;
  }
  void Open(char bracket) {
    Separator();
    text += bracket;
    first_.push_back(true);
  }
  void Close(char bracket) {
    const bool empty = first_.back();
    first_.pop_back();
    if (!empty) {
      text += '\n';
      Indent();
    }
    text += bracket;
  }
  void Int(int64_t v) {
    Separator();
    char buf[24];
    text.append(buf, std::to_chars(buf, buf + sizeof(buf), v).ptr);
  }
  void String(const std::string& v) {
    Separator();
    text += Json(v).dump();
  }
  // A coordinate as the double of its float's shortest form (ShortFloat),
  // printed as nlohmann prints a double.
  void Coordinate(float v) {
    Separator();
    char buf[64];
    if (v != 0 && std::abs(v) < 1e9f && v == std::trunc(v)) {
      // Whole numbers (most skeleton pixels): nlohmann writes "878.0".
      char* end = std::to_chars(buf, buf + sizeof(buf), static_cast<int64_t>(v)).ptr;
      *end++ = '.';
      *end++ = '0';
      text.append(buf, end);
      return;
    }
    const double d = ShortFloat(v);
    if (!std::isfinite(d)) {
      text += "null";
      return;
    }
    text.append(buf, nlohmann::detail::to_chars(buf, buf + sizeof(buf), d));
  }
  void Polyline(const Eigen::Vector2f* p, size_t n) {
    Open('[');
    for (size_t i = 0; i < n; ++i) {
      Open('[');
      Coordinate(p[i].x());
      Coordinate(p[i].y());
      Close(']');
    }
    Close(']');
  }

 private:
  // Before a value: the comma and new line of an array or object element
  // (nothing after a key).
  void Separator() {
    if (pending_value_) {
      pending_value_ = false;
      return;
    }
    if (first_.empty()) return;
    if (!first_.back()) text += ',';
    first_.back() = false;
    text += '\n';
    Indent();
  }
  void Indent() { text.append(2 * first_.size(), ' '); }

  std::vector<bool> first_;  // per open bracket: no element yet
  bool pending_value_ = false;
};

}  // namespace

void WriteStrands2D(const std::filesystem::path& path, const Strands2D& s) {
  PrettyJson j;
  size_t points = 0;
  for (const auto& seg : s.segments) points += seg.polyline.size() + seg.control_points.size();
  for (const auto& st : s.strands) points += st.polyline.size();
  j.text.reserve(256 + 64 * points);
  j.Open('{');
  j.Key("format");
  j.String("hairlab.strands2d");
  j.Key("version");
  j.Int(1);
  j.Key("sensor");
  j.String(s.sensor);
  j.Key("image_size");
  j.Open('[');
  j.Int(s.image_width);
  j.Int(s.image_height);
  j.Close(']');
  j.Key("segments");
  j.Open('[');
  for (const auto& seg : s.segments) {
    j.Open('{');
    j.Key("id");
    j.Int(seg.id);
    j.Key("polyline");
    j.Polyline(seg.polyline.data(), seg.polyline.size());
    j.Key("control_points");
    j.Polyline(seg.control_points.data(), seg.control_points.size());
    j.Close('}');
  }
  j.Close(']');
  j.Key("strands");
  j.Open('[');
  for (const auto& st : s.strands) {
    j.Open('{');
    j.Key("id");
    j.Int(st.id);
    j.Key("segments");
    j.Open('[');
    for (int id : st.segment_ids) j.Int(id);
    j.Close(']');
    j.Key("polyline");
    j.Polyline(st.polyline.data(), st.polyline.size());
    j.Close('}');
  }
  j.Close(']');
  j.Close('}');
  j.text += '\n';
  AtomicWriteFile(path, j.text);
}

Strands2D ReadStrands2D(const std::filesystem::path& path) {
  const std::string where = path.string();
  const Json j = ReadJsonFile(path);
  HAIRLAB_CHECK(j.is_object(), where, ": expected a JSON object");
  CheckKeys(j, {"format", "version", "sensor", "image_size", "segments", "strands"}, where);
  const std::string format = JsonString(JsonAt(j, "format", where), where + ": format");
  HAIRLAB_CHECK(format == "hairlab.strands2d", where,
                ": format must be \"hairlab.strands2d\", got \"", format, "\"");
  const int64_t version = JsonInt(JsonAt(j, "version", where), where + ": version");
  HAIRLAB_CHECK(version == 1, where, ": version must be 1, got ", version);
  Strands2D s;
  s.sensor = JsonString(JsonAt(j, "sensor", where), where + ": sensor");
  const Json& size = JsonAt(j, "image_size", where);
  HAIRLAB_CHECK(size.is_array() && size.size() == 2 && size[0].is_number_integer() &&
                    size[1].is_number_integer(),
                where, ": image_size must be [width, height]");
  const int64_t w = size[0].get<int64_t>(), h = size[1].get<int64_t>();
  HAIRLAB_CHECK(w > 0 && h > 0 && w <= 65536 && h <= 65536, where,
                ": image_size must be positive (at most 65536), got ", size.dump());
  s.image_width = static_cast<int>(w);
  s.image_height = static_cast<int>(h);
  const Json& segments = JsonAt(j, "segments", where);
  HAIRLAB_CHECK(segments.is_array(), where, ": segments must be a list");
  std::set<int> ids;
  for (size_t i = 0; i < segments.size(); ++i) {
    const std::string sw = StrCat(where, ": segments[", i, "]");
    const Json& js = segments[i];
    HAIRLAB_CHECK(js.is_object(), sw, " must be an object");
    CheckKeys(js, {"id", "polyline", "control_points"}, sw);
    Segment2D seg;
    seg.id = IntField(js, "id", sw);
    HAIRLAB_CHECK(ids.insert(seg.id).second, sw, ": segment id ", seg.id, " is used twice");
    seg.polyline = PolylineFromJson(JsonAt(js, "polyline", sw), sw + ".polyline");
    const auto cps = PolylineFromJson(JsonAt(js, "control_points", sw), sw + ".control_points");
    HAIRLAB_CHECK(cps.size() == kControlPointsPerSegment, sw, ".control_points must hold ",
                  kControlPointsPerSegment, " points, got ", cps.size());
    for (int k = 0; k < kControlPointsPerSegment; ++k) seg.control_points[k] = cps[k];
    s.segments.push_back(std::move(seg));
  }
  const Json& strands = JsonAt(j, "strands", where);
  HAIRLAB_CHECK(strands.is_array(), where, ": strands must be a list");
  std::set<int> strand_ids;
  for (size_t i = 0; i < strands.size(); ++i) {
    const std::string sw = StrCat(where, ": strands[", i, "]");
    const Json& js = strands[i];
    HAIRLAB_CHECK(js.is_object(), sw, " must be an object");
    CheckKeys(js, {"id", "segments", "polyline"}, sw);
    Strand2D st;
    st.id = IntField(js, "id", sw);
    HAIRLAB_CHECK(strand_ids.insert(st.id).second, sw, ": strand id ", st.id, " is used twice");
    const Json& seg_ids = JsonAt(js, "segments", sw);
    HAIRLAB_CHECK(seg_ids.is_array(), sw, ".segments must be a list of segment ids");
    for (size_t k = 0; k < seg_ids.size(); ++k) {
      const int64_t id = JsonInt(seg_ids[k], StrCat(sw, ".segments[", k, "]"));
      HAIRLAB_CHECK(id >= 0 && id <= INT32_MAX && ids.count(static_cast<int>(id)), sw,
                    ".segments[", k, "] = ", id, " is not a segment id");
      st.segment_ids.push_back(static_cast<int>(id));
    }
    st.polyline = PolylineFromJson(JsonAt(js, "polyline", sw), sw + ".polyline");
    s.strands.push_back(std::move(st));
  }
  return s;
}

}  // namespace hairlab
