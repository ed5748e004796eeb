// PoseSmoother: MediaPipe's PoseLandmarkFiltering on one track — One-Euro filters on the 33 image
// landmarks, the 2 aux (ROI) landmarks and the 33 world landmarks, a low-pass filter on visibility.
// The tracker runs it online (the next frame's ROI comes from the smoothed aux landmarks);
// finish_track runs it again offline on the side-corrected landmarks (pose/sides.h). reset() where
// the track is lost, as MediaPipe does.
//
//   PoseSmoother smoother(options);
//   for (FramePose& p : frames) p.found ? smoother.apply(p.raw, p.pts_s, p.landmarks) : smoother.reset();
#pragma once

#include "pose/landmarks.h"
#include "pose/one_euro.h"

namespace reenact::pose {

struct TrackerOptions;

class PoseSmoother {
 public:
  explicit PoseSmoother(const TrackerOptions& options);
  // out = in smoothed (body, aux, world and visibility); in and out may be the same object.
  void apply(const PoseLandmarks& in, double pts_s, PoseLandmarks& out);
  void reset();

 private:
  LandmarkSmoother body_, aux_, world_;
  VisibilitySmoother visibility_;
};

}  // namespace reenact::pose
