// .npy/.npz against numpy itself (Debian's /usr/bin/python3 has numpy): numpy reads what we write,
// we read what numpy writes, PoseSequence files round-trip exactly.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "io/core/error.h"
#include "io/npz.h"
#include "io/core/pose_sequence.h"
#include "tests/support/test_support.h"

namespace reenact {
namespace {

using io::NpyArray;
using io::NpzArchive;
using test::run_command;
using test::shell_quote;

std::string python(const std::string& script) {
  const auto r = run_command("/usr/bin/python3 -c " + shell_quote(script));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return r.out;
}

TEST(Npz, NumpyReadsWhatWeWrite) {
  test::TempDir tmp;
  NpzArchive npz;
  npz.set("f", NpyArray::floats({1.5f, -2.0f, 3.25f, 4, 5, 6}, {2, 3}));
  npz.set("d", NpyArray::scalar(29.97));
  npz.set("i", NpyArray::int32s({7, -8}, {2}));
  npz.set("b", NpyArray::bools({1, 0, 1}, {3}));
  npz.set("s", NpyArray::strings({"pelvis", "r_hip", "köpf"}, {3}));
  npz.write(tmp.file("a.npz"));
  const std::string out = python("import numpy as np; d = np.load('" + tmp.file("a.npz") +
                                 "'); print(d['f'].dtype, d['f'].shape, d['f'].tolist()); print(float(d['d'])); "
                                 "print(d['i'].tolist(), d['b'].tolist(), d['s'].tolist())");
  EXPECT_EQ(out, "float32 (2, 3) [[1.5, -2.0, 3.25], [4.0, 5.0, 6.0]]\n29.97\n[7, -8] [True, False, True] "
                 "['pelvis', 'r_hip', 'köpf']\n");
  EXPECT_TRUE(test::part_files(tmp.path()).empty());
}

TEST(Npz, WeReadWhatNumpyWrites) {
  test::TempDir tmp;
  for (const char* fn : {"savez", "savez_compressed"}) {
    const std::string path = tmp.file(std::string(fn) + ".npz");
    python("import numpy as np; np." + std::string(fn) + "('" + path +
           "', a=np.arange(24, dtype=np.float64).reshape(2, 3, 4), b=np.array([1, 2], dtype=np.int64), "
           "c=np.array(['x', 'yz']), s=np.float32(2.5), u=np.arange(3, dtype=np.uint8))");
    const NpzArchive npz = NpzArchive::read(path);
    const NpyArray& a = npz.get("a");
    EXPECT_EQ(a.shape, (std::vector<int64_t>{2, 3, 4}));
    EXPECT_EQ(a.to_floats()[23], 23.0f);
    EXPECT_EQ(npz.get("b").to_ints(), (std::vector<int64_t>{1, 2}));
    EXPECT_EQ(npz.get("c").to_strings(), (std::vector<std::string>{"x", "yz"}));
    EXPECT_EQ(npz.get("s").to_scalar(), 2.5);
    EXPECT_TRUE(npz.get("s").shape.empty());
    EXPECT_EQ(npz.get("u").to_ints(), (std::vector<int64_t>{0, 1, 2}));
  }
}

TEST(Npz, ErrorsNameFileAndArray) {
  test::TempDir tmp;
  EXPECT_THROW(NpzArchive::read(tmp.file("missing.npz")), Error);
  std::ofstream(tmp.file("text.npz")) << "not a zip";
  try {
    NpzArchive::read(tmp.file("text.npz"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInput);
    EXPECT_NE(std::string(e.what()).find("text.npz"), std::string::npos);
  }
  const std::string f = tmp.file("fortran.npz");
  python("import numpy as np; np.savez('" + f + "', a=np.asfortranarray(np.ones((2, 3))))");
  try {
    NpzArchive::read(f);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("Fortran"), std::string::npos) << e.what();
  }
  NpzArchive empty;
  empty.write(tmp.file("empty.npz"));
  try {
    NpzArchive::read(tmp.file("empty.npz")).get("positions");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'positions'"), std::string::npos) << e.what();
  }
}

TEST(PoseSequenceFile, RoundTripIsExactAndNumpyReadable) {
  test::TempDir tmp;
  PoseSequence s(Skeleton::h36m17(), 25.0, 3);
  for (size_t i = 0; i < s.xyz.size(); ++i) s.xyz[i] = 0.001f * static_cast<float>(i) - 0.3f;
  s.valid = {1, 0, 1};
  s.source = "walk.bvh";
  s.format = "bvh";
  s.subject = "07";
  s.action = "walk";
  save_pose_sequence(s, tmp.file("s.npz"));
  const PoseSequence r = load_pose_sequence(tmp.file("s.npz"));
  EXPECT_EQ(r.xyz, s.xyz);
  EXPECT_EQ(r.valid, s.valid);
  EXPECT_EQ(r.skeleton, s.skeleton);
  EXPECT_EQ(r.skeleton.name(), "h36m17");
  EXPECT_EQ(r.fps, 25.0);
  EXPECT_EQ(r.source, "walk.bvh");
  EXPECT_EQ(r.subject, "07");
  EXPECT_EQ(r.action, "walk");
  EXPECT_EQ(python("import numpy as np; d = np.load('" + tmp.file("s.npz") +
                   "'); print(d['positions'].shape, d['joint_names'][10], float(d['fps']), d['valid'].tolist())"),
            "(3, 17, 3) head_top 25.0 [True, False, True]\n");
}

TEST(PoseSequenceFile, InconsistentSequenceIsRejected) {
  PoseSequence s(Skeleton::h36m17(), 25.0, 2);
  s.xyz.pop_back();
  EXPECT_THROW(s.validate("x"), Error);
  PoseSequence nan(Skeleton::h36m17(), 25.0, 1);
  nan.xyz[5] = std::nanf("");
  try {
    nan.validate("clip.npz");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("r_hip"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace reenact

namespace reenact {
namespace {

std::vector<uint8_t> npy_bytes(const std::string& header_dict, size_t data_bytes) {
  std::string header = header_dict;
  header.append((64 - (10 + header.size() + 1) % 64) % 64, ' ');
  header += '\n';
  std::string bytes = std::string("\x93NUMPY\x01\x00", 8) + static_cast<char>(header.size()) + '\0' + header;
  bytes.append(data_bytes, '\0');
  return std::vector<uint8_t>(bytes.begin(), bytes.end());
}

TEST(Npz, MalformedHeadersAreInputErrorsNotCrashes) {
  for (const char* dict : {"{'descr': '<f4', 'fortran_order': False, 'shape': (-2, -2), }",
                           "{'descr': '<f4', 'fortran_order': False, 'shape': (a, 3), }",
                           "{'descr': '<f4', 'fortran_order': False, 'shape': (4294967296, 4294967296), }",
                           "{'descr': '<Ux', 'fortran_order': False, 'shape': (2,), }",
                           "{'descr': '<f4', 'fortran_order': False, 'shape': (100,), }"}) {
    try {
      io::parse_npy(npy_bytes(dict, 16), "bad.npy");
      FAIL() << dict;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInput) << dict;
      EXPECT_NE(std::string(e.what()).find("bad.npy"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace reenact
