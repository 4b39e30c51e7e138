#include "core/json_io.h"

#include <algorithm>
#include <limits>

#include "core/error.h"
#include "core/fs.h"

namespace hairlab {

Json ParseJson(const std::string& text, const std::string& where) {
  try {
    return Json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // Turn the byte offset into a line and column for people.
    const size_t byte = std::min<size_t>(e.byte, text.size());
    const size_t line = 1 + std::count(text.begin(), text.begin() + byte, '\n');
    const size_t last_newline = text.rfind('\n', byte == 0 ? 0 : byte - 1);
    const size_t column = last_newline == std::string::npos ? byte : byte - last_newline - 1;
    std::string what = e.what();
    const size_t colon = what.find("parse error");
    if (colon != std::string::npos) what = what.substr(colon);
    Fail(where, ":", line, ":", column, ": invalid JSON: ", what);
  } catch (const nlohmann::json::exception& e) {
    // A number beyond a double (1e999) is out_of_range, not a parse_error,
    // and carries no position; the message quotes the number.
    std::string what = e.what();
    const size_t bracket = what.find("] ");
    if (what.rfind("[json.exception.", 0) == 0 && bracket != std::string::npos)
      what = what.substr(bracket + 2);
    Fail(where, ": invalid JSON: ", what, " (numbers must fit a double)");
  }
}

Json ReadJsonFile(const std::filesystem::path& path) {
  return ParseJson(ReadFileBytes(path), path.string());
}

void WriteJsonFile(const std::filesystem::path& path, const Json& json) {
  AtomicWriteFile(path, json.dump(2) + "\n");
}

const Json& JsonAt(const Json& object, const std::string& key, const std::string& where) {
  if (!object.is_object()) Fail(where, ": expected an object");
  auto it = object.find(key);
  if (it == object.end()) Fail(where, ": missing key '", key, "'");
  return *it;
}

double JsonNumber(const Json& value, const std::string& where) {
  if (!value.is_number()) Fail(where, ": expected a number, got ", value.dump());
  return value.get<double>();
}

int64_t JsonInt(const Json& value, const std::string& where) {
  if (!value.is_number_integer()) Fail(where, ": expected an integer, got ", value.dump());
  // An unsigned value above INT64_MAX would wrap to a negative one.
  if (value.is_number_unsigned() &&
      value.get<uint64_t>() > static_cast<uint64_t>(std::numeric_limits<int64_t>::max()))
    Fail(where, ": expected an integer below 2^63, got ", value.dump());
  return value.get<int64_t>();
}

std::string JsonString(const Json& value, const std::string& where) {
  if (!value.is_string()) Fail(where, ": expected a string, got ", value.dump());
  return value.get<std::string>();
}

}  // namespace hairlab
