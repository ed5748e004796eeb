#include "pose/detail/graph_attr.h"

#include <array>
#include <charconv>
#include <stdexcept>

#include "io/core/error.h"

namespace reenact::pose::detail {

namespace {

[[noreturn]] void bad_attr(const NodeDef& node, const std::string& key, const std::string& why) {
  throw Error(ErrorCode::kModel, node.where("attribute '" + key + "' " + why));
}

// Protobuf JSON writes int64 as a string but int32 as a number; accept both.
int64_t json_int(const nlohmann::ordered_json& v) {
  if (v.is_string()) {  // the whole string: stoll would take "12abc" as 12
    const std::string text = v.get<std::string>();
    int64_t x = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), x);
    if (ec != std::errc() || end != text.data() + text.size()) throw std::invalid_argument("'" + text + "' is not an integer");
    return x;
  }
  return v.get<int64_t>();
}

}  // namespace

std::string base64_decode(const std::string& text) {
  static const std::array<int, 256> table = [] {
    std::array<int, 256> t{};
    t.fill(-1);
    const std::string chars = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    for (size_t i = 0; i < chars.size(); ++i) t[static_cast<unsigned char>(chars[i])] = static_cast<int>(i);
    t['-'] = 62;  // URL-safe alphabet
    t['_'] = 63;
    return t;
  }();
  std::string out;
  int bits = 0;
  uint32_t buffer = 0;  // only the bits not yet output are kept (a growing int overflowed: found by fuzzing)
  for (char c : text) {
    if (c == '=') break;
    const int v = table[static_cast<unsigned char>(c)];
    if (v < 0) throw std::invalid_argument("invalid base64 character");
    buffer = ((buffer << 6) | static_cast<uint32_t>(v)) & 0x3FFFu;
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<char>((buffer >> bits) & 0xFF));
    }
  }
  return out;
}

TensorRef parse_tensor_ref(const std::string& text) {
  TensorRef ref;
  const size_t colon = text.rfind(':');
  if (colon != std::string::npos && colon + 1 < text.size() &&
      text.find_first_not_of("0123456789", colon + 1) == std::string::npos) {
    ref.node = text.substr(0, colon);
    const auto [end, ec] = std::from_chars(text.data() + colon + 1, text.data() + text.size(), ref.index);
    if (ec != std::errc()) throw std::invalid_argument("output index out of range");
  } else {
    ref.node = text;
  }
  return ref;
}

NodeDef parse_node(const nlohmann::ordered_json& node, const std::string& file) {
  NodeDef def;
  def.file = file;
  if (!node.is_object() || !node.contains("name") || !node["name"].is_string() || !node.contains("op") ||
      !node["op"].is_string())
    throw Error(ErrorCode::kModel, "'" + file + "': a modelTopology node lacks a string 'name' or 'op'");
  def.name = node["name"].get<std::string>();
  def.op = node["op"].get<std::string>();
  if (node.contains("input")) {
    if (!node["input"].is_array()) throw Error(ErrorCode::kModel, def.where("'input' is not a list"));
    for (const auto& in : node["input"]) {
      if (!in.is_string()) throw Error(ErrorCode::kModel, def.where("an input is not a string"));
      const std::string text = in.get<std::string>();
      if (!text.empty() && text[0] == '^') continue;  // control dependency: no data
      try {
        def.inputs.push_back(parse_tensor_ref(text));
      } catch (const std::invalid_argument& e) {
        throw Error(ErrorCode::kModel, def.where("input '" + text + "': " + e.what()));
      }
    }
  }
  if (node.contains("attr")) def.attr = node["attr"];
  return def;
}

std::string NodeDef::where(const std::string& what) const {
  return "'" + file + "': node '" + name + "' (" + op + "): " + what;
}

bool NodeDef::has_attr(const std::string& key) const { return attr.is_object() && attr.contains(key); }

std::string NodeDef::attr_string(const std::string& key, const std::string& fallback) const {
  if (!has_attr(key)) return fallback;
  const auto& v = attr[key];
  if (!v.contains("s")) bad_attr(*this, key, "is not a string");
  try {
    return base64_decode(v["s"].get<std::string>());
  } catch (const std::exception& e) {
    bad_attr(*this, key, std::string("is not valid base64: ") + e.what());
  }
}

std::vector<std::string> NodeDef::attr_strings(const std::string& key) const {
  std::vector<std::string> out;
  if (!has_attr(key)) return out;
  try {
    const auto& list = attr[key].at("list");
    if (!list.contains("s")) return out;
    for (const auto& s : list["s"]) out.push_back(base64_decode(s.get<std::string>()));
  } catch (const std::exception& e) {
    bad_attr(*this, key, std::string("is not a list of strings: ") + e.what());
  }
  return out;
}

int64_t NodeDef::attr_int(const std::string& key, int64_t fallback) const {
  if (!has_attr(key)) return fallback;
  try {
    return json_int(attr[key].at("i"));
  } catch (const std::exception& e) {
    bad_attr(*this, key, std::string("is not an int: ") + e.what());
  }
}

std::vector<int64_t> NodeDef::attr_ints(const std::string& key) const {
  std::vector<int64_t> out;
  if (!has_attr(key)) return out;
  try {
    const auto& list = attr[key].at("list");
    if (!list.contains("i")) return out;
    for (const auto& i : list["i"]) out.push_back(json_int(i));
  } catch (const std::exception& e) {
    bad_attr(*this, key, std::string("is not a list of ints: ") + e.what());
  }
  return out;
}

bool NodeDef::attr_bool(const std::string& key, bool fallback) const {
  if (!has_attr(key)) return fallback;
  const auto& v = attr[key];
  if (!v.contains("b")) return false;  // protobuf JSON omits false
  if (!v["b"].is_boolean()) bad_attr(*this, key, "is not a bool");
  return v["b"].get<bool>();
}

float NodeDef::attr_float(const std::string& key, float fallback) const {
  if (!has_attr(key)) return fallback;
  const auto& v = attr[key];
  if (!v.contains("f")) return 0.f;
  if (!v["f"].is_number()) bad_attr(*this, key, "is not a float");
  return v["f"].get<float>();
}

std::string NodeDef::attr_type(const std::string& key, const std::string& fallback) const {
  if (!has_attr(key)) return fallback;
  const auto& v = attr[key];
  if (!v.contains("type") || !v["type"].is_string()) bad_attr(*this, key, "is not a type");
  return v["type"].get<std::string>();
}

}  // namespace reenact::pose::detail
