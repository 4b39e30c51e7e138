// JSON files: reading with errors that name the file and the line, writing
// atomically with stable formatting (2-space indent, keys in a fixed order),
// so two runs that compute the same thing write the same bytes.
#pragma once

#include <filesystem>

#include <nlohmann/json.hpp>

namespace hairlab {

using Json = nlohmann::ordered_json;

Json ReadJsonFile(const std::filesystem::path& path);
void WriteJsonFile(const std::filesystem::path& path, const Json& json);
// Parses text; `where` names the source in errors.
Json ParseJson(const std::string& text, const std::string& where);

// Typed access with errors naming `where` (a file, plus the key path).
const Json& JsonAt(const Json& object, const std::string& key, const std::string& where);
double JsonNumber(const Json& value, const std::string& where);
int64_t JsonInt(const Json& value, const std::string& where);
std::string JsonString(const Json& value, const std::string& where);

}  // namespace hairlab
