// Left/right label consistency of pose tracks (`reenact pose` .npz files): per file the frame pairs,
// the side jumps and depth flips (pose/sides.h), the mean limb motion as labelled and with one
// frame's labels swapped, and what reenact swapped or mirrored back (sides_swapped). Used
// for before/after tables: run it on tracks written by two builds.
//   side_bench before/walk.npz after/walk.npz ...
#include <cstdio>
#include <exception>
#include <filesystem>

#include "io/npz.h"
#include "pose/sides.h"

using namespace reenact;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: side_bench TRACK.npz...\n");
    return 2;
  }
  std::printf("| track | frame pairs | side jumps | depth flips | limb motion | swapped | frames swapped (trunk/arms/legs) | depth mirrored |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (int i = 1; i < argc; ++i) {
    try {
      const io::NpzArchive npz = io::NpzArchive::read(argv[i]);
      const std::vector<float> image = npz.get("landmarks_image").to_floats();  // [T, 33, 5]
      const std::vector<float> world = npz.get("landmarks_world").to_floats();  // [T, 33, 3]
      const std::vector<float> valid = npz.get("valid").to_floats();
      const size_t T = valid.size();
      std::vector<pose::PoseLandmarks> frames(T);
      std::vector<const pose::PoseLandmarks*> pointers(T, nullptr);
      for (size_t t = 0; t < T; ++t) {
        for (int j = 0; j < 33; ++j) {
          const float* p = image.data() + (t * 33 + j) * 5;
          frames[t].body[j].image_px = {p[0], p[1], p[2]};
          frames[t].body[j].visibility = p[3];
          frames[t].world_m[j] = {world[(t * 33 + j) * 3], world[(t * 33 + j) * 3 + 1], world[(t * 33 + j) * 3 + 2]};
        }
        if (valid[t] > 0) pointers[t] = &frames[t];
      }
      const pose::SideContinuity c = pose::side_continuity(pointers, pose::TrackerOptions{}.side_jump_margin);
      std::string swapped = "-", mirrored = "-";
      if (npz.has("sides_swapped")) {
        const std::vector<float> s = npz.get("sides_swapped").to_floats();
        int any = 0, g[3] = {0, 0, 0}, depth = 0;
        for (float v : s) {
          const unsigned b = static_cast<unsigned>(v);
          any += (b & 7u) != 0;
          for (int k = 0; k < 3; ++k) g[k] += (b >> k) & 1u;
          depth += (b >> 3) & 1u;
        }
        mirrored = std::to_string(depth);
        swapped = std::to_string(any) + " (" + std::to_string(g[0]) + "/" + std::to_string(g[1]) + "/" + std::to_string(g[2]) + ")";
      }
      std::printf("| %s | %lld | %lld | %lld | %.3f | %.3f | %s | %s |\n", argv[i], static_cast<long long>(c.pairs),
                  static_cast<long long>(c.jumps), static_cast<long long>(c.depth_flips), c.mean_motion, c.mean_mirrored,
                  swapped.c_str(), mirrored.c_str());
    } catch (const std::exception& e) {
      std::printf("| %s | error: %s | | | | | | |\n", argv[i], e.what());
    }
  }
  return 0;
}
