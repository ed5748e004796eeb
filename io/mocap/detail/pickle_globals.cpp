#include "io/mocap/detail/pickle_globals.h"

#include <algorithm>
#include <cctype>

namespace reenact::io::detail {
namespace {

using Args = std::vector<NodeId>;
using Handler = NodeId (*)(PickleTree&, const Args&);

std::string where(const PyGlobal& g) { return g.module + "." + g.name; }

void expect_arity(const Args& args, std::size_t lo, std::size_t hi, const char* fn) {
  if (args.size() < lo || args.size() > hi)
    throw PickleFault(std::string(fn) + "() called with " + std::to_string(args.size()) + " arguments");
}

const std::vector<NodeId>* sequence_items(const PickleTree& tree, NodeId id) {
  if (const auto* t = tree.get_if<PyTuple>(id)) return &t->items;
  if (const auto* l = tree.get_if<PyList>(id)) return &l->items;
  return nullptr;
}

std::string text_arg(const PickleTree& tree, NodeId id, const char* what) {
  std::optional<std::string> s = text_of(tree, id);
  if (!s) throw PickleFault(std::string(what) + " must be a string, got " + tree.describe(id));
  return *s;
}

// protocol 0-2 write bytes b as _codecs.encode(b.decode('latin-1'), 'latin-1'), and numpy accepts
// ndarray data as latin-1 text: decode the UTF-8 we hold back into the original bytes.
ByteSlice latin1_bytes(const std::string& utf8) {
  auto out = std::make_shared<std::vector<uint8_t>>();
  out->reserve(utf8.size());
  for (std::size_t i = 0; i < utf8.size();) {
    const auto c = static_cast<uint8_t>(utf8[i]);
    if (c < 0x80) {
      out->push_back(c), i += 1;
    } else if ((c & 0xE0) == 0xC0 && i + 1 < utf8.size() && (utf8[i + 1] & 0xC0) == 0x80 && c >= 0xC2 && c <= 0xC3) {
      out->push_back(static_cast<uint8_t>(((c & 0x1F) << 6) | (utf8[i + 1] & 0x3F))), i += 2;
    } else {
      throw PickleFault("text is not latin-1 (byte " + std::to_string(i) + ")");
    }
  }
  return ByteSlice{out, out->data(), out->size()};
}

ByteSlice bytes_arg(const PickleTree& tree, NodeId id, const char* what) {
  if (const auto* b = tree.get_if<PyBytes>(id)) return b->bytes;
  if (const auto* s = tree.get_if<PyStr>(id)) return latin1_bytes(s->utf8);
  throw PickleFault(std::string(what) + " must be bytes, got " + tree.describe(id));
}

std::vector<int64_t> shape_arg(const PickleTree& tree, NodeId id) {
  const std::vector<NodeId>* items = sequence_items(tree, id);
  if (!items) throw PickleFault("array shape must be a tuple, got " + tree.describe(id));
  std::vector<int64_t> shape;
  for (NodeId d : *items) {
    const auto* n = tree.get_if<int64_t>(d);
    if (!n) throw PickleFault("array dimension must be an int, got " + tree.describe(d));
    shape.push_back(*n);
  }
  element_count(shape);  // rejects negative and overflowing shapes
  return shape;
}

const PyDType& dtype_arg(const PickleTree& tree, NodeId id) {
  const auto* d = tree.get_if<PyDType>(id);
  if (!d) throw PickleFault("expected a numpy dtype, got " + tree.describe(id));
  if (d->str.empty()) throw PickleFault("numpy dtype '" + d->spec + "' used before its state was set");
  return *d;
}

// Checks that `data` holds exactly the elements of `array` and stores it there.
void fill_array(PyNdArray& array, const ByteSlice& data) {
  std::optional<std::size_t> item = dtype_item_bytes(array.dtype);
  if (!item) throw PickleFault("unsupported numpy dtype '" + array.dtype + "'");
  const auto count = static_cast<uint64_t>(element_count(array.shape));
  if (count > data.size / *item || count * *item != data.size)
    throw PickleFault("array " + array.dtype + " " + shape_text(array.shape) + " needs " +
                      std::to_string(count) + " x " + std::to_string(*item) + " bytes, got " +
                      std::to_string(data.size));
  array.data = data;
  array.built = true;
}

NodeId call_reconstruct(PickleTree& tree, const Args& args) {
  expect_arity(args, 3, 3, "_reconstruct");
  const auto* cls = tree.get_if<PyGlobal>(args[0]);
  if (!cls || cls->module != "numpy" || cls->name != "ndarray")
    throw PickleFault("_reconstruct of " + tree.describe(args[0]) + ", expected numpy.ndarray");
  return tree.add(PyNdArray{});  // an empty shell; BUILD gives shape, dtype and data
}

NodeId call_dtype(PickleTree& tree, const Args& args) {
  expect_arity(args, 1, 3, "dtype");
  PyDType d;
  d.spec = text_arg(tree, args[0], "dtype spec");
  return tree.add(std::move(d));
}

NodeId call_scalar(PickleTree& tree, const Args& args) {  // numpy scalar: a 0-d array
  expect_arity(args, 2, 2, "scalar");
  PyNdArray a;
  a.dtype = dtype_arg(tree, args[0]).str;
  fill_array(a, bytes_arg(tree, args[1], "scalar data"));
  return tree.add(std::move(a));
}

NodeId call_frombuffer(PickleTree& tree, const Args& args) {  // protocol 5's ndarray
  expect_arity(args, 4, 4, "_frombuffer");
  PyNdArray a;
  a.dtype = dtype_arg(tree, args[1]).str;
  a.shape = shape_arg(tree, args[2]);
  const std::string order = text_arg(tree, args[3], "array order");
  if (order != "C" && order != "F") throw PickleFault("array order '" + order + "', expected 'C' or 'F'");
  a.fortran_order = order == "F";
  fill_array(a, bytes_arg(tree, args[0], "array buffer"));
  return tree.add(std::move(a));
}

NodeId call_encode(PickleTree& tree, const Args& args) {
  expect_arity(args, 1, 2, "_codecs.encode");
  std::string encoding = args.size() == 2 ? text_arg(tree, args[1], "encoding") : "utf-8";
  std::transform(encoding.begin(), encoding.end(), encoding.begin(), [](unsigned char c) { return std::tolower(c); });
  if (encoding != "latin1" && encoding != "latin-1" && encoding != "iso-8859-1")
    throw PickleFault("_codecs.encode to '" + encoding + "', only latin-1 is supported");
  const auto* s = tree.get_if<PyStr>(args[0]);
  if (!s) throw PickleFault("_codecs.encode of " + tree.describe(args[0]));
  return tree.add(PyBytes{latin1_bytes(s->utf8)});
}

NodeId call_bytes(PickleTree& tree, const Args& args) {  // bytes() / bytearray(): copies of a buffer
  expect_arity(args, 0, 2, "bytes");
  if (args.empty()) return tree.add(PyBytes{});
  if (args.size() == 2) return call_encode(tree, args);  // bytearray(text, 'latin-1')
  return tree.add(PyBytes{bytes_arg(tree, args[0], "bytes argument")});
}

NodeId call_sequence(PickleTree& tree, const Args& args, bool tuple) {
  expect_arity(args, 0, 1, "list");
  std::vector<NodeId> items;
  if (!args.empty()) {
    const std::vector<NodeId>* from = sequence_items(tree, args[0]);
    if (!from) throw PickleFault("cannot make a sequence from " + tree.describe(args[0]));
    items = *from;
  }
  return tuple ? tree.add(PyTuple{std::move(items)}) : tree.add(PyList{std::move(items)});
}

NodeId call_list(PickleTree& tree, const Args& args) { return call_sequence(tree, args, false); }
NodeId call_tuple(PickleTree& tree, const Args& args) { return call_sequence(tree, args, true); }

NodeId call_dict(PickleTree& tree, const Args& args) {  // dict(), OrderedDict(), dict(pairs)
  expect_arity(args, 0, 1, "dict");
  PyDict d;
  if (!args.empty()) {
    const std::vector<NodeId>* pairs = sequence_items(tree, args[0]);
    if (!pairs) throw PickleFault("cannot make a dict from " + tree.describe(args[0]));
    for (NodeId p : *pairs) {
      const std::vector<NodeId>* kv = sequence_items(tree, p);
      if (!kv || kv->size() != 2) throw PickleFault("dict item " + tree.describe(p) + " is not a pair");
      d.items.emplace_back((*kv)[0], (*kv)[1]);
    }
  }
  return tree.add(std::move(d));
}

NodeId not_callable(PickleTree&, const Args&) { throw PickleFault("numpy.ndarray cannot be called directly"); }

struct Callable {
  const char* module;
  const char* name;
  Handler handler;
};

const Callable kWhitelist[] = {
    {"numpy.core.multiarray", "_reconstruct", call_reconstruct},
    {"numpy.core.multiarray", "scalar", call_scalar},
    {"numpy.core.numeric", "_frombuffer", call_frombuffer},
    {"numpy", "ndarray", not_callable},  // only passed to _reconstruct
    {"numpy", "dtype", call_dtype},
    {"_codecs", "encode", call_encode},
    {"builtins", "bytes", call_bytes},
    {"builtins", "bytearray", call_bytes},
    {"builtins", "list", call_list},
    {"builtins", "tuple", call_tuple},
    {"builtins", "set", call_list},
    {"builtins", "frozenset", call_list},
    {"builtins", "dict", call_dict},
    {"collections", "OrderedDict", call_dict},
};

const Callable* find_callable(const PyGlobal& g) {
  for (const Callable& c : kWhitelist)
    if (g.module == c.module && g.name == c.name) return &c;
  return nullptr;
}

// dtype.__setstate__: (version, byteorder, subarray, names, fields, elsize, alignment, flags[, metadata]).
void build_dtype(PickleTree& tree, PyDType& dtype, NodeId state) {
  const auto* t = tree.get_if<PyTuple>(state);
  if (!t || t->items.size() < 8) throw PickleFault("dtype state " + tree.describe(state) + ", expected 8+ items");
  for (std::size_t i = 2; i <= 4; ++i)
    if (!tree.get_if<PyNone>(t->items[i])) throw PickleFault("structured dtypes are not supported");
  const std::string order = text_arg(tree, t->items[1], "dtype byte order");
  if (order != "<" && order != ">" && order != "|") throw PickleFault("dtype byte order '" + order + "'");
  const std::string& spec = dtype.spec;
  if (spec.empty()) throw PickleFault("empty dtype spec");
  dtype.str = spec[0] == 'O' ? "|O" : order + spec;  // numpy spells object dtype "|O", not "|O8"
}

// ndarray.__setstate__: ([version,] shape, dtype, is_fortran, data); data is a list for "|O".
void build_array(PickleTree& tree, PyNdArray& array, NodeId state) {
  const auto* t = tree.get_if<PyTuple>(state);
  if (!t || (t->items.size() != 4 && t->items.size() != 5))
    throw PickleFault("ndarray state " + tree.describe(state) + ", expected 4 or 5 items");
  const std::vector<NodeId> s(t->items.end() - 4, t->items.end());  // copy: tree may grow below
  array.shape = shape_arg(tree, s[0]);
  array.dtype = dtype_arg(tree, s[1]).str;
  const auto* fortran_bool = tree.get_if<bool>(s[2]);
  const auto* fortran_int = tree.get_if<int64_t>(s[2]);
  if (!fortran_bool && !fortran_int) throw PickleFault("ndarray order flag " + tree.describe(s[2]));
  array.fortran_order = fortran_bool ? *fortran_bool : *fortran_int != 0;
  if (array.dtype != "|O") return fill_array(array, bytes_arg(tree, s[3], "ndarray data"));
  const auto* objects = tree.get_if<PyList>(s[3]);
  if (!objects) throw PickleFault("object array data " + tree.describe(s[3]) + ", expected a list");
  if (static_cast<int64_t>(objects->items.size()) != element_count(array.shape))
    throw PickleFault("object array " + shape_text(array.shape) + " has " + std::to_string(objects->items.size()) +
                      " elements");
  array.objects = objects->items;
  array.built = true;
}

}  // namespace

std::optional<PyGlobal> resolve_global(const std::string& module, const std::string& name) {
  PyGlobal g{module, name};
  if (module == "__builtin__") g.module = "builtins";
  if (module == "numpy._core.multiarray") g.module = "numpy.core.multiarray";
  if (module == "numpy._core.numeric") g.module = "numpy.core.numeric";
  if (!find_callable(g)) return std::nullopt;
  return g;
}

NodeId call_global(PickleTree& tree, const PyGlobal& callable, const std::vector<NodeId>& args) {
  const Callable* c = find_callable(callable);
  if (!c) throw PickleFault("call of non-whitelisted " + where(callable));
  return c->handler(tree, args);
}

void build_object(PickleTree& tree, NodeId object, NodeId state) {
  PyValue& target = tree.at(object);  // stable: the tree is a deque
  if (auto* d = std::get_if<PyDType>(&target)) return build_dtype(tree, *d, state);
  if (auto* a = std::get_if<PyNdArray>(&target)) {
    if (a->built) throw PickleFault("ndarray state set twice");
    return build_array(tree, *a, state);
  }
  if (std::holds_alternative<PyDict>(target) && tree.get_if<PyNone>(state)) return;
  throw PickleFault("cannot set the state of " + tree.describe(object));
}

}  // namespace reenact::io::detail
