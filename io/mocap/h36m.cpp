#include "io/mocap/h36m.h"

#include <algorithm>
#include <cctype>
#include <cstring>

#include "io/mocap/detail/pickle.h"
#include "io/core/error.h"
#include "io/npz.h"

namespace reenact::io {
namespace {

using namespace io::detail;

constexpr const char* kKey = "positions_3d";
constexpr int kPoints = 32;
constexpr double kFps = 50.0;  // Human3.6M's mocap rate; the npz does not store it

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw Error(ErrorCode::kInput, "'" + path + "': " + what);
}

// Natural order: runs of digits compare as numbers, so "S5" < "S11" and "Walking" < "Walking 1".
bool natural_less(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(static_cast<unsigned char>(a[i])) && std::isdigit(static_cast<unsigned char>(b[j]))) {
      std::size_t ie = i, je = j;
      while (ie < a.size() && std::isdigit(static_cast<unsigned char>(a[ie]))) ++ie;
      while (je < b.size() && std::isdigit(static_cast<unsigned char>(b[je]))) ++je;
      std::string x = a.substr(i, ie - i), y = b.substr(j, je - j);
      x.erase(0, std::min(x.find_first_not_of('0'), x.size()));
      y.erase(0, std::min(y.find_first_not_of('0'), y.size()));
      if (x.size() != y.size()) return x.size() < y.size();
      if (x != y) return x < y;
      i = ie, j = je;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i, ++j;
    }
  }
  if (a.size() - i != b.size() - j) return a.size() - i < b.size() - j;
  return a < b;  // "S01" vs "S1": equal numbers, still a strict order
}

// The dict inside the 0-d object array that np.savez made of it.
const PyDict& positions_dict(const PickleTree& tree, const std::string& path) {
  NodeId root = tree.root();
  if (const auto* a = tree.get_if<PyNdArray>(root); a && a->dtype == "|O" && a->objects.size() == 1)
    root = a->objects[0];
  const auto* d = tree.get_if<PyDict>(root);
  if (!d) fail(path, std::string("'") + kKey + "' holds " + tree.describe(root) + ", expected a dict subject → action → array");
  return *d;
}

template <typename Float>
double read_element(const uint8_t* p, bool swap) {
  uint8_t b[sizeof(Float)];
  std::memcpy(b, p, sizeof b);
  if (swap) std::reverse(b, b + sizeof b);
  Float v;
  std::memcpy(&v, b, sizeof v);
  return static_cast<double>(v);
}

// One [T, 32, 3] array → a y-up H36M-17 PoseSequence.
PoseSequence convert_take(const PyNdArray& a, const std::string& key, const std::string& path) {
  if (!a.built) fail(path, key + " is an ndarray whose state was never set (truncated pickle?)");
  const bool f4 = a.dtype == "<f4" || a.dtype == ">f4", f8 = a.dtype == "<f8" || a.dtype == ">f8";
  if (!f4 && !f8) fail(path, key + " has dtype " + a.dtype + ", expected float32 or float64 positions");
  if (a.shape.size() != 3 || a.shape[1] != kPoints || a.shape[2] != 3)
    fail(path, key + " has shape " + shape_text(a.shape) + ", expected (frames, 32, 3)");
  const int64_t frames = a.shape[0];
  const std::size_t item = f4 ? 4 : 8;
  const bool swap = a.dtype[0] == '>';  // reenact runs on little-endian hosts only
  // Element (t, p, c) sits at C index (t·32 + p)·3 + c, or at Fortran index t + T·(p + 32·c).
  const int64_t st = a.fortran_order ? 1 : kPoints * 3, sp = a.fortran_order ? frames : 3,
                sc = a.fortran_order ? frames * kPoints : 1;
  PoseSequence seq(Skeleton::h36m17(), kFps, frames);
  for (int64_t t = 0; t < frames; ++t) {
    for (int j = 0; j < h36m::kCount; ++j) {
      double v[3];
      for (int c = 0; c < 3; ++c) {
        const uint8_t* p = a.data.data + (t * st + kH36m17From32[j] * sp + c * sc) * item;
        v[c] = f4 ? read_element<float>(p, swap) : read_element<double>(p, swap);
      }
      // z up → y up: (x, y, z) → (x, z, −y), a proper rotation (see io/mocap/h36m.h).
      seq.set(t, j, Eigen::Vector3f(float(v[0]), float(v[2]), float(-v[1])));
    }
  }
  return seq;
}

struct Take {
  std::string subject, action;
  const PyNdArray* array;
};

std::vector<Take> list_takes(const PickleTree& tree, const PyDict& subjects, const std::string& path) {
  std::vector<Take> takes;
  for (const auto& [skey, sval] : subjects.items) {
    std::optional<std::string> subject = text_of(tree, skey);
    if (!subject) fail(path, std::string(kKey) + " has key " + tree.describe(skey) + ", expected a subject name");
    const auto* actions = tree.get_if<PyDict>(sval);
    if (!actions) fail(path, std::string(kKey) + "['" + *subject + "'] holds " + tree.describe(sval) + ", expected a dict");
    for (const auto& [akey, aval] : actions->items) {
      std::optional<std::string> action = text_of(tree, akey);
      if (!action) fail(path, std::string(kKey) + "['" + *subject + "'] has key " + tree.describe(akey));
      const auto* array = tree.get_if<PyNdArray>(aval);
      if (!array)
        fail(path, std::string(kKey) + "['" + *subject + "']['" + *action + "'] holds " + tree.describe(aval) +
                       ", expected a [frames, 32, 3] array");
      takes.push_back({*subject, *action, array});
    }
  }
  std::sort(takes.begin(), takes.end(), [](const Take& x, const Take& y) {
    if (x.subject != y.subject) return natural_less(x.subject, y.subject);
    return natural_less(x.action, y.action);
  });
  return takes;
}

}  // namespace

std::string h36m_action_label(const std::string& raw) {
  std::size_t end = raw.size();
  while (end > 0 && std::isdigit(static_cast<unsigned char>(raw[end - 1]))) --end;
  if (end == raw.size() || end < 2 || raw[end - 1] != ' ') return raw;  // no " <digits>" suffix
  return raw.substr(0, end - 1);
}

std::vector<PoseSequence> read_h36m_npz(const std::string& path) {
  const io::NpzArchive npz = io::NpzArchive::read(path);
  if (!npz.has(kKey))
    fail(path, std::string("has no array '") + kKey + "': expected VideoPose3D's data_3d_h36m.npz layout");
  const io::NpyArray& entry = npz.get(kKey);
  if (entry.dtype != io::DType::kObject)
    fail(path, std::string("'") + kKey + "' is a plain " + entry.shape_str() +
                   " array, expected a pickled dict (np.savez of a dict of dicts)");
  const PickleTree tree = parse_pickle(entry.data, path + ":" + kKey);  // refers into `npz`
  std::vector<PoseSequence> out;
  for (const Take& take : list_takes(tree, positions_dict(tree, path), path)) {
    const std::string key = std::string(kKey) + "['" + take.subject + "']['" + take.action + "']";
    PoseSequence seq = convert_take(*take.array, key, path);
    seq.format = "h36m";
    seq.subject = take.subject;
    seq.action = h36m_action_label(take.action);
    seq.source = path + ":" + take.subject + "/" + take.action;
    seq.validate(seq.source);
    out.push_back(std::move(seq));
  }
  return out;
}

}  // namespace reenact::io
