// .npy arrays and .npz archives (a zip of .npy files), readable and writable by numpy.load /
// numpy.savez: the file format of PoseSequences, datasets and model-side statistics.
//
// Supported dtypes: float32/64, int32/64, uint8, bool, fixed-width unicode ('<U n'); object arrays
// ('|O', pickled) are read as raw pickle bytes for the readers that understand them. C order only.
//
//   io::NpzArchive npz = io::NpzArchive::read("poses.npz");
//   std::vector<float> xyz = npz.get("positions").to_floats();
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace reenact::io {

enum class DType { kFloat32, kFloat64, kInt32, kInt64, kUInt8, kBool, kUnicode, kObject };

struct NpyArray {
  DType dtype = DType::kFloat32;
  std::vector<int64_t> shape;  // empty = 0-d scalar
  int unicode_chars = 0;       // kUnicode: characters per element
  std::vector<uint8_t> data;   // little-endian, C order (kObject: the pickle bytes)

  int64_t size() const;  // number of elements (1 for a scalar)
  std::string shape_str() const;  // "(3, 17, 3)"

  static NpyArray floats(const std::vector<float>& values, std::vector<int64_t> shape);
  static NpyArray doubles(const std::vector<double>& values, std::vector<int64_t> shape);
  static NpyArray int32s(const std::vector<int32_t>& values, std::vector<int64_t> shape);
  static NpyArray int64s(const std::vector<int64_t>& values, std::vector<int64_t> shape);
  static NpyArray bools(const std::vector<uint8_t>& values, std::vector<int64_t> shape);
  static NpyArray strings(const std::vector<std::string>& values, std::vector<int64_t> shape);  // UTF-8 in
  static NpyArray scalar(double value);
  static NpyArray string(const std::string& value);

  // Element conversions (any numeric dtype); Error(kInput) for a non-numeric array.
  std::vector<float> to_floats() const;
  std::vector<double> to_doubles() const;
  std::vector<int64_t> to_ints() const;
  std::vector<std::string> to_strings() const;  // kUnicode only, UTF-8 out
  double to_scalar() const;                     // a 1-element numeric array
};

// Parses / writes one .npy file's bytes. `where` names the file for error messages.
NpyArray parse_npy(std::vector<uint8_t> bytes, const std::string& where);
std::vector<uint8_t> serialize_npy(const NpyArray& array);

class NpzArchive {
 public:
  // Error(kInput) naming the file: missing, not a zip, or a malformed .npy entry.
  static NpzArchive read(const std::string& path);
  // Written to "<path>.part", then renamed. Error(kOutput) naming the file.
  void write(const std::string& path) const;

  void set(const std::string& name, NpyArray array) { arrays_[name] = std::move(array); }
  bool has(const std::string& name) const { return arrays_.count(name) > 0; }
  // Error(kInput) "'<file>' has no array '<name>'" when absent.
  const NpyArray& get(const std::string& name) const;
  const std::map<std::string, NpyArray>& arrays() const { return arrays_; }
  const std::string& path() const { return path_; }

 private:
  std::map<std::string, NpyArray> arrays_;
  std::string path_;  // file it was read from, for messages
};

}  // namespace reenact::io
