// Parse + forward-kinematics speed of the motion readers on real CMU files (120 fps): frames per
// second, median of repeated reads. Prints a markdown table.
//
//   build/bench/motion_parse_bench [--repeats 20]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "io/mocap/motion_file.h"

int main(int argc, char** argv) {
  using Clock = std::chrono::steady_clock;
  int repeats = 20;
  if (argc == 3 && std::string(argv[1]) == "--repeats") repeats = std::stoi(argv[2]);
  const std::string data = REENACT_DEFAULT_TEST_DATA;
  const std::vector<std::pair<std::string, std::string>> files = {
      {"CMU BVH (cgspeed, 31 joints)", data + "/cmu_mocap/bvh_cgspeed/01_01.bvh"},
      {"CMU ASF/AMC (31 bones)", data + "/cmu_mocap/asf_amc/01/01_01.amc"},
      {"Reallusion CC BVH (142 joints)", data + "/cmu_mocap/bvh_iclone_ccrig/005_02.bvh"},
      {"Bandai BVH (27 joints)", data + "/bandai_namco/dataset-1/data/dataset-1_dance-short_normal_001.bvh"}};
  std::printf("| file | frames | joints | median ms | frames/s | + map to H36M-17 ms |\n|---|---|---|---|---|---|\n");
  for (const auto& [label, path] : files) {
    std::vector<double> read_ms, map_ms;
    reenact::PoseSequence seq;
    for (int r = 0; r < repeats; ++r) {
      const auto t0 = Clock::now();
      seq = reenact::io::read_motion_file(path, {})[0];
      const auto t1 = Clock::now();
      const reenact::PoseSequence body = reenact::io::to_h36m(seq);
      const auto t2 = Clock::now();
      read_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
      map_ms.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
    }
    std::sort(read_ms.begin(), read_ms.end());
    std::sort(map_ms.begin(), map_ms.end());
    const double ms = read_ms[read_ms.size() / 2];
    std::printf("| %s | %lld | %d | %.1f | %.0f | %.2f |\n", label.c_str(), static_cast<long long>(seq.frames),
                seq.joints(), ms, seq.frames / ms * 1000.0, map_ms[map_ms.size() / 2]);
  }
  return 0;
}
