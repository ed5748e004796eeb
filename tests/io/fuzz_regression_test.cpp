// The fuzzing findings (tests/fuzz/regressions/<target>/<input>), each replayed through the code
// of its libFuzzer target (tests/fuzz/fuzz_<target>.cpp): it must be rejected with reenact::Error
// or read, never anything else. Also every seed kind once, so the replay path itself is exercised.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <cmath>
#include <map>
#include <vector>

#include "io/npz.h"
#include "tests/fuzz/fuzz_support.h"

namespace reenact::fuzz {
namespace {

namespace fs = std::filesystem;

const std::map<std::string, std::function<void(const uint8_t*, size_t)>>& targets() {
  static const std::map<std::string, std::function<void(const uint8_t*, size_t)>> t = {
      {"bvh", run_bvh},   {"asf_amc", run_asf_amc}, {"deepmimic", run_deepmimic},       {"npy", run_npy},
      {"npz", run_npz},   {"pickle", run_pickle},   {"dataset_yaml", run_dataset_yaml},
      {"config_yaml", run_config_yaml}, {"tfjs_model", run_tfjs_model}, {"batch_csv", run_batch_csv},
      {"model_file", run_model_file}};
  return t;
}

std::vector<uint8_t> bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

TEST(FuzzRegressions, EveryCommittedFindingIsRejectedCleanly) {
  const fs::path root = fs::path(REENACT_SOURCE_DIR) / "tests/fuzz/regressions";
  int replayed = 0;
  ASSERT_TRUE(fs::is_directory(root)) << root << " is missing: the committed findings are what this test replays";
  for (const auto& dir : fs::directory_iterator(root)) {
    const std::string target = dir.path().filename().string();
    ASSERT_TRUE(targets().count(target)) << "unknown fuzz target folder " << dir.path();
    for (const auto& f : fs::directory_iterator(dir)) {
      const std::vector<uint8_t> b = bytes_of(f.path());
      SCOPED_TRACE(f.path().string());
      EXPECT_NO_THROW(targets().at(target)(b.data(), b.size()));
      ++replayed;
    }
  }
  std::printf("[ fuzz ] %d findings replayed\n", replayed);
  // A replay of nothing would pass whatever the parsers do: every committed file is replayed, and
  // there are some (7 today).
  int committed = 0;
  for (const auto& e : fs::recursive_directory_iterator(root)) committed += e.is_regular_file();
  EXPECT_GT(committed, 0);
  EXPECT_EQ(replayed, committed);
}

// The model-file target edits valid models: they must load unedited, or it would fuzz only the
// first check that throws.
TEST(FuzzRegressions, ModelFileTemplatesLoadUnedited) { EXPECT_TRUE(model_file_templates_load()); }

TEST(FuzzRegressions, EmptyAndTinyInputsAreRejectedCleanly) {
  for (const auto& [name, run] : targets()) {
    SCOPED_TRACE(name);
    for (const std::string& s : std::vector<std::string>{"", "\n", "\x93NUMPY", "PK\x03\x04", "HIERARCHY\nROOT", ":root\n",
                                                         "{\"Frames\":[[1e308]]}", std::string(kSeparator)})
      EXPECT_NO_THROW(run(reinterpret_cast<const uint8_t*>(s.data()), s.size()));
  }
}

// The npy finding is undefined behaviour only a sanitizer sees; in the normal build it is checked
// directly: a float that is no integer is refused where integers are read.
TEST(FuzzRegressions, FloatsThatAreNoIntegersAreRefusedAsIntegers) {
  for (double v : {std::nan(""), 1e300, -1e300, 9.3e18}) {
    const io::NpyArray a = io::NpyArray::doubles({v}, {1});
    EXPECT_THROW((void)a.to_ints(), Error) << v;
  }
  EXPECT_EQ(io::NpyArray::doubles({-3.0, 4.0}, {2}).to_ints(), (std::vector<int64_t>{-3, 4}));
}

}  // namespace
}  // namespace reenact::fuzz
