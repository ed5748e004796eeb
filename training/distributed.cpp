#include "training/distributed.h"

// ProcessGroupGloo.hpp is guarded by USE_C10D_GLOO (set for this file in CMakeLists.txt).
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdlib>

#include "io/core/error.h"

namespace reenact::training {
namespace {

int env_int(const char* name, int fallback) {
  const char* v = std::getenv(name);
  if (!v || !*v) return fallback;
  try {
    size_t used = 0;
    const int x = std::stoi(v, &used);
    if (used == std::string(v).size()) return x;
  } catch (const std::exception&) {
  }
  throw Error(ErrorCode::kUsage, std::string(name) + "='" + v + "' is not an integer");
}

}  // namespace

std::string first_slurm_host(const std::string& nodelist) {
  const size_t comma = nodelist.find(','), bracket = nodelist.find('[');
  if (bracket == std::string::npos || (comma != std::string::npos && comma < bracket))
    return nodelist.substr(0, comma);
  // prefix[range,...]: the first number of the first range, keeping its zero padding.
  std::string first = nodelist.substr(bracket + 1);
  first = first.substr(0, first.find_first_of("-,]"));
  return nodelist.substr(0, bracket) + first;
}

std::optional<DistributedEnv> distributed_env() {
  DistributedEnv e;
  if (std::getenv("WORLD_SIZE")) {
    e.source = "torchrun";
    e.world = env_int("WORLD_SIZE", 1);
    e.rank = env_int("RANK", 0);
    if (const char* a = std::getenv("MASTER_ADDR")) e.master_addr = a;
  } else if (std::getenv("SLURM_NTASKS") && std::getenv("SLURM_PROCID")) {
    e.source = "slurm";
    e.world = env_int("SLURM_NTASKS", 1);
    e.rank = env_int("SLURM_PROCID", 0);
    if (const char* a = std::getenv("MASTER_ADDR")) e.master_addr = a;
    else if (const char* nodes = std::getenv("SLURM_JOB_NODELIST") ? std::getenv("SLURM_JOB_NODELIST")
                                                                    : std::getenv("SLURM_NODELIST"))
      e.master_addr = first_slurm_host(nodes);
  } else {
    return std::nullopt;
  }
  e.master_port = env_int("MASTER_PORT", 29500);
  if (e.world < 1 || e.rank < 0 || e.rank >= e.world)
    throw Error(ErrorCode::kUsage, "rank " + std::to_string(e.rank) + " of a world of " + std::to_string(e.world) +
                                       " (from " + e.source + " variables): need 0 <= rank < world");
  if (e.master_port < 1 || e.master_port > 65535)
    throw Error(ErrorCode::kUsage, "MASTER_PORT=" + std::to_string(e.master_port) + " is no port");
  if (e.world == 1) return std::nullopt;
  return e;
}

struct GlooGroup::Impl {
  c10::intrusive_ptr<c10d::TCPStore> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
};

GlooGroup::GlooGroup(const DistributedEnv& env) : env_(env), impl_(std::make_unique<Impl>()) {
  try {
    c10d::TCPStoreOptions so;
    so.port = static_cast<std::uint16_t>(env.master_port);
    so.isServer = env.rank == 0;
    so.numWorkers = env.world;
    so.timeout = std::chrono::seconds(300);
    impl_->store = c10::make_intrusive<c10d::TCPStore>(env.master_addr, so);
    auto options = c10d::ProcessGroupGloo::Options::create();
    options->timeout = std::chrono::seconds(600);
    // The interface that reaches the master (loopback for one machine).
    options->devices.push_back(env.master_addr == "127.0.0.1" || env.master_addr == "localhost"
                                   ? c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1")
                                   : c10d::ProcessGroupGloo::createDefaultDevice());
    impl_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(impl_->store, env.rank, env.world, options);
  } catch (const std::exception& e) {
    throw Error(ErrorCode::kInput, "cannot join the training group at " + env.master_addr + ":" +
                                       std::to_string(env.master_port) + " as rank " + std::to_string(env.rank) +
                                       " of " + std::to_string(env.world) + " (" + env.source + "): " + e.what());
  }
  spdlog::info("rank {} of {} joined the Gloo group at {}:{} ({})", env.rank, env.world, env.master_addr,
               env.master_port, env.source);
}

GlooGroup::~GlooGroup() = default;

void GlooGroup::allreduce_sum(std::vector<torch::Tensor>& tensors) {
  const auto t0 = std::chrono::steady_clock::now();
  constexpr int64_t kBucketBytes = 16 << 20;
  // Buckets of float32 tensors, flattened into one buffer each.
  std::vector<std::vector<size_t>> buckets(1);
  std::vector<size_t> others;
  int64_t bytes = 0;
  for (size_t k = 0; k < tensors.size(); ++k) {
    if (tensors[k].scalar_type() != torch::kFloat32 || !tensors[k].is_contiguous()) {
      others.push_back(k);
      continue;
    }
    const int64_t b = tensors[k].numel() * 4;
    if (bytes > 0 && bytes + b > kBucketBytes) buckets.emplace_back(), bytes = 0;
    buckets.back().push_back(k), bytes += b;
  }
  std::vector<torch::Tensor> flat;
  std::vector<c10::intrusive_ptr<c10d::Work>> work;
  for (const auto& bucket : buckets) {
    if (bucket.empty()) continue;
    std::vector<torch::Tensor> parts;
    for (size_t k : bucket) parts.push_back(tensors[k].reshape({-1}));
    flat.push_back(torch::cat(parts));
    std::vector<torch::Tensor> one = {flat.back()};
    work.push_back(impl_->group->allreduce(one));
  }
  for (size_t k : others) {
    std::vector<torch::Tensor> one = {tensors[k]};
    impl_->group->allreduce(one)->wait();
  }
  size_t b = 0;
  for (const auto& bucket : buckets) {
    if (bucket.empty()) continue;
    work[b]->wait();
    int64_t at = 0;
    for (size_t k : bucket) {
      const int64_t n = tensors[k].numel();
      tensors[k].copy_(flat[b].narrow(0, at, n).view(tensors[k].sizes()));
      at += n;
    }
    ++b;
  }
  seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ++calls_;
}

void GlooGroup::barrier() { impl_->group->barrier()->wait(); }

}  // namespace reenact::training
