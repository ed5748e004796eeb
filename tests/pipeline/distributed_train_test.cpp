// Data-parallel training over c10d/Gloo on loopback: `reenact train behavior` and `train
// appearance` as two processes (scripts/dist/launch_local.sh, half of every batch each) give the
// same weights and the same log as one process on the whole batch; a run of two processes stopped
// part-way and resumed by one process (and the other way round) ends where an uninterrupted run
// does; a --minutes budget stops every process at the same step; the launch variables (torchrun's
// and Slurm's) are read as documented.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <tuple>

#include "appearance/appearance_model.h"
#include "behavior/behavior_model.h"
#include "io/core/error.h"
#include "training/distributed.h"
#include "tests/support/test_support.h"

namespace reenact::pipeline {
namespace {

namespace fs = std::filesystem;
using test::shell_quote;

std::string bin() { return shell_quote(REENACT_BINARY); }
std::string launcher() { return shell_quote((fs::path(REENACT_SOURCE_DIR) / "scripts/dist/launch_local.sh").string()); }

// A small behavior config (the CPU default with narrow layers, 2 epochs) and the CMU dataset.
struct Setup {
  test::TempDir dir;
  std::string data = dir.file("cmu.npz"), config = dir.file("tiny.yaml");
  Setup() {
    const auto r = test::run_command(bin() + " -q dataset build --config " +
                                     shell_quote((fs::path(REENACT_SOURCE_DIR) / "configs/motion/cmu.yaml").string()) +
                                     " --data-root " + shell_quote(test::data_dir().string()) + " -o " + shell_quote(data));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    std::ifstream in(fs::path(REENACT_SOURCE_DIR) / "configs/behavior/cpu.yaml");
    std::string text((std::istreambuf_iterator<char>(in)), {});
    for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
             {"latent_dim: 256", "latent_dim: 32"}, {"posture_hidden: [256, 256, 128]", "posture_hidden: [32]"},
             {"posture_frame_embed: 64", "posture_frame_embed: 8"}, {"epochs: 100", "epochs: 2"}}) {
      const size_t at = text.find(from);
      EXPECT_NE(at, std::string::npos) << from;
      if (at != std::string::npos) text.replace(at, from.size(), to);
    }
    std::ofstream(config) << text;
  }
};

Setup& setup() {
  static Setup s;
  return s;
}

// `reenact ARGS` as one process with 2 threads, or as N processes of 1 thread on loopback.
// One thread per process on both sides: what is compared is the gradient averaging, not the thread
// count. With 2 threads torch's intra-op reductions add in another order, and on some CPUs (an Intel
// Xeon with AMX here) 12 Adam steps of the appearance net then move a weight by 4e-3 — exactly as far
// as 1 vs 2 threads in a single process do.
test::CommandResult launch(int processes, const std::string& dir, const std::string& args, int port) {
  if (processes == 1) return test::run_command("OMP_WAIT_POLICY=passive " + bin() + " --threads 1" + args);
  return test::run_command("cd " + shell_quote(dir) + " && MASTER_PORT=" + std::to_string(port) + " THREADS=1 " +
                           launcher() + " " + std::to_string(processes) + " " + bin() + args);
}

test::CommandResult train(int processes, const std::string& out, const std::string& extra = "", int port = 29531) {
  return launch(processes, setup().dir.path().string(),
                " -q train behavior --config " + shell_quote(setup().config) + " --data " + shell_quote(setup().data) +
                    " -o " + shell_quote(out) + extra,
                port);
}

// Largest difference between corresponding parameters of two networks.
double largest_difference(const std::vector<torch::Tensor>& pa, const std::vector<torch::Tensor>& pb) {
  EXPECT_EQ(pa.size(), pb.size());
  double worst = 0;
  for (size_t k = 0; k < std::min(pa.size(), pb.size()); ++k)
    worst = std::max(worst, (pa[k] - pb[k]).abs().max().item<double>());
  return worst;
}

double max_weight_difference(const std::string& a, const std::string& b) {
  behavior::BehaviorModel ma = behavior::load_behavior_model(a), mb = behavior::load_behavior_model(b);
  return largest_difference(ma.net->parameters(), mb.net->parameters());
}

std::vector<double> csv_column(const std::string& path, int column) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<double> v;
  while (std::getline(in, line)) {
    std::stringstream s(line);
    std::string cell;
    for (int c = 0; c <= column; ++c) std::getline(s, cell, ',');
    v.push_back(std::stod(cell));
  }
  return v;
}

TEST(DistributedTraining, TwoProcessesWithHalfBatchesTrainTheSameBehaviorModelAsOne) {
  const std::string one = setup().dir.file("one.pt"), two = setup().dir.file("two.pt");
  auto r = train(1, one);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = train(2, two);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const double diff = max_weight_difference(one, two);
  std::printf("[ ddp ] behavior, 2 epochs: largest weight difference, 2 processes vs 1: %.3g\n", diff);
  EXPECT_LT(diff, 1e-4);
  const auto loss1 = csv_column(setup().dir.file("one.csv"), 2), loss2 = csv_column(setup().dir.file("two.csv"), 2);
  ASSERT_EQ(loss1.size(), 2u);
  ASSERT_EQ(loss2.size(), 2u);
  for (size_t e = 0; e < 2; ++e) EXPECT_NEAR(loss1[e], loss2[e], 1e-4 * std::abs(loss1[e]));
  EXPECT_FALSE(fs::exists(setup().dir.file("two.pt.ckpt"))) << "the main process removes its checkpoint at the end";
}

TEST(DistributedTraining, ResumesWithAnotherNumberOfProcesses) {
  const std::string whole = setup().dir.file("whole.pt"), part = setup().dir.file("part.pt");
  ASSERT_EQ(train(1, whole).exit_code, 0);
  auto r = train(2, part, " --stop-after 1", 29541);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(fs::exists(part + ".ckpt"));
  r = train(1, part, " --resume");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_LT(max_weight_difference(whole, part), 1e-4);
}

// The appearance renderer on a 32 px person dataset (70 frames of the aerobics clip): a small net
// with every term of the objective on (random-feature perceptual term, KL, the adversarial
// regressor, alpha); dropout 0, so that two processes can match one exactly, and NCHW activations:
// oneDNN's channels-last kernels (training.memory_format: auto on AVX-512 CPUs) round differently
// at batch 2 and 4, 3.9e-4 apart after the 12 steps, which would hide a real error of that size
// (VUNet.ChannelsLastTrainsTheSameNumbersAsNchw checks that layout on its own).
struct AppearanceSetup {
  test::TempDir dir;
  std::string data = dir.file("d32.npz"), config = dir.file("tiny.yaml"), dropout = dir.file("dropout.yaml");
  AppearanceSetup() {
    const auto r = test::run_command(bin() + " -q --threads 2 appearance dataset " +
                                     shell_quote(test::data_file("videos/romp_sample_video2_aerobics.mp4")) +
                                     " --max-frames 70 --size 32 -o " + shell_quote(data));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const std::string rest =
        "objective: {perceptual: random_conv, kl_start_step: 1}\n"
        "training: {steps: 12, batch: 4, lr: 2.0e-3, checkpoint_every: 3, grid_every: 6, eval_every: 6, "
        "memory_format: nchw}\n";
    std::ofstream(config) << "network: {resolution: 32, base_channels: 8, max_channels: 16, blocks_per_scale: 1, "
                             "dropout: 0}\n" << rest;
    std::ofstream(dropout) << "network: {resolution: 32, base_channels: 8, max_channels: 16, blocks_per_scale: 1, "
                              "dropout: 0.1}\n" << rest;
  }
};

AppearanceSetup& appearance_setup() {
  static AppearanceSetup s;
  return s;
}

test::CommandResult train_appearance(int processes, const std::string& out, const std::string& extra = "",
                                     int port = 29551, const std::string& config = "") {
  const AppearanceSetup& a = appearance_setup();
  return launch(processes, a.dir.path().string(),
                " -q train appearance --config " + shell_quote(config.empty() ? a.config : config) + " --data " +
                    shell_quote(a.data) + " -o " + shell_quote(out) + extra,
                port);
}

double max_appearance_weight_difference(const std::string& a, const std::string& b) {
  appearance::AppearanceModel ma = appearance::load_appearance_model(a), mb = appearance::load_appearance_model(b);
  EXPECT_EQ(ma.steps_trained, mb.steps_trained);
  return largest_difference(ma.net->parameters(), mb.net->parameters());
}

TEST(DistributedTraining, TwoProcessesWithHalfBatchesTrainTheSameAppearanceModelAsOne) {
  const AppearanceSetup& a = appearance_setup();
  const std::string one = a.dir.file("one.pt"), two = a.dir.file("two.pt");
  auto r = train_appearance(1, one);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = train_appearance(2, two);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const double diff = max_appearance_weight_difference(one, two);
  std::printf("[ ddp ] appearance, 12 steps: largest weight difference, 2 processes vs 1: %.3g\n", diff);
  EXPECT_LT(diff, 1e-4);
  // Every logged number (loss, L1, perceptual, alpha, KL, regressor, held-out L1) alike.
  for (int column : {2, 3, 4, 5, 6, 7, 9}) {
    const auto v1 = csv_column(a.dir.file("one.csv"), column), v2 = csv_column(a.dir.file("two.csv"), column);
    ASSERT_EQ(v1.size(), 2u);
    ASSERT_EQ(v2.size(), 2u);
    for (size_t k = 0; k < 2; ++k) EXPECT_NEAR(v1[k], v2[k], 1e-4 * std::abs(v1[k]) + 1e-7) << "column " << column;
  }
  EXPECT_TRUE(fs::exists(a.dir.file("two.grid.png")));
  EXPECT_FALSE(fs::exists(two + ".ckpt")) << "the main process removes its checkpoint at the end";
}

TEST(DistributedTraining, AppearanceResumesWithAnotherNumberOfProcesses) {
  const AppearanceSetup& a = appearance_setup();
  const std::string whole = a.dir.file("whole.pt"), part = a.dir.file("part.pt"), back = a.dir.file("back.pt");
  ASSERT_EQ(train_appearance(1, whole).exit_code, 0);
  auto r = train_appearance(2, part, " --stop-after 6", 29561);  // 2 processes, then 1
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(fs::exists(part + ".ckpt"));
  r = train_appearance(1, part, " --resume");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_LT(max_appearance_weight_difference(whole, part), 1e-4);
  r = train_appearance(1, back, " --stop-after 3");  // 1 process, then 2
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = train_appearance(2, back, " --resume", 29571);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_LT(max_appearance_weight_difference(whole, back), 1e-4);
}

// The look term (objective.look_weight, beyond the paper) on two people: each process decodes its
// share of the batch's swaps, and the processes still make the one-process step.
TEST(DistributedTraining, TheLookTermOnTwoPeopleTrainsTheSameModelWithTwoProcesses) {
  test::TempDir dir;
  const std::string data = dir.file("two.npz"), config = dir.file("look.yaml");
  const auto d = test::run_command(bin() + " -q --threads 2 appearance dataset " +
                                   shell_quote(test::data_file("videos/ubc_fashion")) +
                                   " --max-frames 60 --size 32 -o " + shell_quote(data));
  ASSERT_EQ(d.exit_code, 0) << d.err;
  std::ofstream(config) << "network: {resolution: 32, base_channels: 8, max_channels: 16, blocks_per_scale: 1, "
                           "dropout: 0}\n"
                           "objective: {perceptual: random_conv, kl_start_step: 1, look_weight: 1.0, look_pairs: 4}\n"
                           "training: {steps: 8, batch: 4, lr: 2.0e-3, checkpoint_every: 4, grid_every: 0, "
                           "eval_every: 0, memory_format: nchw}\n";
  const std::string one = dir.file("one.pt"), two = dir.file("two.pt");
  for (const auto& [processes, out, port] : {std::tuple{1, one, 29591}, std::tuple{2, two, 29601}}) {
    const auto r = launch(processes, dir.path().string(),
                          " -q train appearance --config " + shell_quote(config) + " --data " + shell_quote(data) +
                              " -o " + shell_quote(out),
                          port);
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const auto look1 = csv_column(dir.file("one.csv"), 8), look2 = csv_column(dir.file("two.csv"), 8);
  ASSERT_FALSE(look1.empty());
  EXPECT_GT(look1.back(), 0) << "the look term ran";
  ASSERT_EQ(look1.size(), look2.size());
  for (size_t k = 0; k < look1.size(); ++k) EXPECT_NEAR(look1[k], look2[k], 1e-4 * std::abs(look1[k]) + 1e-7);
  const double diff = max_appearance_weight_difference(one, two);
  std::printf("[ ddp ] appearance with the look term, 8 steps: largest weight difference, 2 processes vs 1: %.3g\n",
              diff);
  // Measured: below 1e-4 on an Intel Xeon, 1.54e-4 on an AMD EPYC (the same every run), while the
  // look column above matches to 1e-4 relative on both: Adam at lr 2e-3 turns the all-reduce's other
  // summation order into weight steps of this size. A wrong split of the pairs shows in that column.
  EXPECT_LT(diff, 3e-4);
}

TEST(DistributedTraining, AppearanceTimeBudgetStopsEveryProcessAtTheSameStep) {
  // With dropout on (each process its own masks) and a budget that ends after the first steps:
  // both processes must stop together (one waiting alone for the other would hang), the main
  // process writes the model and keeps the checkpoint.
  const AppearanceSetup& a = appearance_setup();
  const std::string out = a.dir.file("budget.pt");
  const auto r = train_appearance(2, out, " --steps 100000 --minutes 0.002", 29581, a.dropout);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const appearance::AppearanceModel m = appearance::load_appearance_model(out);
  EXPECT_GT(m.steps_trained, 0);
  EXPECT_LT(m.steps_trained, 100000);
  EXPECT_TRUE(fs::exists(out + ".ckpt"));
}

TEST(DistributedTraining, LaunchVariables) {
  EXPECT_EQ(training::first_slurm_host("node[03-05,9],gpu1"), "node03");
  EXPECT_EQ(training::first_slurm_host("gpu1,gpu2"), "gpu1");
  EXPECT_EQ(training::first_slurm_host("vm"), "vm");
  for (const char* v : {"WORLD_SIZE", "RANK", "MASTER_ADDR", "MASTER_PORT", "SLURM_NTASKS", "SLURM_PROCID",
                        "SLURM_JOB_NODELIST", "SLURM_NODELIST"})
    unsetenv(v);
  EXPECT_FALSE(training::distributed_env().has_value());
  setenv("SLURM_NTASKS", "4", 1);
  setenv("SLURM_PROCID", "2", 1);
  setenv("SLURM_JOB_NODELIST", "n[07-08]", 1);
  auto e = training::distributed_env();
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->rank, 2);
  EXPECT_EQ(e->world, 4);
  EXPECT_EQ(e->master_addr, "n07");
  EXPECT_EQ(e->master_port, 29500);
  EXPECT_EQ(e->source, "slurm");
  setenv("WORLD_SIZE", "2", 1);  // torchrun's variables win
  setenv("RANK", "1", 1);
  setenv("MASTER_PORT", "29999", 1);
  e = training::distributed_env();
  EXPECT_EQ(e->source, "torchrun");
  EXPECT_EQ(e->rank, 1);
  EXPECT_EQ(e->master_port, 29999);
  setenv("RANK", "2", 1);
  EXPECT_THROW(training::distributed_env(), Error);
  setenv("WORLD_SIZE", "1", 1);
  setenv("RANK", "0", 1);
  EXPECT_FALSE(training::distributed_env().has_value()) << "a world of one is one process";
  for (const char* v : {"WORLD_SIZE", "RANK", "MASTER_PORT", "SLURM_NTASKS", "SLURM_PROCID", "SLURM_JOB_NODELIST"})
    unsetenv(v);
}

}  // namespace
}  // namespace reenact::pipeline
