# Pose stage settings for `reenact pose --config configs/pose/default.yaml`. These are the built-in
# defaults (MediaPipe Pose's own graph settings); every key is optional, unknown keys are errors.
# Command-line flags (--no-smoothing, --tiles, --fov, ...) override the file.

tracker:
  min_detection_score: 0.5   # detector probability that starts a track (MediaPipe: 0.5)
  min_pose_score: 0.5        # landmark model's pose flag that keeps it (MediaPipe: 0.5)
  refine_with_heatmap: true  # RefineLandmarksFromHeatmap (moves points by 0.5-1.2 % of the ROI)
  segmentation: true         # person mask (needed by --overlay)
  tile_px: 0                 # > 0: detect on tiles of this size when the whole frame finds nobody
  keep_sides: true           # decide left/right over the whole track: undo the landmark model's label
                             # swaps (they break the limbs' continuity; true turns do not)
  side_override_cost: 0.02   # cost of overriding the model's labels on one frame, in torso lengths of
                             # limb motion: higher trusts the model more (> 0)
  side_jump_margin: 0.1      # side-jump metric in --json: a frame pair counts when mirroring one frame
                             # makes the limbs more continuous by this many torso lengths (>= 0)

smoothing:                   # One-Euro filters (Casiez et al.); MediaPipe's PoseLandmarkFiltering
  enabled: true
  landmarks:                 # the 33 image landmarks; speed scaled by the person's size in pixels
    min_cutoff_hz: 0.05      # cutoff at rest: lower = smoother, more lag
    beta: 80                 # speed gain: higher = less lag in fast motion
    derivative_cutoff_hz: 1.0
  aux:                       # the 2 tracking landmarks (next frame's crop)
    min_cutoff_hz: 0.01
    beta: 10
    derivative_cutoff_hz: 1.0
  world:                     # the 33 world landmarks, metres (no value scaling)
    min_cutoff_hz: 0.1
    beta: 40
    derivative_cutoff_hz: 1.0

lifting:
  focal_px: 0                # camera focal length in pixels; 0 = estimated (below), else from horizontal_fov_deg
  estimate_focal: true       # focal length from the container's metadata, else from the floor the feet
                             # walk on (needs a camera looking down at a walk towards or away from it;
                             # reported as focal_source in --json); false = horizontal_fov_deg as given
  horizontal_fov_deg: 60     # lens assumed where nothing estimates it: a common phone / webcam field of view
  scene_verticals: true      # where the feet do not measure the floor, "up" from the scene's vertical edges
                             # (walls, pillars, door frames) rather than the person's trunk (reported as
                             # up.source "verticals" / "feet+verticals" in --json); false = the trunk
