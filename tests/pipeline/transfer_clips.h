// Short real clips for the end-to-end transfer tests (2.6 s of the dumbbell video as the source,
// 2 s of the aerobics video as the target, both at 240 px high), made once per test from
// ../shared/data, with a cache folder of their own; and a tiny appearance model (32², a few
// channels) that a transfer can fine-tune in seconds (`--base-appearance-model`).
#pragma once

#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "tests/support/test_support.h"

namespace reenact::test {

struct Clips {
  TempDir dir;
  std::string source = dir.file("dumbbell.mp4"), target = dir.file("aerobics.mp4"), cache = dir.file("cache");
  Clips() {
    ffmpeg("-i " + shell_quote(data_file("videos/sports2d_demo5_dumbbell_lateral_raise.mp4")) +
           " -t 2.6 -vf scale=-2:240 -c:v libx264 -crf 18 " + shell_quote(source));
    ffmpeg("-ss 1 -i " + shell_quote(data_file("videos/romp_sample_video2_aerobics.mp4")) +
           " -t 2 -vf scale=-2:240 -c:v libx264 -crf 18 " + shell_quote(target));
  }
  // `reenact -q --threads 1 ARGS` with this cache.
  std::string command(const std::string& args) const {
    return "XDG_CACHE_HOME=" + shell_quote(cache) + " " + shell_quote(REENACT_BINARY) + " -q --threads 1 " + args;
  }
  CommandResult run(const std::string& args) const { return run_command(command(args)); }

  // A 32² appearance model trained for two steps on the target: a fit from it takes seconds.
  std::string tiny_model() const {
    const std::string config = dir.file("tiny.yaml"), data = dir.file("tiny_data.npz"), model = dir.file("tiny.pt");
    std::ofstream(config) << "network: {resolution: 32, base_channels: 8, max_channels: 16, blocks_per_scale: 1}\n"
                             "objective: {perceptual: none}\ntraining: {steps: 2, batch: 4}\n";
    const auto d = run("appearance dataset " + shell_quote(target) + " --size 32 -o " + shell_quote(data));
    EXPECT_EQ(d.exit_code, 0) << d.err;
    const auto t = run("train appearance --data " + shell_quote(data) + " --config " + shell_quote(config) + " -o " +
                       shell_quote(model));
    EXPECT_EQ(t.exit_code, 0) << t.err;
    return model;
  }
};

}  // namespace reenact::test
