// Training on real CMU clips: the loss falls, a seed fixes the result, a resumed run equals an
// uninterrupted one, the flow's held-out likelihood rises; transfer and sampling on PoseSequences.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>

#include "behavior/reenactment.h"
#include "behavior/trainer.h"
#include "io/core/error.h"
#include "io/mocap/motion_file.h"
#include "tests/support/test_support.h"

namespace reenact::behavior {
namespace {

BehaviorOptions tiny_options(int epochs) {
  BehaviorOptions o;
  o.network.latent_dim = 16;
  o.network.posture_hidden = {32};
  o.network.posture_frame_embed = 8;
  o.objective.posture_steps = 2;
  o.objective.dual_lr = 1e-3;
  o.objective.info_budget_nats = 20;
  o.training.epochs = epochs;
  o.training.batch = 32;
  o.training.lr = 3e-3;
  o.training.lr_decay_epochs = {};
  o.training.freeze_last_epochs = 0;
  o.flow.blocks = 2;
  o.flow.hidden = 32;
  o.flow.hidden_layers = 1;
  o.flow.epochs = 8;
  o.flow.batch = 32;
  o.flow.lr = 3e-3;
  return o;
}

class BehaviorTraining : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    torch::set_num_threads(1);
    tmp_ = new test::TempDir;
    const std::string config = tmp_->file("dataset.yaml");
    // CMU subject 02's ASF/AMC takes (walk, run, jump, ...), split by clip.
    std::ofstream(config) << "data_root: " << test::data_dir().string() << "\ntest_fraction: 0.3\nsources:\n"
                          << "  - {name: amc02, path: cmu_mocap/asf_amc/02, extension: .amc, fps: 120, licence: CMU,"
                             " labels: cmu_index, split_by: clip}\n";
    data_ = new io::MotionDataset(io::build_dataset(io::read_dataset_options(config)));
  }
  static void TearDownTestSuite() {
    delete data_;
    delete tmp_;
  }
  static test::TempDir* tmp_;
  static io::MotionDataset* data_;
};
test::TempDir* BehaviorTraining::tmp_ = nullptr;
io::MotionDataset* BehaviorTraining::data_ = nullptr;

TEST_F(BehaviorTraining, LossFallsOnRealClips) {
  ASSERT_GT(data_->train_windows(), 20);
  ASSERT_GT(data_->test_windows(), 0);
  std::vector<EpochRecord> h;
  train_behavior(tiny_options(6), *data_, {}, {}, &h);
  ASSERT_EQ(h.size(), 6u);
  EXPECT_LT(h.back().rec, 0.6 * h.front().rec);
  EXPECT_LT(h.back().test_rec, h.front().test_rec);
  EXPECT_GT(h.back().kl, 0.0);
}

TEST_F(BehaviorTraining, SameSeedSameModelAndResumeEqualsUninterrupted) {
  const BehaviorOptions o = tiny_options(3);
  std::vector<EpochRecord> full_h, resumed_h;
  BehaviorModel full = train_behavior(o, *data_, {}, {}, &full_h);
  const std::string ckpt = tmp_->file("resume.ckpt");
  train_behavior(o, *data_, {ckpt, false, 2}, {});  // "killed" after 2 epochs
  BehaviorModel resumed = train_behavior(o, *data_, {ckpt, true, 0}, {}, &resumed_h);
  ASSERT_EQ(resumed_h.size(), 3u);
  EXPECT_DOUBLE_EQ(resumed_h.back().rec, full_h.back().rec);
  EXPECT_DOUBLE_EQ(resumed.gamma_kl, full.gamma_kl);
  auto a = full.net->named_parameters(), b = resumed.net->named_parameters();
  for (const auto& p : a) EXPECT_TRUE(torch::equal(p.value(), b[p.key()])) << p.key();

  BehaviorOptions other = o;
  other.training.lr = 1e-2;
  try {
    train_behavior(other, *data_, {ckpt, true, 0}, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kConfig);
  }
}

TEST_F(BehaviorTraining, FlowRaisesHeldOutLikelihoodAndSamplesFromATarget) {
  BehaviorModel m = train_behavior(tiny_options(3), *data_, {}, {});
  std::vector<EpochRecord> h;
  train_flow(m, *data_, {}, {}, &h);
  ASSERT_TRUE(m.has_flow());
  EXPECT_GT(h.back().test_loglik, h.front().test_loglik);

  const PoseSequence target = io::to_h36m(io::read_motion_file(test::data_file("cmu_mocap/asf_amc/01/01_01.amc"), {}).front());
  const std::vector<PoseSequence> s = sample(m, target, 30, 3, SampleFrom::kFlow, 7, 2);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].frames, 101);
  for (int j = 0; j < 17; ++j) EXPECT_LT((s[0].at(0, j) - target.at(30, j)).norm(), 1e-5);  // starts at the target
  EXPECT_NE(s[0].xyz, s[1].xyz);  // different codes, different motions
  EXPECT_EQ(sample(m, target, 30, 1, SampleFrom::kPrior, 7)[0].xyz, sample(m, target, 30, 1, SampleFrom::kPrior, 7)[0].xyz);
}

TEST_F(BehaviorTraining, TransferChainsWindowsFromTheTargetPosture) {
  BehaviorModel m = train_behavior(tiny_options(2), *data_, {}, {});
  const PoseSequence source = io::to_h36m(io::read_motion_file(test::data_file("cmu_mocap/asf_amc/02/02_01.amc"), {}).front());
  const PoseSequence target = io::to_h36m(io::read_motion_file(test::data_file("cmu_mocap/asf_amc/01/01_01.amc"), {}).front());
  const PoseSequence out = transfer(m, source, target, 100);
  const int64_t frames_25hz = resample(source, 25.0).frames;
  EXPECT_EQ(out.frames, 1 + frames_25hz) << "every source frame is re-enacted, the remainder window included";
  ASSERT_NE(frames_25hz % 50, 0) << "the test needs a source with a remainder";
  EXPECT_DOUBLE_EQ(out.fps, 25.0);
  for (int j = 0; j < 17; ++j) EXPECT_LT((out.at(0, j) - target.at(100, j)).norm(), 1e-5);
  EXPECT_EQ(out.action, source.action);
  // The codes are the source windows' posterior means.
  const std::vector<BehaviorCode> codes = encode(m, prepare_sequence(m, source, "source"));
  EXPECT_EQ(static_cast<int64_t>(codes.size()), frames_25hz / 50);

  try {
    transfer(m, source, target, target.frames + 5);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInput);
    EXPECT_NE(std::string(e.what()).find("out of range"), std::string::npos);
  }
  // The whole windows are the chain's (up to the 10 frames blending into the remainder's window,
  // which ends at the source's end and is decoded from where the chain stands at its start).
  const PoseSequence whole = decode_chain(m, [&] {
    std::vector<std::vector<float>> z;
    for (const BehaviorCode& c : codes) z.push_back(c.mu);
    return z;
  }(), target, 100);
  const int64_t keep = 50 * (frames_25hz / 50) - 10;  // output frames that are the chain's alone
  for (int64_t t = 0; t <= keep; ++t)
    for (int j = 0; j < 17; ++j) ASSERT_LT((out.at(t, j) - whole.at(t, j)).norm(), 1e-4) << t << " " << j;  // batch rounding

  // Shorter than one window: read forth and back, and as long as the source.
  PoseSequence short_source = resample(source, 25.0);
  short_source.frames = 30;
  short_source.xyz.resize(30 * 17 * 3);
  short_source.valid.clear();
  const PoseSequence short_out = transfer(m, short_source, target, 0);
  EXPECT_EQ(short_out.frames, 31);
  for (int j = 0; j < 17; ++j) EXPECT_LT((short_out.at(0, j) - target.at(0, j)).norm(), 1e-5);
  short_source.frames = 1;
  short_source.xyz.resize(17 * 3);
  EXPECT_THROW(transfer(m, short_source, target, 0), Error);
}

TEST(KeepBoneLengths, SetsLengthsAlongTheOutputDirections) {
  PoseSequence s(Skeleton::h36m17(), 25.0, 2);
  for (int j = 0; j < 17; ++j) s.set(1, j, Eigen::Vector3f(0.1f * j, 1.0f + 0.05f * j, 0.02f * j * j));
  const PoseSequence before = s;
  std::vector<float> lengths(17);
  for (int j = 1; j < 17; ++j) lengths[j] = 0.1f + 0.01f * j;
  keep_bone_lengths(s, 1, 1, lengths);
  EXPECT_EQ(s.at(1, 0), before.at(1, 0));  // the root stays
  for (int j = 1; j < 17; ++j) {
    const int p = s.skeleton.parent(j);
    const Eigen::Vector3f d = s.at(1, j) - s.at(1, p), d0 = before.at(1, j) - before.at(1, p);
    EXPECT_NEAR(d.norm(), lengths[j], 1e-6);
    EXPECT_NEAR(d.normalized().dot(d0.normalized()), 1.0, 1e-6);  // direction kept
  }
  EXPECT_EQ(s.at(0, 5), before.at(0, 5));  // frames outside the range untouched
}

}  // namespace
}  // namespace reenact::behavior
