// Human3.6M in VideoPose3D's layout, made by numpy itself (Debian's /usr/bin/python3): a dict
// subject → action → [T, 32, 3] saved with np.savez_compressed, and the same object array pickled
// with protocols 2-5 and with NumPy 2's module names. Every value is checked exactly after the
// 32 → 17 selection and the z-up → y-up rotation; every error path asserts code and message. The
// Pickle tests drive the pickle reader directly with pickle.dumps output and hand-made bytes.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>

#include "io/mocap/detail/pickle.h"
#include "io/core/error.h"
#include "io/mocap/h36m.h"
#include "tests/support/motion_checks.h"
#include "tests/support/test_support.h"

namespace reenact {
namespace {

namespace fs = std::filesystem;
using namespace io::detail;
using test::run_command;
using test::shell_quote;
using test::TempDir;

// Writes argv[1] in the mode argv[2]. Values: (code·10000 + t·96 + p·3 + c) / 8 − 1000, exact in
// float32. Files that should load are checked with np.load as numpy users would (not "numpy2": this
// NumPy 1.24 has no numpy._core to resolve its names).
constexpr const char* kFixture = R"PY(
import io, pickle, sys, zipfile, collections
import numpy as np
out, mode = sys.argv[1], sys.argv[2]
TAKES = [("S1", "Walking 1", 3, "f4", False, 1), ("S1", "Walking", 2, "f4", False, 2),
         ("S11", "Directions", 4, "f8", True, 3), ("S5", "WalkDog 1", 1, "f4", False, 4),
         ("S5", "Eating 2", 5, ">f4", True, 5)]
pos = {}
for s, a, T, dt, fortran, code in TAKES:
    t, p, c = np.meshgrid(np.arange(T), np.arange(32), np.arange(3), indexing="ij")
    v = ((code * 10000 + t * 96 + p * 3 + c) / 8.0 - 1000.0).astype(dt)
    pos.setdefault(s, {})[a] = np.asfortranarray(v) if fortran else v
if mode == "shape": pos["S5"]["WalkDog 1"] = np.zeros((2, 17, 3), "f4")
if mode == "int": pos["S1"]["Walking"] = np.zeros((2, 32, 3), "i8")
obj = np.empty((), dtype=object)
obj[()] = pos
def npz(payload):
    f = io.BytesIO()
    np.lib.format.write_array_header_1_0(f, {"descr": "|O", "fortran_order": False, "shape": ()})
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z: z.writestr("positions_3d.npy", f.getvalue() + payload)
def check():
    got = np.load(out, allow_pickle=True)["positions_3d"].item()
    assert all(np.array_equal(got[s][a], pos[s][a]) for s in pos for a in pos[s])
if mode in ("savez", "shape", "int"): np.savez_compressed(out, positions_3d=pos); check()
elif mode.startswith("proto"): npz(pickle.dumps(obj, protocol=int(mode[5:]))); check()
elif mode == "numpy2": npz(pickle.dumps(obj, protocol=3).replace(b"cnumpy.core.multiarray", b"cnumpy._core.multiarray"))
elif mode == "truncated":
    p = pickle.dumps(obj, protocol=3); npz(p[: len(p) // 2])
elif mode == "evil": npz(b"\x80\x03cos\nsystem\nX" + len(sys.argv[3]).to_bytes(4, "little") + sys.argv[3].encode() + b"\x85R.")
elif mode == "nokey": np.savez_compressed(out, poses=np.zeros((2, 32, 3), "f4"))
elif mode == "plain": np.savez_compressed(out, positions_3d=np.zeros((2, 32, 3), "f4"))
elif mode.startswith("pickle"):  # raw pickles for the parser tests
    values = {"a": [1, -2, 3.5, None, True, False, b"xy", (1, 2)], "big": 2**40, "neg": -300, "u": "köpf",
              "od": collections.OrderedDict([("k", 7)]), "set": {9}, "arr": np.array([[1.5, -2.0]], "<f4")}
    open(out, "wb").write(pickle.dumps(values, protocol=int(mode[6:])))
)PY";

std::string fixture(const TempDir& tmp, const std::string& mode, const std::string& arg = "") {
  const std::string script = tmp.file("fixture.py"), out = tmp.file(mode + ".npz");
  std::ofstream(script) << kFixture;
  const auto r = run_command("/usr/bin/python3 " + shell_quote(script) + " " + shell_quote(out) + " " +
                             shell_quote(mode) + " " + shell_quote(arg));
  EXPECT_EQ(r.exit_code, 0) << mode << ": " << r.err;
  return out;
}

struct ExpectedTake {
  std::string subject, raw_action, label;
  int frames, code;
};
// Natural order: S1 < S5 < S11, "Walking" < "Walking 1".
const std::vector<ExpectedTake> kExpected = {{"S1", "Walking", "Walking", 2, 2},
                                             {"S1", "Walking 1", "Walking", 3, 1},
                                             {"S5", "Eating 2", "Eating", 5, 5},
                                             {"S5", "WalkDog 1", "WalkDog", 1, 4},
                                             {"S11", "Directions", "Directions", 4, 3}};

float h36m_value(int code, int t, int point, int c) {
  return static_cast<float>((code * 10000 + t * 96 + point * 3 + c) / 8.0 - 1000.0);
}

void expect_exact_takes(const std::vector<PoseSequence>& seqs, const std::string& path) {
  ASSERT_EQ(seqs.size(), kExpected.size());
  for (std::size_t i = 0; i < seqs.size(); ++i) {
    const PoseSequence& s = seqs[i];
    const ExpectedTake& e = kExpected[i];
    SCOPED_TRACE(e.subject + "/" + e.raw_action);
    EXPECT_EQ(s.subject, e.subject);
    EXPECT_EQ(s.action, e.label);
    EXPECT_EQ(s.source, path + ":" + e.subject + "/" + e.raw_action);
    EXPECT_EQ(s.format, "h36m");
    EXPECT_EQ(s.fps, 50.0);
    EXPECT_EQ(s.skeleton, Skeleton::h36m17());
    ASSERT_EQ(s.frames, e.frames);
    int mismatches = 0;
    for (int t = 0; t < e.frames; ++t)
      for (int j = 0; j < 17; ++j) {
        const int p = io::kH36m17From32[j];
        // (x, y, z) z-up → (x, z, −y) y-up.
        const Eigen::Vector3f want(h36m_value(e.code, t, p, 0), h36m_value(e.code, t, p, 2), -h36m_value(e.code, t, p, 1));
        if (s.at(t, j) != want && ++mismatches < 5)
          ADD_FAILURE() << "t " << t << " joint " << j << ": " << s.at(t, j).transpose() << " vs " << want.transpose();
      }
    EXPECT_EQ(mismatches, 0);
  }
}

using test::expect_input_error;

std::vector<uint8_t> slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(H36mNpz, ReadsSavezCompressedFileExactly) {
  TempDir tmp;
  const std::string path = fixture(tmp, "savez");
  expect_exact_takes(io::read_h36m_npz(path), path);
}

TEST(H36mNpz, ReadsEveryPickleProtocolExactly) {
  TempDir tmp;
  for (const char* mode : {"proto2", "proto3", "proto4", "proto5"}) {
    SCOPED_TRACE(mode);
    const std::string path = fixture(tmp, mode);
    expect_exact_takes(io::read_h36m_npz(path), path);
  }
}

TEST(H36mNpz, ReadsNumpy2ModuleNames) {
  TempDir tmp;
  const std::string path = fixture(tmp, "numpy2");
  expect_exact_takes(io::read_h36m_npz(path), path);
}

TEST(H36mNpz, ActionLabelDropsTakeNumberOnly) {
  EXPECT_EQ(io::h36m_action_label("Walking 1"), "Walking");
  EXPECT_EQ(io::h36m_action_label("SittingDown 2"), "SittingDown");
  EXPECT_EQ(io::h36m_action_label("WalkingDog"), "WalkingDog");
  EXPECT_EQ(io::h36m_action_label("WalkDog 1"), "WalkDog");
  EXPECT_EQ(io::h36m_action_label("Posing"), "Posing");
  EXPECT_EQ(io::h36m_action_label("S1"), "S1");
  EXPECT_EQ(io::h36m_action_label(" 1"), " 1");
}

TEST(H36mNpz, TruncatedPickleIsInputErrorNamingFile) {
  TempDir tmp;
  const std::string path = fixture(tmp, "truncated");
  expect_input_error([&] { io::read_h36m_npz(path); }, {path, "positions_3d", "truncated"});
}

TEST(H36mNpz, ForbiddenGlobalIsRefusedByNameAndNeverRun) {
  TempDir tmp;
  const std::string marker = tmp.file("pwned");
  const std::string path = fixture(tmp, "evil", "touch " + marker);
  expect_input_error([&] { io::read_h36m_npz(path); }, {path, "forbidden global 'os.system'"});
  EXPECT_FALSE(fs::exists(marker));
}

TEST(H36mNpz, WrongShapeIsInputErrorNamingKey) {
  TempDir tmp;
  const std::string path = fixture(tmp, "shape");
  expect_input_error([&] { io::read_h36m_npz(path); }, {path, "['S5']['WalkDog 1']", "(2, 17, 3)", "(frames, 32, 3)"});
}

TEST(H36mNpz, IntegerDtypeIsInputErrorNamingKey) {
  TempDir tmp;
  const std::string path = fixture(tmp, "int");
  expect_input_error([&] { io::read_h36m_npz(path); }, {path, "['S1']['Walking']", "<i8", "float"});
}

TEST(H36mNpz, MissingKeyIsInputErrorNamingFileAndKey) {
  TempDir tmp;
  const std::string path = fixture(tmp, "nokey");
  expect_input_error([&] { io::read_h36m_npz(path); }, {path, "'positions_3d'"});
}

TEST(H36mNpz, PlainArrayIsInputError) {
  TempDir tmp;
  const std::string path = fixture(tmp, "plain");
  expect_input_error([&] { io::read_h36m_npz(path); }, {path, "positions_3d", "pickled dict"});
}

TEST(H36mNpz, MissingFileIsInputErrorNamingFile) {
  expect_input_error([] { io::read_h36m_npz("/nonexistent/data_3d_h36m.npz"); }, {"/nonexistent/data_3d_h36m.npz"});
}

// The dict values of fixture mode "pickleN", checked through the tree.
void expect_builtin_values(const PickleTree& tree) {
  const auto* d = tree.get_if<PyDict>(tree.root());
  ASSERT_NE(d, nullptr) << tree.describe(tree.root());
  std::map<std::string, NodeId> by_key;
  for (const auto& [k, v] : d->items) by_key[text_of(tree, k).value()] = v;
  ASSERT_EQ(by_key.size(), 7u);
  const auto* a = tree.get_if<PyList>(by_key["a"]);
  ASSERT_TRUE(a && a->items.size() == 8);
  EXPECT_EQ(*tree.get_if<int64_t>(a->items[0]), 1);
  EXPECT_EQ(*tree.get_if<int64_t>(a->items[1]), -2);
  EXPECT_EQ(*tree.get_if<double>(a->items[2]), 3.5);
  EXPECT_NE(tree.get_if<PyNone>(a->items[3]), nullptr);
  EXPECT_EQ(*tree.get_if<bool>(a->items[4]), true);
  EXPECT_EQ(*tree.get_if<bool>(a->items[5]), false);
  EXPECT_EQ(bytes_text(tree.get_if<PyBytes>(a->items[6])->bytes), "xy");
  EXPECT_EQ(tree.get_if<PyTuple>(a->items[7])->items.size(), 2u);
  EXPECT_EQ(*tree.get_if<int64_t>(by_key["big"]), int64_t{1} << 40);
  EXPECT_EQ(*tree.get_if<int64_t>(by_key["neg"]), -300);
  EXPECT_EQ(tree.get_if<PyStr>(by_key["u"])->utf8, "köpf");
  const auto* od = tree.get_if<PyDict>(by_key["od"]);
  ASSERT_TRUE(od && od->items.size() == 1);
  EXPECT_EQ(*text_of(tree, od->items[0].first), "k");
  EXPECT_EQ(*tree.get_if<int64_t>(od->items[0].second), 7);
  EXPECT_EQ(*tree.get_if<int64_t>(tree.get_if<PyList>(by_key["set"])->items.at(0)), 9);
  const auto* arr = tree.get_if<PyNdArray>(by_key["arr"]);
  ASSERT_NE(arr, nullptr);
  EXPECT_EQ(arr->dtype, "<f4");
  EXPECT_EQ(arr->shape, (std::vector<int64_t>{1, 2}));
  ASSERT_EQ(arr->data.size, 8u);
  float f[2];
  std::memcpy(f, arr->data.data, 8);
  EXPECT_EQ(f[0], 1.5f);
  EXPECT_EQ(f[1], -2.0f);
}

TEST(Pickle, ReadsBuiltinsAndArraysOfEveryProtocol) {
  TempDir tmp;
  for (const char* mode : {"pickle2", "pickle3", "pickle4", "pickle5"}) {
    SCOPED_TRACE(mode);
    const std::vector<uint8_t> bytes = slurp(fixture(tmp, mode));
    expect_builtin_values(parse_pickle(bytes, mode));
  }
}

TEST(Pickle, EveryTruncationIsInputErrorNamingInput) {
  TempDir tmp;
  for (const char* mode : {"pickle2", "pickle4"}) {
    const std::vector<uint8_t> bytes = slurp(fixture(tmp, mode));
    ASSERT_GT(bytes.size(), 100u);
    for (std::size_t n = 0; n < bytes.size(); ++n) {
      const std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(n));
      try {
        parse_pickle(cut, "cut.pkl");
        ADD_FAILURE() << mode << " cut at " << n << " parsed";
      } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kInput);
        EXPECT_NE(std::string(e.what()).find("cut.pkl"), std::string::npos) << e.what();
      }
    }
  }
}

TEST(Pickle, CorruptedBytesGiveInputErrorOrAValueNeverACrash) {
  TempDir tmp;
  const std::vector<uint8_t> bytes = slurp(fixture(tmp, "pickle4"));
  int errors = 0;
  for (std::size_t i = 0; i < bytes.size(); ++i)
    for (uint8_t flip : {0x01, 0x80, 0xff}) {
      std::vector<uint8_t> bad = bytes;
      bad[i] ^= flip;
      try {
        parse_pickle(bad, "bad.pkl");
      } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kInput);
        ++errors;
      }
    }
  EXPECT_GT(errors, 0);
}

TEST(Pickle, ForbiddenGlobalsAreNamed) {
  const std::string global = std::string("\x80\x02") + "cos\nsystem\n)R.";
  const std::string stack_global = std::string("\x80\x04\x8c\x08") + "builtins" + "\x8c\x04" + "eval" + "\x93)R.";
  for (const auto& [pickle, name] : {std::pair{global, "os.system"}, std::pair{stack_global, "builtins.eval"}}) {
    const std::vector<uint8_t> bytes(pickle.begin(), pickle.end());
    expect_input_error([&] { parse_pickle(bytes, "evil.pkl"); }, {"evil.pkl", std::string("'") + name + "'"});
  }
}

TEST(Pickle, SelfReferenceAndDeepNestingDoNotRecurse) {
  // l = []; l.append(l) in protocol 2: EMPTY_LIST BINPUT 0 BINGET 0 APPEND STOP.
  const std::vector<uint8_t> cycle = {0x80, 2, ']', 'q', 0, 'h', 0, 'a', '.'};
  const PickleTree tree = parse_pickle(cycle, "cycle.pkl");
  EXPECT_EQ(tree.get_if<PyList>(tree.root())->items, std::vector<NodeId>{tree.root()});
  // One million nested 1-tuples around an empty list.
  std::vector<uint8_t> deep = {0x80, 2, ']'};
  deep.insert(deep.end(), 1000000, 0x85);
  deep.push_back('.');
  EXPECT_EQ(parse_pickle(deep, "deep.pkl").size(), 1000001u);
}

TEST(Pickle, StackUnderflowAndBadMemoAreInputErrors) {
  const std::vector<std::vector<uint8_t>> bad = {
      {0x80, 2, 'a', '.'}, {0x80, 2, '(', ']', 'N', '0', '0', '.'}, {0x80, 2, 'h', 7, '.'}, {0x80, 9, 'N', '.'},
      {0x80, 2, 'N', 'N', 'R', '.'}, {0x80, 2, 'I', '1', '\n', '.'}};
  for (const auto& b : bad) expect_input_error([&] { parse_pickle(b, "x.pkl"); }, {"x.pkl"});
}

}  // namespace
}  // namespace reenact
