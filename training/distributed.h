// Data-parallel training across processes on torch's c10d: a TCPStore for the rendezvous and a
// Gloo process group (both in Debian's libtorch; Gloo's headers from libgloo-dev) for the
// all-reduces. Configured the way torchrun and Slurm configure a job:
//   RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT                     (torchrun, scripts/dist/launch_local.sh)
//   SLURM_PROCID, SLURM_NTASKS, the first host of SLURM_NODELIST   (srun; MASTER_PORT or 29500)
// One process (no variables, or a world of 1) needs none of it.
//
//   std::optional<DistributedEnv> env = distributed_env();
//   GlooGroup group(*env);                      // blocks until every rank has joined
//   group.allreduce_sum(gradients);             // bucketed, in place
#pragma once

#include <torch/types.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace reenact::training {

struct DistributedEnv {
  int rank = 0, world = 1;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  std::string source;  // "torchrun" or "slurm"
};

// From the environment; nullopt when it names no world (or a world of one). Error(kUsage) for
// inconsistent values (a rank outside the world, a port that is no port).
std::optional<DistributedEnv> distributed_env();

// The first host of a Slurm node list: "node[03-05,9],gpu1" -> "node03".
std::string first_slurm_host(const std::string& nodelist);

class GlooGroup {
 public:
  explicit GlooGroup(const DistributedEnv& env);  // Error(kInput) when the rendezvous fails
  ~GlooGroup();
  GlooGroup(const GlooGroup&) = delete;
  GlooGroup& operator=(const GlooGroup&) = delete;

  int rank() const { return env_.rank; }
  int world() const { return env_.world; }
  // Sums every tensor over the processes, in place: float32 tensors are packed into buckets of
  // up to 16 MB (one all-reduce each, all in flight together), others are reduced one by one.
  void allreduce_sum(std::vector<torch::Tensor>& tensors);
  void barrier();
  double allreduce_seconds() const { return seconds_; }  // spent waiting in allreduce_sum so far
  int64_t allreduce_calls() const { return calls_; }

 private:
  struct Impl;
  DistributedEnv env_;
  std::unique_ptr<Impl> impl_;
  double seconds_ = 0;
  int64_t calls_ = 0;
};

}  // namespace reenact::training
