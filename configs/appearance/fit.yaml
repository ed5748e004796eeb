# The transfer's fine-tuning of the base appearance model on the target person
# (`reenact transfer --fit-appearance auto|MINUTES`, pipeline/transfer/appearance_fit.h). The
# objective (losses, KL budget) is the base model's own; this file sets what is trained and how
# long. Measured in docs/results/fit.md (held-out L1 against fit seconds on three people).

# Weights that stay as the base model has them (appearance/appearance_options.h training.frozen):
# shape = the shape encoder, appearance = the appearance encoder (its keypoint adversary then
# idles), "decoder:K" = the decoder's scales K and coarser (scale 0 = full resolution) with the
# latent heads. The decoder learns a new person's look; freezing both encoders skips their
# backward pass (and the adversary): 40 % less time per step at no worse held-out L1. Freezing the
# decoder's coarse scales as well costs held-out L1 (decoder:3 +3 %, decoder:2 +40 %).
frozen: [shape, appearance]
lr: 1.0e-3               # Adam; held (auto) or decayed linearly (minutes) to the base config's lr_end_fraction
augment_flip: false      # one person's own frames: a mirrored dress or parting is not theirs ...
augment_color: 0         # ... nor are jittered colours (both cost held-out L1 in a short fit)
seconds_per_step: 1.0    # MINUTES budgets: steps = minutes · 60 / this (a frozen step on 2 cores at 128²)

auto:                    # --fit-appearance auto (the default)
  ceiling_minutes: 2     # the fit ends by then in any case, dataset included (its anneal starts at
                         # 1 − anneal_fraction of it); fit_fast.yaml: 1.4
  transfer_minutes: 2    # `transfer` / `sample`: the fit ends early enough that the whole command —
                         # tracking, fit and the output's render — ends by then (a new person's first
                         # result in 2 min; 0 = the ceiling alone). --check-pose's re-tracking is extra.
  render_seconds_per_frame: 0.04  # the render's estimate kept after the fit, per output frame (128²
                         # network, native composite and encode of a 720p frame on 2 cores: 6.3–10.9 s
                         # for 300, the VM's speed moving; the process's start-up is in it too)
  floor_minutes: 0.5     # the fit gets at least this, however long the tracking took (a long target)
  check_every: 15        # steps between held-out L1 checks (the progress bar shows the last) ...
  check_frames: 16       # ... on this many held-out crops (about 0.5 s on 2 cores)
  patience: 3            # checks in a row without a new best start the anneal
  min_gain: 0.005        # a new best beats the old by this much (relative)
  anneal_fraction: 0.25  # the anneal (lr linear to the end fraction) is this share of the fit
