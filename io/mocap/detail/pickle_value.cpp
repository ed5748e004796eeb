#include "io/mocap/detail/pickle_value.h"

#include <limits>

namespace reenact::io::detail {

NodeId PickleTree::add(PyValue value) {
  nodes_.push_back(std::move(value));
  return nodes_.size() - 1;
}

PyValue& PickleTree::at(NodeId id) {
  if (id >= nodes_.size()) throw PickleFault("internal: node " + std::to_string(id) + " out of range");
  return nodes_[id];
}

const PyValue& PickleTree::at(NodeId id) const {
  if (id >= nodes_.size()) throw PickleFault("internal: node " + std::to_string(id) + " out of range");
  return nodes_[id];
}

std::string PickleTree::describe(NodeId id) const {
  struct Describe {
    std::string operator()(const PyNone&) const { return "None"; }
    std::string operator()(bool b) const { return b ? "True" : "False"; }
    std::string operator()(int64_t i) const { return "int " + std::to_string(i); }
    std::string operator()(double d) const { return "float " + std::to_string(d); }
    std::string operator()(const PyStr& s) const {
      return "str '" + (s.utf8.size() > 40 ? s.utf8.substr(0, 40) + "..." : s.utf8) + "'";
    }
    std::string operator()(const PyBytes& b) const { return "bytes (" + std::to_string(b.bytes.size) + ")"; }
    std::string operator()(const PyList& l) const { return "list of " + std::to_string(l.items.size()); }
    std::string operator()(const PyTuple& t) const { return "tuple of " + std::to_string(t.items.size()); }
    std::string operator()(const PyDict& d) const { return "dict of " + std::to_string(d.items.size()); }
    std::string operator()(const PyDType& d) const { return "dtype " + (d.str.empty() ? d.spec : d.str); }
    std::string operator()(const PyNdArray& a) const { return "ndarray " + a.dtype + " " + shape_text(a.shape); }
    std::string operator()(const PyGlobal& g) const { return g.module + "." + g.name; }
  };
  return std::visit(Describe{}, at(id));
}

std::string bytes_text(const ByteSlice& bytes) {
  return bytes.size ? std::string(reinterpret_cast<const char*>(bytes.data), bytes.size) : std::string();
}

std::optional<std::string> text_of(const PickleTree& tree, NodeId id) {
  if (const auto* s = tree.get_if<PyStr>(id)) return s->utf8;
  if (const auto* b = tree.get_if<PyBytes>(id)) return bytes_text(b->bytes);
  return std::nullopt;
}

std::optional<std::size_t> dtype_item_bytes(const std::string& dtype) {
  // dtype.str is byte order, kind, size: "<f4", "|b1", "<U5" (size in characters for U).
  if (dtype.size() < 3 || dtype.size() > 12) return std::nullopt;
  const char kind = dtype[1];
  if (std::string("biufcSUV").find(kind) == std::string::npos) return std::nullopt;
  std::size_t n = 0;
  for (std::size_t i = 2; i < dtype.size(); ++i) {
    if (dtype[i] < '0' || dtype[i] > '9') return std::nullopt;
    n = n * 10 + static_cast<std::size_t>(dtype[i] - '0');
  }
  if (n == 0) return std::nullopt;
  return kind == 'U' ? 4 * n : n;
}

int64_t element_count(const std::vector<int64_t>& shape) {
  int64_t n = 1;
  for (int64_t d : shape) {
    if (d < 0) throw PickleFault("negative dimension in shape " + shape_text(shape));
    if (d != 0 && n > std::numeric_limits<int64_t>::max() / d)
      throw PickleFault("shape " + shape_text(shape) + " is too large");
    n *= d;
  }
  return n;
}

std::string shape_text(const std::vector<int64_t>& shape) {
  std::string s = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + (shape.size() == 1 ? ",)" : ")");
}

}  // namespace reenact::io::detail
