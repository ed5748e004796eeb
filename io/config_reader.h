// ConfigReader: reads the fields of one YAML mapping into an Options struct, remembering which
// keys it read so that reject_unknown() can name a misspelt key. Every error is Error(kConfig)
// naming "<file>:<path>.<key>".
//
//   io::ConfigReader in(node, "configs/motion/cmu.yaml:dataset");
//   in.read("fps", options.fps);
//   in.reject_unknown();
#pragma once

#include <yaml-cpp/yaml.h>

#include <set>
#include <string>
#include <vector>

#include "io/core/error.h"

namespace reenact::io {

class ConfigReader {
 public:
  ConfigReader(const YAML::Node& node, std::string where);

  // Leaves `value` (the default) as is when the key is absent.
  template <typename T>
  void read(const std::string& key, T& value) {
    seen_.insert(key);
    const YAML::Node v = node_[key];
    if (!v) return;
    try {
      value = v.as<T>();
    } catch (const YAML::Exception& e) {
      throw Error(ErrorCode::kConfig, where_ + "." + key + ": cannot read '" + (v.IsScalar() ? v.Scalar() : "...") +
                                          "' as the expected type");
    }
  }
  // The node of a nested mapping or sequence (absent: an undefined node), marked as read.
  YAML::Node child(const std::string& key);
  void reject_unknown() const;
  const std::string& where() const { return where_; }

 private:
  YAML::Node node_;
  std::string where_;
  std::set<std::string> seen_;
};

// Loads a YAML file; Error(kConfig) naming the file and yaml-cpp's line/column on a syntax error.
YAML::Node load_yaml_file(const std::string& path);
// Parses YAML text (a config stored inside a model file); Error(kConfig) naming `where`.
YAML::Node load_yaml_text(const std::string& text, const std::string& where);

}  // namespace reenact::io
