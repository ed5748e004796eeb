// Data-parallel training over c10d/Gloo on loopback: `reenact train behavior` as two processes
// (scripts/dist/launch_local.sh, half of every batch each) gives the same weights and the same
// log as one process on the whole batch; a run of two processes stopped after one epoch and
// resumed by one process ends where an uninterrupted run does; the launch variables (torchrun's
// and Slurm's) are read as documented.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "behavior/behavior_model.h"
#include "io/error.h"
#include "pipeline/distributed.h"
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

test::CommandResult train(int processes, const std::string& out, const std::string& extra = "", int port = 29531) {
  const std::string args = " -q train behavior --config " + shell_quote(setup().config) + " --data " +
                           shell_quote(setup().data) + " -o " + shell_quote(out) + extra;
  if (processes == 1) return test::run_command("OMP_WAIT_POLICY=passive " + bin() + " --threads 2" + args);
  return test::run_command("cd " + shell_quote(setup().dir.path().string()) + " && MASTER_PORT=" + std::to_string(port) +
                           " THREADS=1 " + launcher() + " " + std::to_string(processes) + " " + bin() + args);
}

double max_weight_difference(const std::string& a, const std::string& b) {
  behavior::BehaviorModel ma = behavior::load_behavior_model(a), mb = behavior::load_behavior_model(b);
  const auto pa = ma.net->parameters(), pb = mb.net->parameters();
  EXPECT_EQ(pa.size(), pb.size());
  double worst = 0;
  for (size_t k = 0; k < std::min(pa.size(), pb.size()); ++k)
    worst = std::max(worst, (pa[k] - pb[k]).abs().max().item<double>());
  return worst;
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

TEST(DistributedTraining, LaunchVariables) {
  EXPECT_EQ(first_slurm_host("node[03-05,9],gpu1"), "node03");
  EXPECT_EQ(first_slurm_host("gpu1,gpu2"), "gpu1");
  EXPECT_EQ(first_slurm_host("vm"), "vm");
  for (const char* v : {"WORLD_SIZE", "RANK", "MASTER_ADDR", "MASTER_PORT", "SLURM_NTASKS", "SLURM_PROCID",
                        "SLURM_JOB_NODELIST", "SLURM_NODELIST"})
    unsetenv(v);
  EXPECT_FALSE(distributed_env().has_value());
  setenv("SLURM_NTASKS", "4", 1);
  setenv("SLURM_PROCID", "2", 1);
  setenv("SLURM_JOB_NODELIST", "n[07-08]", 1);
  auto e = distributed_env();
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->rank, 2);
  EXPECT_EQ(e->world, 4);
  EXPECT_EQ(e->master_addr, "n07");
  EXPECT_EQ(e->master_port, 29500);
  EXPECT_EQ(e->source, "slurm");
  setenv("WORLD_SIZE", "2", 1);  // torchrun's variables win
  setenv("RANK", "1", 1);
  setenv("MASTER_PORT", "29999", 1);
  e = distributed_env();
  EXPECT_EQ(e->source, "torchrun");
  EXPECT_EQ(e->rank, 1);
  EXPECT_EQ(e->master_port, 29999);
  setenv("RANK", "2", 1);
  EXPECT_THROW(distributed_env(), Error);
  setenv("WORLD_SIZE", "1", 1);
  setenv("RANK", "0", 1);
  EXPECT_FALSE(distributed_env().has_value()) << "a world of one is one process";
  for (const char* v : {"WORLD_SIZE", "RANK", "MASTER_PORT", "SLURM_NTASKS", "SLURM_PROCID", "SLURM_JOB_NODELIST"})
    unsetenv(v);
}

}  // namespace
}  // namespace reenact::pipeline
