// `reenact train behavior|flow`, `reenact behavior transfer|sample|encode`, `reenact eval behavior`
// as a user runs them, on real CMU clips with a tiny config (the real configs train for minutes).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/npz.h"
#include "io/core/pose_sequence.h"
#include "tests/support/test_support.h"

namespace reenact {
namespace {

namespace fs = std::filesystem;
using test::shell_quote;

test::CommandResult run(const std::string& args) {
  return test::run_command(shell_quote(REENACT_BINARY) + " -q --threads 1 " + args);
}

size_t lines(const std::string& path) {
  std::ifstream in(path);
  size_t n = 0;
  for (std::string line; std::getline(in, line);) n += !line.empty();
  return n;
}

class BehaviorCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new test::TempDir;
    std::ofstream(tmp_->file("data.yaml"))
        << "data_root: " << test::data_dir().string() << "\ntest_fraction: 0.3\nsources:\n"
        << "  - {name: amc02, path: cmu_mocap/asf_amc/02, extension: .amc, fps: 120, licence: CMU, labels: cmu_index,"
           " split_by: clip}\n";
    std::ofstream(tmp_->file("tiny.yaml"))
        << "network: {latent_dim: 16, posture_hidden: [32], posture_frame_embed: 8}\n"
           "objective: {posture_steps: 2, dual_lr: 1.0e-3, info_budget_nats: 20}\n"
           "training: {epochs: 2, batch: 32, lr: 3.0e-3, lr_decay_epochs: [], freeze_last_epochs: 0}\n"
           "flow: {blocks: 2, hidden: 32, hidden_layers: 1, epochs: 3, batch: 32, lr: 1.0e-3}\n";
    model_ = tmp_->file("tiny.pt");
    const auto a = run("train behavior --config " + shell_quote(tmp_->file("tiny.yaml")) + " --data " +
                       shell_quote(tmp_->file("data.yaml")) + " -o " + shell_quote(model_) + " --stop-after 1");
    ASSERT_EQ(a.exit_code, 0) << a.err;
    stopped_with_checkpoint_ = fs::exists(model_ + ".ckpt") && !fs::exists(model_);
    const auto b = run("train behavior --config " + shell_quote(tmp_->file("tiny.yaml")) + " --data " +
                       shell_quote(tmp_->file("data.yaml")) + " -o " + shell_quote(model_) + " --resume");
    ASSERT_EQ(b.exit_code, 0) << b.err;
    const auto f = run("train flow --model " + shell_quote(model_) + " --data " + shell_quote(tmp_->file("data.yaml")));
    ASSERT_EQ(f.exit_code, 0) << f.err;
    // Real poses to transfer: CMU 02_01 (walk) onto 01_01's posture at frame 40.
    for (const char* take : {"02/02_01", "01/01_01"}) {
      const std::string name = fs::path(take).filename().string() + ".npz";
      const auto c = run("motion convert " + shell_quote(test::data_file(std::string("cmu_mocap/asf_amc/") + take + ".amc")) +
                         " --fps 25 -o " + shell_quote(tmp_->file(name)));
      ASSERT_EQ(c.exit_code, 0) << c.err;
    }
  }
  static void TearDownTestSuite() { delete tmp_; }
  static test::TempDir* tmp_;
  static std::string model_;
  static bool stopped_with_checkpoint_;
};
test::TempDir* BehaviorCli::tmp_ = nullptr;
std::string BehaviorCli::model_;
bool BehaviorCli::stopped_with_checkpoint_ = false;

TEST_F(BehaviorCli, TrainingStopsResumesAndWritesLogPlotAndModel) {
  EXPECT_TRUE(stopped_with_checkpoint_);
  EXPECT_TRUE(fs::exists(model_));
  EXPECT_FALSE(fs::exists(model_ + ".ckpt"));  // removed once training completed
  EXPECT_EQ(lines(tmp_->file("tiny.csv")), 3u);  // header + 2 epochs, the first from before the resume
  EXPECT_GT(fs::file_size(tmp_->file("tiny.png")), 1000u);
  EXPECT_EQ(lines(tmp_->file("tiny.flow.csv")), 4u);
  EXPECT_TRUE(test::part_files(fs::path(model_).parent_path()).empty());
}

TEST_F(BehaviorCli, TransferSampleAndEncodeWritePoseFiles) {
  const std::string out = tmp_->file("transfer.npz");
  const auto t = run("behavior transfer --model " + shell_quote(model_) + " --source " + shell_quote(tmp_->file("02_01.npz")) +
                     " --target " + shell_quote(tmp_->file("01_01.npz") + ":40") + " -o " + shell_quote(out));
  ASSERT_EQ(t.exit_code, 0) << t.err;
  const PoseSequence r = load_pose_sequence(out), target = load_pose_sequence(tmp_->file("01_01.npz"));
  EXPECT_EQ(r.frames, 73);  // 72 frames at 25 Hz, every one re-enacted (+ the start posture)
  EXPECT_LT((r.at(0, 0) - target.at(40, 0)).norm(), 1e-5);

  const std::string samples = tmp_->file("samples.npz");
  const auto s = run("behavior sample --model " + shell_quote(model_) + " --target " + shell_quote(tmp_->file("01_01.npz")) +
                     " -n 3 --windows 2 -o " + shell_quote(samples));
  ASSERT_EQ(s.exit_code, 0) << s.err;
  EXPECT_EQ(io::NpzArchive::read(samples).get("samples").shape, (std::vector<int64_t>{3, 101, 17, 3}));
  EXPECT_EQ(load_pose_sequence(samples).frames, 101);

  const std::string codes = tmp_->file("codes.npz");
  const auto e = run("behavior encode --model " + shell_quote(model_) + " " + shell_quote(tmp_->file("01_01.npz")) +
                     " --stride 25 -o " + shell_quote(codes));
  ASSERT_EQ(e.exit_code, 0) << e.err;
  const io::NpzArchive c = io::NpzArchive::read(codes);
  const int64_t frames = target.frames;
  EXPECT_EQ(c.get("mu").shape, (std::vector<int64_t>{(frames - 50) / 25 + 1, 16}));
}

TEST_F(BehaviorCli, EvalPrintsThePapersTablesAsJson) {
  const auto r = run("eval behavior --json --model " + shell_quote(model_) + " --data " + shell_quote(tmp_->file("data.yaml")) +
                     " --regressor-epochs 2 --classifier-epochs 1 --classifier-hidden 32 --realism-epochs 1 --sample-starts 3");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["objective"], "full");
  for (const char* t : {"1", "10", "50"}) {
    EXPECT_GT(j["tde"][t].get<double>(), 0.0);
    EXPECT_GT(j["re"][t].get<double>(), 0.0);
  }
  EXPECT_GE(j["accuracy"].get<double>(), 0.0);
  EXPECT_LE(j["accuracy_real"].get<double>(), 1.0);
  EXPECT_EQ(j["sampler"], "flow");
  EXPECT_GT(j["apd"].get<double>(), 0.0);
  EXPECT_FALSE(j["realism"]["flow"].is_null());
}

TEST_F(BehaviorCli, BadInputsGiveExitCodesAndNames) {
  const auto missing = run("behavior transfer --model " + shell_quote(tmp_->file("nope.pt")) + " --source " +
                           shell_quote(tmp_->file("02_01.npz")) + " --target " + shell_quote(tmp_->file("01_01.npz")) +
                           " -o " + shell_quote(tmp_->file("x.npz")));
  EXPECT_EQ(missing.exit_code, 5);
  EXPECT_NE(missing.err.find("nope.pt"), std::string::npos);
  const auto frame = run("behavior transfer --model " + shell_quote(model_) + " --source " + shell_quote(tmp_->file("02_01.npz")) +
                         " --target " + shell_quote(tmp_->file("01_01.npz") + ":99999") + " -o " + shell_quote(tmp_->file("x.npz")));
  EXPECT_EQ(frame.exit_code, 3);
  EXPECT_NE(frame.err.find("out of range"), std::string::npos);
  EXPECT_FALSE(fs::exists(tmp_->file("x.npz")));
  const auto resume = run("train behavior --config " + shell_quote(tmp_->file("tiny.yaml")) + " --data " +
                          shell_quote(tmp_->file("data.yaml")) + " -o " + shell_quote(tmp_->file("fresh.pt")) + " --resume");
  EXPECT_EQ(resume.exit_code, 3);
  EXPECT_NE(resume.err.find("fresh.pt.ckpt"), std::string::npos);
  std::ofstream(tmp_->file("bad.yaml")) << "network: {latent_dim: 15}\n";
  const auto config = run("train behavior --config " + shell_quote(tmp_->file("bad.yaml")) + " --data " +
                          shell_quote(tmp_->file("data.yaml")) + " -o " + shell_quote(tmp_->file("bad.pt")));
  EXPECT_EQ(config.exit_code, 4);
  EXPECT_NE(config.err.find("latent_dim = 15"), std::string::npos);
}

}  // namespace
}  // namespace reenact
