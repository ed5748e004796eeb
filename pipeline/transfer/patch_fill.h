// Exemplar fill of a region no frame shows: every pixel of it is rebuilt from patches of the same
// image around it, found by PatchMatch (Barnes et al., SIGGRAPH 2009) and blended by Wexler,
// Shechtman and Irani's ("Space-Time Completion of Video", PAMI 2007) coarse-to-fine EM: at each
// level of a pyramid, each patch touching the region takes its nearest known patch, each unknown
// pixel becomes the weighted mean of what the patches over it say, and that repeats; the result
// seeds the next finer level. A pillar's edge, a brick course or a floor's stripe that runs up to
// the region runs on through it with the texture around it, where a smooth or frequency-based fill
// leaves a pale, blocky column (the dumbbell room's standing man: docs/results/native.md).
//
//   cv::Mat filled = patch_fill(plate, region, exclude, {});  // plate's unknown pixels pre-filled
#pragma once

#include <cstdint>

#include <opencv2/core/mat.hpp>

namespace reenact::pipeline {

struct PatchFillOptions {
  int patch = 7;              // patch side, px (odd)
  int search_margin = 0;      // known pixels this far from the region's box are sources; 0 = the box's longer side
  int coarse_px = 32;         // pyramid: levels until the region is at most ~this many px from its edge
                              // (a coarser start loses the structure: a 7-px pillar at 1/16 is no patch)
  int iterations = 4;         // PatchMatch passes per EM step
  int em_steps_fine = 2;      // EM steps at the finest level; one more per coarser level
  bool peel = true;           // the coarsest level's first guess peeled from the edge inwards; false = bgr's own
                              // (from a smooth guess the EM matches smooth patches: a pale figure)
  int peel_px = 6000;         // ... and at most this many of its pixels (the peel's cost: pixels x sources)
  int peel_sources = 12000;   // the peel's candidate sources at most (on a grid; the EM then searches all)
  bool final_copy = true;     // the finest level ends with each pixel the centre of its patch's match (sharp)
                              // instead of the patches' weighted mean (a blur where they disagree)
  double colour_margin = 10;  // sources only with a patch mean within the 2nd-98th percentile of the colours
                              // around the region, widened by this (grey levels); < 0 = any source
  uint32_t seed = 7;          // the random search's seed (the fill is deterministic)
  void validate() const;      // Error(kConfig)
};

// bgr: CV_8UC3, its `region` pixels holding a first guess (e.g. a push-pull fill: the coarsest
// level starts from it); region: CV_8U, non-zero = to fill; exclude: CV_8U or empty, non-zero =
// not a source (pixels that are themselves guessed). -> bgr with `region` rebuilt; every other
// pixel unchanged. An empty region returns a copy; no known source patch returns the copy as well.
cv::Mat patch_fill(const cv::Mat& bgr, const cv::Mat& region, const cv::Mat& exclude, const PatchFillOptions& options);

}  // namespace reenact::pipeline
