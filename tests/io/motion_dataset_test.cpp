// Dataset building on real mocap: windows never cross clips and equal an independent recomputation,
// the split never shares a subject (or clip), statistics come from training windows only, labels
// come from the CMU index and Bandai's content labels, and configs are validated.
#include <gtest/gtest.h>

#include <fstream>
#include <filesystem>
#include <set>

namespace fs = std::filesystem;

#include "io/mocap/bvh.h"
#include "io/core/error.h"
#include "io/mocap/motion_dataset.h"
#include "tests/support/test_support.h"

namespace reenact {
namespace {

std::string write_config(const test::TempDir& tmp, const std::string& body) {
  const std::string path = tmp.file("dataset.yaml");
  std::ofstream(path) << "data_root: " << test::data_dir().string() << "\n" << body;
  return path;
}

const char* kSources = R"(test_fraction: 0.34
sources:
  - {name: amc, path: cmu_mocap/asf_amc, extension: .amc, licence: CMU, labels: cmu_index, split_by: subject}
  - {name: cgspeed, path: cmu_mocap/bvh_cgspeed, extension: .bvh, licence: CMU, labels: cmu_index, split_by: subject}
  - {name: bandai, path: bandai_namco/dataset-2_subset/data, extension: .bvh, match: _walk_, licence: CC BY-NC 4.0,
     labels: bandai, split_by: clip}
)";

class MotionDatasetTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new test::TempDir;
    data_ = new io::MotionDataset(io::build_dataset(io::read_dataset_options(write_config(*tmp_, kSources))));
  }
  static void TearDownTestSuite() {
    delete data_;
    delete tmp_;
  }
  static test::TempDir* tmp_;
  static io::MotionDataset* data_;
};
test::TempDir* MotionDatasetTest::tmp_ = nullptr;
io::MotionDataset* MotionDatasetTest::data_ = nullptr;

TEST_F(MotionDatasetTest, CmuTakesAreDedupedAndLabelled) {
  const io::MotionDataset& d = *data_;
  int amc_01_01 = 0, bvh_01_01 = 0;
  for (const auto& c : d.clips) {
    amc_01_01 += c.path.find("01_01.amc") != std::string::npos;
    bvh_01_01 += c.path.find("01_01.bvh") != std::string::npos;
    if (c.path.find("131_03") != std::string::npos) {
      EXPECT_EQ(c.action, "jump");  // "start-hop-stop"
    }
    if (c.path.find("131_01") != std::string::npos) {
      EXPECT_EQ(c.action, "walk");  // "start-walk-stop"
    }
    if (c.path.find("02_03.amc") != std::string::npos) {
      EXPECT_EQ(c.action, "run");  // "run/jog"
    }
    if (c.source == "bandai") {
      EXPECT_EQ(c.action, "walk");
      EXPECT_EQ(c.licence, "CC BY-NC 4.0");
    }
  }
  EXPECT_EQ(amc_01_01, 1);
  EXPECT_EQ(bvh_01_01, 0) << "01_01 exists as AMC and BVH: the first source keeps it";
  EXPECT_EQ(d.clips.size(), 13u + 3u + 7u);  // 13 AMC, cgspeed 131_01-03, 7 Bandai walk styles
}

TEST_F(MotionDatasetTest, SplitSharesNoSubjectOrClip) {
  std::set<std::string> train, test;
  for (const auto& c : data_->clips) {
    const std::string group = c.source == "bandai" ? c.path : c.subject;
    (c.test ? test : train).insert(group);
  }
  for (const auto& g : test) EXPECT_EQ(train.count(g), 0u) << g << " is in both splits";
  EXPECT_FALSE(test.empty());
  EXPECT_FALSE(train.empty());
  for (size_t i = 0; i < data_->train_clip.size(); ++i) EXPECT_FALSE(data_->clips[data_->train_clip[i]].test);
  for (size_t i = 0; i < data_->test_clip.size(); ++i) EXPECT_TRUE(data_->clips[data_->test_clip[i]].test);
}

TEST_F(MotionDatasetTest, WindowsStayInsideTheirClipAndMatchARecomputation) {
  const io::MotionDataset& d = *data_;
  for (size_t i = 0; i < d.train_clip.size(); ++i)
    ASSERT_LE(d.train_start[i] + d.window, d.clips[d.train_clip[i]].frames);
  // Recompute one Bandai window independently: read, map, resample, canonicalise at its start.
  size_t w = 0;
  while (w < d.train_clip.size() && d.clips[d.train_clip[w]].source != "bandai") ++w;
  ASSERT_LT(w, d.train_clip.size());
  const io::DatasetClip& clip = d.clips[d.train_clip[w]];
  const PoseSequence rig = io::read_bvh(clip.path);
  const PoseSequence body = resample(io::to_h36m(rig), 25.0);
  const CanonicalTransform c = canonical_transform(body, d.train_start[w], {});
  const float* window = d.train.data() + w * d.window * 17 * 3;
  for (int t = 0; t < d.window; ++t)
    for (int j = 0; j < 17; ++j) {
      const Eigen::Vector3f p = c.apply(body.at(d.train_start[w] + t, j));
      for (int k = 0; k < 3; ++k) ASSERT_NEAR(window[(t * 17 + j) * 3 + k], p[k], 1e-5) << t << " " << j;
    }
  // First frame of every window: pelvis over the origin, facing +z.
  for (size_t i = 0; i < d.train_clip.size(); ++i) {
    const float* f = d.train.data() + i * d.window * 17 * 3;
    ASSERT_NEAR(f[0], 0.0f, 1e-4);
    ASSERT_NEAR(f[2], 0.0f, 1e-4);
  }
}

TEST_F(MotionDatasetTest, StatisticsComeFromTrainingWindowsOnly) {
  const io::MotionDataset& d = *data_;
  ASSERT_EQ(d.mean.size(), 51u);
  const size_t frames = d.train.size() / 51;
  for (int k : {0, 4, 31, 50}) {
    double s = 0, sq = 0;
    for (size_t f = 0; f < frames; ++f) s += d.train[f * 51 + k], sq += double(d.train[f * 51 + k]) * d.train[f * 51 + k];
    const double mean = s / frames;
    EXPECT_NEAR(d.mean[k], mean, 1e-4);
    EXPECT_NEAR(d.std[k], std::sqrt(sq / frames - mean * mean), 1e-3);
  }
}

TEST_F(MotionDatasetTest, SaveLoadRoundTripIsExact) {
  io::save_dataset(*data_, tmp_->file("d.npz"));
  const io::MotionDataset r = io::load_dataset(tmp_->file("d.npz"));
  EXPECT_EQ(r.train, data_->train);
  EXPECT_EQ(r.test, data_->test);
  EXPECT_EQ(r.train_start, data_->train_start);
  EXPECT_EQ(r.test_action, data_->test_action);
  EXPECT_EQ(r.mean, data_->mean);
  EXPECT_EQ(r.actions, data_->actions);
  ASSERT_EQ(r.clips.size(), data_->clips.size());
  EXPECT_EQ(r.clips[5].path, data_->clips[5].path);
  EXPECT_EQ(r.config_text, data_->config_text);
  EXPECT_NE(io::summary_table(r).find("| **total** |"), std::string::npos);
}

TEST(MotionDatasetConfig, ErrorsNameFileAndField) {
  test::TempDir tmp;
  auto expect_config_error = [&](const std::string& body, const std::string& part) {
    try {
      io::read_dataset_options(write_config(tmp, body));
      FAIL() << body;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kConfig);
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("dataset.yaml"), std::string::npos) << e.what();
    }
  };
  expect_config_error("windw: 51\nsources: []\n", "unknown key 'windw'");
  expect_config_error("window: 1\nsources: [{name: a, path: b, extension: .bvh}]\n", "window");
  expect_config_error("sources: [{name: a, path: b, extension: .fbx}]\n", "extension");
  expect_config_error("sources: [{name: a, path: b, extension: .bvh, labels: imdb}]\n", "labels");
  expect_config_error("canonical: {mode: sideways}\nsources: [{name: a, path: b, extension: .bvh}]\n", "mode");
  expect_config_error("sources: [{name: a, path: b, extension: .bvh, unit: furlong}]\n", "furlong");
  expect_config_error("window: [\n", "line");
  std::ofstream(tmp.file("walk.bvh")) << "x";
  const std::string odd_path = fs::path(tmp.file("walk.bvh")).lexically_relative(test::data_dir()).string();
  const io::DatasetOptions odd = io::read_dataset_options(
      write_config(tmp, "sources: [{name: a, path: " + odd_path + ", extension: .bvh, labels: cmu_index}]\n"));
  try {
    io::build_dataset(odd);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInput);
    EXPECT_NE(std::string(e.what()).find("cmu_index"), std::string::npos) << e.what();
  }
  const io::DatasetOptions missing = io::read_dataset_options(write_config(tmp, "sources: [{name: a, path: nowhere, extension: .bvh}]\n"));
  EXPECT_THROW(io::build_dataset(missing), Error);
}

TEST(MotionDatasetConfig, ManifestListsTheFiles) {
  test::TempDir tmp;
  // Manifest paths are relative to data_root, like its entries.
  auto relative = [](const std::string& p) { return fs::path(p).lexically_relative(test::data_dir()).string(); };
  std::ofstream(tmp.file("list.txt")) << "# two CMU takes\ncmu_mocap/bvh_cgspeed/131_01.bvh\n\n"
                                         "cmu_mocap/bvh_cgspeed/131_03.bvh  # hop\n";
  std::ofstream(tmp.file("bad.txt")) << "cmu_mocap/bvh_cgspeed/nothere.bvh\n";
  auto config = [&](const std::string& list) {
    return io::read_dataset_options(write_config(tmp, "sources: [{name: m, manifest: " + relative(tmp.file(list)) +
                                                      ", extension: .bvh, labels: cmu_index, split_by: clip}]\n"));
  };
  const io::MotionDataset d = io::build_dataset(config("list.txt"));
  ASSERT_EQ(d.clips.size(), 2u);
  EXPECT_EQ(d.clips[1].action, "jump");
  try {
    io::build_dataset(config("bad.txt"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("line 1"), std::string::npos) << e.what();
  }
}

TEST(MotionDatasetConfig, ShippedConfigsLoad) {
  for (const char* name : {"cmu.yaml", "all.yaml"}) {
    const io::DatasetOptions o = io::read_dataset_options(std::string(REENACT_SOURCE_DIR) + "/configs/motion/" + name);
    EXPECT_EQ(o.window, 51);
    EXPECT_EQ(o.fps, 25.0);
  }
}

TEST(CmuActions, DescriptionsMapToClasses) {
  EXPECT_EQ(io::cmu_action_class("walk on uneven terrain"), "walk");
  EXPECT_EQ(io::cmu_action_class("basketball - forward dribble"), "basketball");
  EXPECT_EQ(io::cmu_action_class("dance - expressive arms, pirouette"), "dance");
  EXPECT_EQ(io::cmu_action_class("punch/strike"), "punch");
  EXPECT_EQ(io::cmu_action_class("playground - forward jumps, turn around"), "jump");
  EXPECT_EQ(io::cmu_action_class("Unknown"), "other");
}

}  // namespace
}  // namespace reenact
