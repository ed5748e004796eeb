#include "io/mocap/detail/pickle.h"

#include <cstring>
#include <unordered_map>

#include "io/mocap/detail/pickle_globals.h"
#include "io/core/error.h"

namespace reenact::io::detail {
namespace {

// Opcode bytes, as named in CPython's Lib/pickle.py.
enum Op : uint8_t {
  kMark = '(', kStop = '.', kPop = '0', kPopMark = '1', kDup = '2', kBinFloat = 'G', kBinInt = 'J',
  kBinInt1 = 'K', kBinInt2 = 'M', kNone = 'N', kReduce = 'R', kBinString = 'T', kShortBinString = 'U',
  kBinUnicode = 'X', kAppend = 'a', kBuild = 'b', kGlobal = 'c', kDict = 'd', kEmptyDict = '}',
  kAppends = 'e', kBinGet = 'h', kLongBinGet = 'j', kList = 'l', kEmptyList = ']', kBinPut = 'q',
  kLongBinPut = 'r', kSetItem = 's', kTuple = 't', kEmptyTuple = ')', kSetItems = 'u', kBinBytes = 'B',
  kShortBinBytes = 'C', kProto = 0x80, kNewObj = 0x81, kTuple1 = 0x85, kTuple2 = 0x86, kTuple3 = 0x87,
  kNewTrue = 0x88, kNewFalse = 0x89, kLong1 = 0x8a, kLong4 = 0x8b, kShortBinUnicode = 0x8c,
  kBinUnicode8 = 0x8d, kBinBytes8 = 0x8e, kEmptySet = 0x8f, kAddItems = 0x90, kFrozenSet = 0x91,
  kStackGlobal = 0x93, kMemoize = 0x94, kFrame = 0x95, kByteArray8 = 0x96,
};

class Machine {
 public:
  Machine(const uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  PickleTree run() {
    for (;;) {
      op_pos_ = pos_;
      const uint8_t op = u8();
      if (op == kStop) break;
      if (!(step_value(op) || step_container(op) || step_memo(op) || step_object(op)))
        throw PickleFault("unsupported opcode 0x" + hex(op));
    }
    tree_.set_root(pop());
    return std::move(tree_);
  }
  std::size_t op_pos() const { return op_pos_; }

 private:
  static std::string hex(uint8_t b) {
    const char* digits = "0123456789abcdef";
    return {digits[b >> 4], digits[b & 15]};
  }

  // --- input, every read bounds-checked ---
  const uint8_t* take(uint64_t n) {
    if (n > size_ - pos_) throw PickleFault("truncated: needs " + std::to_string(n) + " more bytes");
    const uint8_t* p = data_ + pos_;
    pos_ += static_cast<std::size_t>(n);
    return p;
  }
  uint8_t u8() { return *take(1); }
  uint64_t le(int bytes) {  // unsigned little-endian
    const uint8_t* p = take(bytes);
    uint64_t v = 0;
    for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
    return v;
  }
  std::string line() {  // GLOBAL's "module\n" and "name\n"
    if (pos_ >= size_) throw PickleFault("truncated: unterminated GLOBAL name");
    const void* nl = std::memchr(data_ + pos_, '\n', size_ - pos_);
    if (!nl) throw PickleFault("truncated: unterminated GLOBAL name");
    const std::size_t n = static_cast<const uint8_t*>(nl) - (data_ + pos_);
    std::string s(reinterpret_cast<const char*>(take(n)), n);
    take(1);
    return s;
  }
  ByteSlice slice(uint64_t n) { return ByteSlice{nullptr, take(n), static_cast<std::size_t>(n)}; }
  std::string text(uint64_t n) { return std::string(reinterpret_cast<const char*>(take(n)), n); }

  // --- stack: as in CPython, MARK opens a new stack that ops cannot reach below ---
  std::size_t floor() const { return marks_.empty() ? 0 : marks_.back(); }
  void push(PyValue v) { stack_.push_back(tree_.add(std::move(v))); }
  NodeId pop() {
    if (stack_.size() <= floor()) throw PickleFault("stack underflow");
    NodeId id = stack_.back();
    stack_.pop_back();
    return id;
  }
  NodeId top() const {
    if (stack_.size() <= floor()) throw PickleFault("stack underflow");
    return stack_.back();
  }
  std::vector<NodeId> pop_mark() {
    if (marks_.empty()) throw PickleFault("no MARK on the stack");
    std::vector<NodeId> items(stack_.begin() + static_cast<std::ptrdiff_t>(marks_.back()), stack_.end());
    stack_.resize(marks_.back());
    marks_.pop_back();
    return items;
  }
  std::vector<NodeId> pop_n(std::size_t n) {
    std::vector<NodeId> items(n);
    for (std::size_t i = n; i-- > 0;) items[i] = pop();
    return items;
  }

  bool step_value(uint8_t op);
  bool step_container(uint8_t op);
  bool step_memo(uint8_t op);
  bool step_object(uint8_t op);
  void push_long(uint64_t n);
  void append(NodeId list, const std::vector<NodeId>& items);
  std::string key_text(NodeId key) const;
  void set_items(NodeId dict, const std::vector<NodeId>& kv);
  void push_global(const std::string& module, const std::string& name);

  const uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0, op_pos_ = 0;
  PickleTree tree_;
  std::vector<NodeId> stack_;
  std::vector<std::size_t> marks_;
  std::unordered_map<uint64_t, NodeId> memo_;
  // Per dict: key → item index, so SETITEM replaces like Python and stays O(1) on big dicts.
  std::unordered_map<NodeId, std::unordered_map<std::string, std::size_t>> key_index_;
};

bool Machine::step_value(uint8_t op) {
  switch (op) {
    case kProto: {
      const uint8_t v = u8();
      if (v > 5) throw PickleFault("unsupported pickle protocol " + std::to_string(v));
      return true;
    }
    case kFrame: {  // a buffering hint only; its length must still fit the input
      const uint64_t n = le(8);
      if (n > size_ - pos_) throw PickleFault("truncated: frame of " + std::to_string(n) + " bytes");
      return true;
    }
    case kNone: push(PyNone{}); return true;
    case kNewTrue: push(true); return true;
    case kNewFalse: push(false); return true;
    case kBinInt: push(static_cast<int64_t>(static_cast<int32_t>(le(4)))); return true;
    case kBinInt1: push(static_cast<int64_t>(u8())); return true;
    case kBinInt2: push(static_cast<int64_t>(le(2))); return true;
    case kLong1: push_long(u8()); return true;
    case kLong4: push_long(le(4)); return true;
    case kBinFloat: {  // big-endian IEEE double
      uint64_t bits = 0;
      for (const uint8_t* p = take(8), *e = p + 8; p != e; ++p) bits = (bits << 8) | *p;
      double d;
      std::memcpy(&d, &bits, sizeof d);
      push(d);
      return true;
    }
    case kShortBinUnicode: push(PyStr{text(u8())}); return true;
    case kBinUnicode: push(PyStr{text(le(4))}); return true;
    case kBinUnicode8: push(PyStr{text(le(8))}); return true;
    case kShortBinBytes: case kShortBinString: push(PyBytes{slice(u8())}); return true;
    case kBinBytes: push(PyBytes{slice(le(4))}); return true;
    case kBinBytes8: case kByteArray8: push(PyBytes{slice(le(8))}); return true;
    case kBinString: {
      const auto n = static_cast<int32_t>(le(4));
      if (n < 0) throw PickleFault("negative BINSTRING length");
      push(PyBytes{slice(static_cast<uint64_t>(n))});
      return true;
    }
    default: return false;
  }
}

void Machine::push_long(uint64_t n) {  // little-endian two's complement of n bytes
  if (n > 8) throw PickleFault("integer of " + std::to_string(n) + " bytes does not fit int64");
  const uint8_t* p = take(n);
  uint64_t v = 0;
  for (uint64_t i = n; i-- > 0;) v = (v << 8) | p[i];
  if (n > 0 && n < 8 && (p[n - 1] & 0x80)) v |= ~uint64_t{0} << (8 * n);  // sign-extend
  push(static_cast<int64_t>(v));
}

bool Machine::step_container(uint8_t op) {
  switch (op) {
    case kMark: marks_.push_back(stack_.size()); return true;
    case kPop: pop(); return true;
    case kPopMark: pop_mark(); return true;
    case kDup: stack_.push_back(top()); return true;
    case kEmptyTuple: push(PyTuple{}); return true;
    case kTuple: push(PyTuple{pop_mark()}); return true;
    case kTuple1: case kTuple2: case kTuple3: push(PyTuple{pop_n(op - kTuple1 + 1)}); return true;
    case kEmptyList: case kEmptySet: push(PyList{}); return true;
    case kList: case kFrozenSet: push(PyList{pop_mark()}); return true;
    case kAppend: {
      const NodeId item = pop();
      append(top(), {item});
      return true;
    }
    case kAppends: case kAddItems: {
      const std::vector<NodeId> items = pop_mark();
      append(top(), items);
      return true;
    }
    case kEmptyDict: push(PyDict{}); return true;
    case kDict: {
      const std::vector<NodeId> kv = pop_mark();
      push(PyDict{});
      set_items(top(), kv);
      return true;
    }
    case kSetItem: {
      const std::vector<NodeId> kv = pop_n(2);
      set_items(top(), kv);
      return true;
    }
    case kSetItems: {
      const std::vector<NodeId> kv = pop_mark();
      set_items(top(), kv);
      return true;
    }
    default: return false;
  }
}

void Machine::append(NodeId list, const std::vector<NodeId>& items) {
  auto* l = tree_.get_if<PyList>(list);
  if (!l) throw PickleFault("cannot append to " + tree_.describe(list));
  l->items.insert(l->items.end(), items.begin(), items.end());
}

// The key under which Python would find `key` again: equality of the hashable scalars. Tuple and
// float keys are kept as they come ("" = not indexed); lists, dicts and arrays are unhashable.
std::string Machine::key_text(NodeId key) const {
  const PyValue& v = tree_.at(key);
  if (const auto* s = std::get_if<PyStr>(&v)) return "s" + s->utf8;
  if (const auto* b = std::get_if<PyBytes>(&v)) return "b" + bytes_text(b->bytes);
  if (const auto* n = std::get_if<int64_t>(&v)) return "i" + std::to_string(*n);
  if (const auto* t = std::get_if<bool>(&v)) return *t ? "i1" : "i0";  // True == 1 in Python
  if (std::holds_alternative<PyNone>(v)) return "n";
  if (std::holds_alternative<PyTuple>(v) || std::holds_alternative<double>(v)) return "";
  throw PickleFault("unhashable dict key " + tree_.describe(key));
}

void Machine::set_items(NodeId dict, const std::vector<NodeId>& kv) {
  auto* d = tree_.get_if<PyDict>(dict);
  if (!d) throw PickleFault("cannot set items of " + tree_.describe(dict));
  if (kv.size() % 2) throw PickleFault("odd number of items for a dict");
  auto [entry, fresh] = key_index_.try_emplace(dict);
  auto& index = entry->second;
  if (fresh)  // a dict made by dict(pairs) / OrderedDict(pairs) already has items
    for (std::size_t i = 0; i < d->items.size(); ++i)
      if (std::string k = key_text(d->items[i].first); !k.empty()) index.emplace(std::move(k), i);
  for (std::size_t i = 0; i < kv.size(); i += 2) {
    std::string k = key_text(kv[i]);
    auto found = k.empty() ? index.end() : index.find(k);
    if (found != index.end()) {
      d->items[found->second].second = kv[i + 1];
      continue;
    }
    if (!k.empty()) index.emplace(std::move(k), d->items.size());
    d->items.emplace_back(kv[i], kv[i + 1]);
  }
}

bool Machine::step_memo(uint8_t op) {
  switch (op) {
    case kBinPut: memo_[u8()] = top(); return true;
    case kLongBinPut: memo_[le(4)] = top(); return true;
    case kMemoize: {
      const uint64_t key = memo_.size();
      memo_[key] = top();
      return true;
    }
    case kBinGet: case kLongBinGet: {
      const uint64_t key = op == kBinGet ? u8() : le(4);
      auto found = memo_.find(key);
      if (found == memo_.end()) throw PickleFault("memo key " + std::to_string(key) + " was never stored");
      stack_.push_back(found->second);
      return true;
    }
    default: return false;
  }
}

void Machine::push_global(const std::string& module, const std::string& name) {
  std::optional<PyGlobal> g = resolve_global(module, name);
  if (!g)
    throw PickleFault("forbidden global '" + module + "." + name +
                      "': only numpy arrays and plain containers may be unpickled");
  push(std::move(*g));
}

bool Machine::step_object(uint8_t op) {
  switch (op) {
    case kGlobal: {
      const std::string module = line();
      push_global(module, line());
      return true;
    }
    case kStackGlobal: {
      const NodeId name = pop(), module = pop();
      const auto* m = tree_.get_if<PyStr>(module);
      const auto* n = tree_.get_if<PyStr>(name);
      if (!m || !n) throw PickleFault("STACK_GLOBAL needs two str");
      push_global(m->utf8, n->utf8);
      return true;
    }
    case kReduce: case kNewObj: {
      const NodeId args = pop(), callable = pop();
      const auto* g = tree_.get_if<PyGlobal>(callable);
      const auto* t = tree_.get_if<PyTuple>(args);
      if (!g) throw PickleFault("cannot call " + tree_.describe(callable));
      if (!t) throw PickleFault("call arguments must be a tuple, got " + tree_.describe(args));
      const std::vector<NodeId> items = t->items;  // copy: the call adds nodes
      stack_.push_back(call_global(tree_, *g, items));
      return true;
    }
    case kBuild: {
      const NodeId state = pop();
      build_object(tree_, top(), state);
      return true;
    }
    default: return false;
  }
}

}  // namespace

PickleTree parse_pickle(const uint8_t* data, std::size_t size, const std::string& where) {
  Machine machine(data, size);
  try {
    return machine.run();
  } catch (const PickleFault& e) {
    throw Error(ErrorCode::kInput, "'" + where + "': cannot read pickle at byte " +
                                       std::to_string(machine.op_pos()) + ": " + e.what());
  } catch (const std::bad_alloc&) {
    throw Error(ErrorCode::kInput, "'" + where + "': pickle too large to hold in memory");
  }
}

}  // namespace reenact::io::detail
