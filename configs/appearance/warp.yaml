# An experiment against failed identity swaps (README, "Identity swaps"): cpu.yaml plus the part
# warp (network.warp_appearance; appearance/part_warp.h; configs/appearance/paper.yaml documents
# every key). Trained on five people with cpu.yaml, the model told them apart by their stickmen and
# kept their looks in its weights, so a swap (look of A, poses of B) wore B's clothes; augmenting
# hues and a look term on swapped renders did not change that. Here the shape encoder also gets
# the appearance image carried part by part (limb segments, torso, head) onto the target pose:
# 4 more input channels (RGB + coverage) at full resolution, where the U-Net's skips can copy
# colours from them, for anyone, instead of recalling a person from the stickman.
# Cost: the warp is drawn on the CPU with the batch (~1 ms per 128² crop); the network differs by
# the shape encoder's first convolution only.
# The shipped model (models/appearance/default.pt) is this config on the aerobics clip, 60 min from
# scratch (README, "Shipped model"): better than cpu.yaml's on every held-out measure; trained on one
# person, it still renders her for any appearance crop (only a multi-person model takes new looks).
# Everything else is cpu.yaml's.

stickman:
  channels: 3          # 3: right limbs, left limbs, filled torso (head lines at half intensity); 4: head apart
  line_width_px: 3     # line width at 128 px, scaled with the resolution (official: 3 px at 128)

network:
  resolution: 128      # crop side, px (a power of two); the person dataset must be built with --size equal to it
  min_resolution: 4    # coarsest scale: scales = log2(128 / 4) + 1 = 6
  base_channels: 32    # channels at full resolution, doubled per scale ...
  max_channels: 128    # ... up to this
  blocks_per_scale: 2  # residual blocks per scale in the shape encoder, appearance encoder and decoder
  latent_scales: 2     # Gaussian posteriors at the 2 coarsest scales (128 x 4 x 4 and 128 x 8 x 8)
  dropout: 0.05        # in the residual blocks, training only
  appearance_branch: true  # false = the plain stickman -> image U-Net (the baseline of the evaluation)
  alpha: true          # also predict an alpha mask (beyond the paper: the compositor needs it)
  warp_appearance: true   # the shape input also carries the appearance warped part by part onto the pose (appearance/part_warp.h)

objective:
  l1_weight: 1.0       # mean |composite - truth| over RGB in [0, 1] (the official loss has L1 on the input as VGG layer 0)
  perceptual: blazepose             # none | blazepose | random_conv
  perceptual_model: blazepose-heavy # graph stem in models/human-models/models
  perceptual_layers:                # node names: the 1/2, 1/4 and 1/8 scale features of BlazePose-heavy
    - StatefulPartitionedCall/model/re_lu/Relu6
    - StatefulPartitionedCall/model/add_2/add
    - StatefulPartitionedCall/model/add_5/add
  perceptual_weights: [1.0, 1.0, 1.0]  # one per layer (official: 1 for every VGG layer)
  alpha_weight: 1.0      # binary cross-entropy of alpha against the person mask
  info_budget_nats: 1000 # I_KL per sample (official)
  dual_lr: 1.0e-5        # η of γ <- max(0, γ + η (KL - I_KL)) (official)
  gamma_kl_init: 0.0
  kl_start_step: 4       # the KL term is on after this many steps (official: 4 batches)
  regressor_weight: 4.0  # - w · min(L_reg, clamp) (official: 4)
  regressor_clamp: 0.02  # (official: 1.2; see the top)
  regressor_steps: 5     # the regressor's own Adam steps per iteration (official: 5)
  regressor_lr: 1.0e-3   # (official)
  look_weight: 0         # the look term on swapped renders (appearance/look_loss.h; look.yaml turns it on)
  look_pairs: 4          # codes per batch also decoded with another person's stickman (when look_weight > 0)

training:
  steps: 2000            # ~60 min on 2 cores (bench/appearance_bench)
  batch: 8
  lr: 5.0e-4             # Adam (official), decayed linearly ...
  beta1: 0.5
  beta2: 0.9
  lr_end_fraction: 0.1   # ... to this fraction of lr at the last step (official: 0)
  augment_flip: true     # mirror pairs (joints relabelled), not in the official code
  augment_color: 0.05    # ± brightness/contrast jitter shared by a pair (0 = none)
  augment_hue: 0         # share of pairs with both hues turned by one random angle (0 = none; hue_stretch.yaml)
  augment_stretch: 0     # most by which each frame's width and height are scaled, apart (0 = none; hue_stretch.yaml)
  memory_format: auto   # activations' layout in training: nchw, channels_last, auto (channels_last on AVX-512 CPUs: faster there)
  checkpoint_every: 100  # steps between checkpoints (<out>.ckpt)
  grid_every: 100       # steps between preview grids (<out stem>.grid.png)
  eval_every: 100       # steps between held-out L1 evaluations (logged in the CSV)
  seed: 0
