#include "io/npz.h"

#include "io/atomic_file.h"
#include "io/file_lock.h"

#include <zip.h>

#include <charconv>
#include <cstring>
#include <limits>
#include <type_traits>
#include <filesystem>
#include <fstream>
#include <memory>
#include <regex>
#include <sstream>

#include "io/core/error.h"

namespace reenact::io {
namespace {

namespace fs = std::filesystem;

size_t element_bytes(const NpyArray& a) {
  switch (a.dtype) {
    case DType::kFloat32: case DType::kInt32: return 4;
    case DType::kFloat64: case DType::kInt64: return 8;
    case DType::kUInt8: case DType::kBool: return 1;
    case DType::kUnicode: return 4 * static_cast<size_t>(a.unicode_chars);
    case DType::kObject: return 0;
  }
  return 0;
}

std::string descr(const NpyArray& a) {
  switch (a.dtype) {
    case DType::kFloat32: return "<f4";
    case DType::kFloat64: return "<f8";
    case DType::kInt32: return "<i4";
    case DType::kInt64: return "<i8";
    case DType::kUInt8: return "|u1";
    case DType::kBool: return "|b1";
    case DType::kUnicode: return "<U" + std::to_string(a.unicode_chars);
    case DType::kObject: return "|O";
  }
  return "";
}

template <typename T>
NpyArray make(DType dtype, const std::vector<T>& values, std::vector<int64_t> shape) {
  NpyArray a;
  a.dtype = dtype;
  a.shape = std::move(shape);
  if (a.size() != static_cast<int64_t>(values.size()))
    throw Error(ErrorCode::kInternal, "npy: " + std::to_string(values.size()) + " values for shape " + a.shape_str());
  a.data.resize(values.size() * sizeof(T));
  if (!values.empty()) std::memcpy(a.data.data(), values.data(), a.data.size());
  return a;
}

// A float element as Out: an integer Out takes only finite values in its range (a NaN or 1e300
// cast to int64 is undefined behaviour; found by fuzzing).
template <typename Out, typename In>
Out from_float(In v) {
  if constexpr (std::is_integral_v<Out>) {
    if (!(v >= static_cast<In>(std::numeric_limits<Out>::min()) && v < -static_cast<In>(std::numeric_limits<Out>::min())))
      throw Error(ErrorCode::kInput, "npy: value " + std::to_string(v) + " where an integer is expected");
  }
  return static_cast<Out>(v);
}

template <typename Out>
std::vector<Out> convert(const NpyArray& a) {
  // Checked before anything is allocated: an object array's shape is not backed by its data (a
  // pickle), so it may claim anything (found by fuzzing: 8e11 elements, a 6.4 TB vector).
  if (a.dtype == DType::kUnicode || a.dtype == DType::kObject)
    throw Error(ErrorCode::kInput, "npy: array of dtype " + descr(a) + " is not numeric");
  const int64_t n = a.size();
  if (a.data.size() < static_cast<size_t>(n) * element_bytes(a))
    throw Error(ErrorCode::kInput, "npy: shape " + a.shape_str() + " needs " + std::to_string(n * element_bytes(a)) +
                                       " bytes, the array has " + std::to_string(a.data.size()));
  std::vector<Out> out(n);
  const uint8_t* p = a.data.data();
  for (int64_t i = 0; i < n; ++i) {
    switch (a.dtype) {
      case DType::kFloat32: { float v; std::memcpy(&v, p + 4 * i, 4); out[i] = from_float<Out>(v); break; }
      case DType::kFloat64: { double v; std::memcpy(&v, p + 8 * i, 8); out[i] = from_float<Out>(v); break; }
      case DType::kInt32: { int32_t v; std::memcpy(&v, p + 4 * i, 4); out[i] = static_cast<Out>(v); break; }
      case DType::kInt64: { int64_t v; std::memcpy(&v, p + 8 * i, 8); out[i] = static_cast<Out>(v); break; }
      case DType::kUInt8: case DType::kBool: out[i] = static_cast<Out>(p[i]); break;
      default: throw Error(ErrorCode::kInput, "npy: array of dtype " + descr(a) + " is not numeric");
    }
  }
  return out;
}

void append_utf8(std::string& out, uint32_t c) {
  if (c < 0x80) out += static_cast<char>(c);
  else if (c < 0x800) { out += static_cast<char>(0xC0 | (c >> 6)); out += static_cast<char>(0x80 | (c & 0x3F)); }
  else if (c < 0x10000) {
    out += static_cast<char>(0xE0 | (c >> 12));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (c & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (c >> 18));
    out += static_cast<char>(0x80 | ((c >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (c & 0x3F));
  }
}

std::vector<uint32_t> decode_utf8(const std::string& s) {
  std::vector<uint32_t> out;
  for (size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    int extra = c < 0x80 ? 0 : c < 0xE0 ? 1 : c < 0xF0 ? 2 : 3;
    uint32_t cp = extra == 0 ? c : c & (0x3F >> extra);
    for (int k = 1; k <= extra && i + k < s.size(); ++k) cp = (cp << 6) | (static_cast<unsigned char>(s[i + k]) & 0x3F);
    out.push_back(cp);
    i += extra + 1;
  }
  return out;
}

struct ZipCloser {
  void operator()(zip_t* z) const { zip_discard(z); }
};

}  // namespace

int64_t NpyArray::size() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

std::string NpyArray::shape_str() const {
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  if (shape.size() == 1) s += ",";
  return s + ")";
}

NpyArray NpyArray::floats(const std::vector<float>& v, std::vector<int64_t> s) { return make(DType::kFloat32, v, std::move(s)); }
NpyArray NpyArray::doubles(const std::vector<double>& v, std::vector<int64_t> s) { return make(DType::kFloat64, v, std::move(s)); }
NpyArray NpyArray::int32s(const std::vector<int32_t>& v, std::vector<int64_t> s) { return make(DType::kInt32, v, std::move(s)); }
NpyArray NpyArray::int64s(const std::vector<int64_t>& v, std::vector<int64_t> s) { return make(DType::kInt64, v, std::move(s)); }
NpyArray NpyArray::bools(const std::vector<uint8_t>& v, std::vector<int64_t> s) { return make(DType::kBool, v, std::move(s)); }
NpyArray NpyArray::scalar(double value) { return doubles({value}, {}); }
NpyArray NpyArray::string(const std::string& value) { return strings({value}, {}); }

NpyArray NpyArray::strings(const std::vector<std::string>& values, std::vector<int64_t> shape) {
  NpyArray a;
  a.dtype = DType::kUnicode;
  a.shape = std::move(shape);
  if (a.size() != static_cast<int64_t>(values.size()))
    throw Error(ErrorCode::kInternal, "npy: " + std::to_string(values.size()) + " strings for shape " + a.shape_str());
  std::vector<std::vector<uint32_t>> decoded;
  a.unicode_chars = 1;
  for (const auto& v : values) {
    decoded.push_back(decode_utf8(v));
    a.unicode_chars = std::max<int>(a.unicode_chars, static_cast<int>(decoded.back().size()));
  }
  a.data.assign(values.size() * 4 * a.unicode_chars, 0);
  for (size_t i = 0; i < decoded.size(); ++i)
    if (!decoded[i].empty())  // an empty vector's data() may be null, and memcpy from null is UB even for 0 bytes
      std::memcpy(a.data.data() + i * 4 * a.unicode_chars, decoded[i].data(), decoded[i].size() * 4);
  return a;
}

std::vector<float> NpyArray::to_floats() const { return convert<float>(*this); }
std::vector<double> NpyArray::to_doubles() const { return convert<double>(*this); }
std::vector<int64_t> NpyArray::to_ints() const { return convert<int64_t>(*this); }

double NpyArray::to_scalar() const {
  if (size() != 1) throw Error(ErrorCode::kInput, "npy: expected a scalar, got shape " + shape_str());
  return to_doubles()[0];
}

std::vector<std::string> NpyArray::to_strings() const {
  if (dtype != DType::kUnicode) throw Error(ErrorCode::kInput, "npy: array of dtype " + descr(*this) + " is not text");
  std::vector<std::string> out(size());
  for (int64_t i = 0; i < size(); ++i) {
    for (int c = 0; c < unicode_chars; ++c) {
      uint32_t cp;
      std::memcpy(&cp, data.data() + (i * unicode_chars + c) * 4, 4);
      if (cp == 0) break;  // numpy pads with NULs
      append_utf8(out[i], cp);
    }
  }
  return out;
}

NpyArray parse_npy(std::vector<uint8_t> bytes, const std::string& where) {
  auto bad = [&](const std::string& why) { return Error(ErrorCode::kInput, "'" + where + "': not a valid .npy array: " + why); };
  if (bytes.size() < 10 || std::memcmp(bytes.data(), "\x93NUMPY", 6) != 0) throw bad("missing the \\x93NUMPY magic");
  const int major = bytes[6];
  size_t header_len, offset;
  if (major == 1) {
    header_len = bytes[8] | (bytes[9] << 8);
    offset = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) throw bad("truncated header");
    header_len = bytes[8] | (bytes[9] << 8) | (bytes[10] << 16) | (static_cast<size_t>(bytes[11]) << 24);
    offset = 12;
  } else {
    throw bad("unknown format version " + std::to_string(major));
  }
  if (offset + header_len > bytes.size()) throw bad("truncated header");
  const std::string header(bytes.begin() + offset, bytes.begin() + offset + header_len);
  std::smatch m;
  if (!std::regex_search(header, m, std::regex("'descr':\\s*'([^']*)'"))) throw bad("no 'descr' in header");
  const std::string d = m[1];
  if (!std::regex_search(header, m, std::regex("'fortran_order':\\s*(True|False)"))) throw bad("no 'fortran_order'");
  if (m[1] == "True") throw bad("Fortran-ordered arrays are not supported; save with numpy.ascontiguousarray");
  if (!std::regex_search(header, m, std::regex("'shape':\\s*\\(([^)]*)\\)"))) throw bad("no 'shape'");
  NpyArray a;
  std::stringstream dims(m[1].str());
  int64_t elements = 1;
  for (std::string item; std::getline(dims, item, ',');) {
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    if (item.empty()) continue;
    int64_t d = -1;
    auto [p, ec] = std::from_chars(item.data(), item.data() + item.size(), d);
    if (ec != std::errc() || p != item.data() + item.size() || d < 0) throw bad("bad dimension '" + item + "' in the shape");
    if (d > 0 && elements > (int64_t{1} << 40) / d) throw bad("shape too large");
    elements *= std::max<int64_t>(d, 1);
    a.shape.push_back(d);
  }
  if (d == "<f4") a.dtype = DType::kFloat32;
  else if (d == "<f8") a.dtype = DType::kFloat64;
  else if (d == "<i4") a.dtype = DType::kInt32;
  else if (d == "<i8") a.dtype = DType::kInt64;
  else if (d == "|u1") a.dtype = DType::kUInt8;
  else if (d == "|b1") a.dtype = DType::kBool;
  else if (d == "|O") a.dtype = DType::kObject;
  else if (d.size() > 2 && d.compare(0, 2, "<U") == 0) {
    a.dtype = DType::kUnicode;
    auto [p, ec] = std::from_chars(d.data() + 2, d.data() + d.size(), a.unicode_chars);
    if (ec != std::errc() || p != d.data() + d.size() || a.unicode_chars <= 0) throw bad("bad dtype '" + d + "'");
  } else {
    throw bad("unsupported dtype '" + d + "' (use float32/64, int32/64, uint8, bool or unicode)");
  }
  const size_t data_offset = offset + header_len;
  // The data keep the entry's buffer, its header cut off in place: no second copy (a track's
  // masks are 69 MB for 10 s of 720p).
  if (a.dtype == DType::kObject) {
    bytes.erase(bytes.begin(), bytes.begin() + data_offset);
    a.data = std::move(bytes);
    return a;
  }
  const size_t need = static_cast<size_t>(a.size()) * element_bytes(a);
  if (bytes.size() - data_offset < need)
    throw bad("shape " + a.shape_str() + " needs " + std::to_string(need) + " bytes, file has " +
              std::to_string(bytes.size() - data_offset));
  bytes.erase(bytes.begin(), bytes.begin() + data_offset);
  bytes.resize(need);
  a.data = std::move(bytes);
  return a;
}

std::vector<uint8_t> serialize_npy(const NpyArray& a) {
  if (a.dtype == DType::kObject) throw Error(ErrorCode::kInternal, "npy: writing object arrays is not supported");
  std::string header = "{'descr': '" + descr(a) + "', 'fortran_order': False, 'shape': " + a.shape_str() + ", }";
  // Pad so that the data starts on a 64-byte boundary, header ends with '\n' (format spec).
  const size_t unpadded = 10 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header += '\n';
  static const uint8_t kMagic[8] = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0};
  std::vector<uint8_t> out(10 + header.size() + a.data.size());
  std::memcpy(out.data(), kMagic, 8);
  out[8] = static_cast<uint8_t>(header.size() & 0xFF);
  out[9] = static_cast<uint8_t>(header.size() >> 8);
  std::memcpy(out.data() + 10, header.data(), header.size());
  if (!a.data.empty()) std::memcpy(out.data() + 10 + header.size(), a.data.data(), a.data.size());
  return out;
}

NpzArchive NpzArchive::read(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(ErrorCode::kInput, "cannot open '" + path + "': no such file; check the path");
  int err = 0;
  std::unique_ptr<zip_t, ZipCloser> zip(zip_open(path.c_str(), ZIP_RDONLY, &err));
  if (!zip) throw Error(ErrorCode::kInput, "cannot open '" + path + "': not an .npz (zip) archive");
  NpzArchive archive;
  archive.path_ = path;
  const zip_uint64_t file_bytes = fs::file_size(path, ec);
  const zip_int64_t n = zip_get_num_entries(zip.get(), 0);
  for (zip_int64_t i = 0; i < n; ++i) {
    zip_stat_t st;
    zip_stat_init(&st);
    if (zip_stat_index(zip.get(), i, 0, &st) != 0) throw Error(ErrorCode::kInput, "'" + path + "': corrupt zip entry");
    std::string name = st.name;
    if (name.size() < 4 || name.compare(name.size() - 4, 4, ".npy") != 0) continue;
    zip_file_t* file = zip_fopen_index(zip.get(), i, 0);
    if (!file) throw Error(ErrorCode::kInput, "'" + path + "': cannot read entry '" + name + "'");
    // Read in chunks rather than allocating the size the entry declares: a corrupt header may
    // declare gigabytes (found by fuzzing); memory then follows the data actually there.
    std::vector<uint8_t> bytes;
    constexpr zip_uint64_t kChunk = 1 << 20;
    // Room for what the entry can hold (deflate expands at most 1032:1), so the chunks do not
    // regrow and copy the buffer.
    if (st.valid & ZIP_STAT_COMP_SIZE)
      bytes.reserve(static_cast<size_t>(
          std::min<zip_uint64_t>(st.size, std::min<zip_uint64_t>(st.comp_size, file_bytes) * 1032 + kChunk)));
    while (bytes.size() < st.size) {
      const size_t at = bytes.size();
      bytes.resize(at + static_cast<size_t>(std::min<zip_uint64_t>(kChunk, st.size - at)));
      const zip_int64_t got = zip_fread(file, bytes.data() + at, bytes.size() - at);
      if (got <= 0) {
        bytes.resize(at);
        break;
      }
      bytes.resize(at + static_cast<size_t>(got));
    }
    zip_fclose(file);
    if (bytes.size() != st.size)
      throw Error(ErrorCode::kInput, "'" + path + "': entry '" + name + "' is truncated or corrupt");
    name.resize(name.size() - 4);
    archive.arrays_[name] = parse_npy(std::move(bytes), path + ":" + name);
  }
  return archive;
}

void NpzArchive::write(const std::string& path) const {
  const std::string part = unique_part_path(path);  // several processes may write the same cache entry
  std::error_code ec;
  if (arrays_.empty()) {  // libzip writes no file for an empty archive: write the bare end record
    static const char kEmptyZip[22] = {'P', 'K', 5, 6};
    std::ofstream out(part, std::ios::binary);
    out.write(kEmptyZip, sizeof kEmptyZip);
    out.close();
    if (out) fs::rename(part, path, ec);
    if (!out || ec) {
      fs::remove(part, ec);
      const std::string room = out_of_space(path);
      throw Error(ErrorCode::kOutput, "cannot write '" + path + "'" + (room.empty() ? " (folder missing, not writable or disk full?)" : ": " + room));
    }
    return;
  }
  int err = 0;
  std::unique_ptr<zip_t, ZipCloser> zip(zip_open(part.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &err));
  if (!zip) throw Error(ErrorCode::kOutput, "cannot write '" + path + "': cannot create the file (folder missing or not writable?)");
  std::vector<std::vector<uint8_t>> buffers;  // must outlive zip_close
  buffers.reserve(arrays_.size());
  for (const auto& [name, array] : arrays_) {
    buffers.push_back(serialize_npy(array));
    zip_source_t* src = zip_source_buffer(zip.get(), buffers.back().data(), buffers.back().size(), 0);
    const zip_int64_t idx = src ? zip_file_add(zip.get(), (name + ".npy").c_str(), src, ZIP_FL_OVERWRITE) : -1;
    if (idx < 0) {
      if (src) zip_source_free(src);
      throw Error(ErrorCode::kOutput, "cannot write '" + path + "': " + zip_strerror(zip.get()));
    }
    zip_set_file_compression(zip.get(), idx, ZIP_CM_DEFLATE, 1);  // fast deflate, like savez_compressed
  }
  if (zip_close(zip.get()) != 0) {
    const std::string why = zip_strerror(zip.get()), room = out_of_space(path);
    fs::remove(part, ec);
    throw Error(ErrorCode::kOutput, "cannot write '" + path + "': " + why + (room.empty() ? "" : "; " + room));
  }
  zip.release();  // zip_close freed it
  fs::rename(part, path, ec);
  if (ec) {
    fs::remove(part, ec);
    throw Error(ErrorCode::kOutput, "cannot rename '" + part + "' to '" + path + "'");
  }
}

const NpyArray& NpzArchive::get(const std::string& name) const {
  auto it = arrays_.find(name);
  if (it == arrays_.end()) throw Error(ErrorCode::kInput, "'" + path_ + "' has no array '" + name + "'");
  return it->second;
}

}  // namespace reenact::io
