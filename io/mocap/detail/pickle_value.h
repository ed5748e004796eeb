// The values a pickle stream builds (io/mocap/detail/pickle.h), kept in one arena, PickleTree, and
// referred to by NodeId. An arena rather than a tree of owning pointers because pickles share and
// mutate objects through the memo (a dict is memoised, then filled by SETITEMS) and may even
// build cycles: indices give Python's reference semantics, and destroying a hostile, deeply
// nested or cyclic result never recurses.
//
// Bytes are not copied: a PyBytes or an ndarray's data is usually a slice of the pickle input,
// so the caller keeps that input alive as long as it reads the tree (ByteSlice::owner is set
// only where the machine had to make new bytes, e.g. protocol 2's latin-1 text).
//
//   const PyDict* d = tree.get_if<PyDict>(tree.root());
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace reenact::io::detail {

using NodeId = std::size_t;

struct ByteSlice {
  std::shared_ptr<const std::vector<uint8_t>> owner;  // null: points into the pickle input
  const uint8_t* data = nullptr;
  std::size_t size = 0;
};

struct PyNone {};
struct PyStr {
  std::string utf8;
};
struct PyBytes {  // bytes, bytearray, and protocol 0-2 byte strings (BINSTRING)
  ByteSlice bytes;
};
struct PyList {  // also set and frozenset (order as pickled)
  std::vector<NodeId> items;
};
struct PyTuple {
  std::vector<NodeId> items;
};
struct PyDict {  // also collections.OrderedDict; insertion order, keys unique
  std::vector<std::pair<NodeId, NodeId>> items;
};
struct PyDType {      // a numpy.dtype object
  std::string spec;   // constructor argument: "f4", "O8", "U5"
  std::string str;    // numpy's dtype.str once BUILD gave the byte order: "<f4", "|O", "<U5"
};
struct PyNdArray {
  std::string dtype;            // numpy's dtype.str: "<f4", ">f8", "|u1", "|O"
  std::vector<int64_t> shape;   // empty: 0-d
  bool fortran_order = false;   // data in column-major order
  ByteSlice data;               // the elements, unless dtype is "|O"
  std::vector<NodeId> objects;  // the elements of an object array, in storage order
  bool built = false;           // _reconstruct makes an empty shell; BUILD fills it
};
struct PyGlobal {  // a whitelisted callable or class, by its pickled name
  std::string module;
  std::string name;
};

using PyValue = std::variant<PyNone, bool, int64_t, double, PyStr, PyBytes, PyList, PyTuple, PyDict,
                             PyDType, PyNdArray, PyGlobal>;

// What a malformed pickle raises inside the machine; parse_pickle turns it into Error(kInput)
// naming the file and the byte offset.
struct PickleFault : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class PickleTree {
 public:
  // A deque: references returned by at() stay valid while more nodes are added.
  NodeId add(PyValue value);
  PyValue& at(NodeId id);
  const PyValue& at(NodeId id) const;
  template <typename T>
  const T* get_if(NodeId id) const {
    return std::get_if<T>(&at(id));
  }
  template <typename T>
  T* get_if(NodeId id) {
    return std::get_if<T>(&at(id));
  }
  std::size_t size() const { return nodes_.size(); }
  NodeId root() const { return root_; }
  void set_root(NodeId id) { root_ = id; }

  // For messages: "dict", "str 'abc'", "ndarray <f4 (2, 32, 3)".
  std::string describe(NodeId id) const;

 private:
  std::deque<PyValue> nodes_;
  NodeId root_ = 0;
};

// The bytes as a std::string (a key, a name).
std::string bytes_text(const ByteSlice& bytes);

// The text of a str, or of a byte string (Python 2 pickles keep names in BINSTRING); nullopt
// for anything else.
std::optional<std::string> text_of(const PickleTree& tree, NodeId id);

// Bytes per element of a numpy dtype.str ("<f4" → 4, "<U5" → 20); nullopt for "|O" and for
// dtypes this reader does not know.
std::optional<std::size_t> dtype_item_bytes(const std::string& dtype);

// Product of the dimensions; PickleFault on a negative dimension or overflow.
int64_t element_count(const std::vector<int64_t>& shape);

// "(2, 32, 3)", numpy's spelling.
std::string shape_text(const std::vector<int64_t>& shape);

}  // namespace reenact::io::detail
