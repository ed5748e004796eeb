#include "io/config_reader.h"

#include <filesystem>

namespace reenact::io {

ConfigReader::ConfigReader(const YAML::Node& node, std::string where) : node_(node), where_(std::move(where)) {
  if (node_ && !node_.IsMap()) throw Error(ErrorCode::kConfig, where_ + ": expected a mapping of key: value");
}

YAML::Node ConfigReader::child(const std::string& key) {
  seen_.insert(key);
  return node_[key];
}

void ConfigReader::reject_unknown() const {
  if (!node_) return;
  for (const auto& item : node_) {
    // A YAML complex key ("? [a, b]: ...") is no name (as<string> would throw yaml-cpp's own
    // exception past every caller; found by fuzzing).
    if (!item.first.IsScalar())
      throw Error(ErrorCode::kConfig, where_ + ": line " + std::to_string(item.first.Mark().line + 1) +
                                          ": a key must be a plain name, not a list or mapping");
    const std::string key = item.first.as<std::string>();
    if (!seen_.count(key)) {
      std::string known;
      for (const auto& k : seen_) known += (known.empty() ? "" : ", ") + k;
      throw Error(ErrorCode::kConfig, where_ + ": unknown key '" + key + "' (known: " + known + ")");
    }
  }
}

YAML::Node load_yaml_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw Error(ErrorCode::kConfig, "config '" + path + "': no such file");
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::ParserException& e) {
    throw Error(ErrorCode::kConfig, "config '" + path + "' line " + std::to_string(e.mark.line + 1) + ", column " +
                                        std::to_string(e.mark.column + 1) + ": " + e.msg);
  } catch (const YAML::Exception& e) {
    throw Error(ErrorCode::kConfig, "config '" + path + "': " + e.msg);
  }
}

YAML::Node load_yaml_text(const std::string& text, const std::string& where) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(ErrorCode::kConfig, where + ": not valid YAML: " + e.what());
  }
}

}  // namespace reenact::io
