# CPU default of the behavior model: the paper's architecture and objective (configs/behavior/paper.yaml)
# at sizes that train on a 2-core machine in minutes, for datasets of a few thousand windows.
# Differences from the paper, and why:
#   latent_dim 256 (paper 1024): the LSTMs cost ~latent² per step; 1024 takes 1.2 s per training
#     iteration here (bench/behavior_bench), 256 about 1/10 of it. I_KL stays 100 nats, as in the paper.
#   posture model 256 -> 256 -> 128 (paper 1024 -> 512 -> 256): scaled with the latent.
#   lr 1e-3 with decays at 60/80 % of training (paper 1e-4, 50 epochs of Human3.6M's ~30x more
#     iterations): our datasets give ~10-40 iterations per epoch.
#   dual_lr 1e-4 (paper 1e-5): γ_KL must reach its working point within ~2-6 k iterations instead of ~100 k.
#   freeze_last_epochs 0: the frozen epochs only train the posture model further, which is not used
#     after training.
#   flow: 8 blocks of width 512 x 2 layers (~4 M parameters; the reference's 15 x 2048 x 3 is ~630 M
#     parameters, 2.5 GB of weights, for a 1024-d latent): enough for 256 dimensions and a few
#     thousand posterior samples, and trained for more epochs since there are few samples.
# Every key is documented in configs/behavior/paper.yaml.

network:
  pose_dim: 51
  latent_dim: 256
  seq_len: 50
  posture_hidden: [256, 256, 128]
  posture_frame_embed: 64

objective:
  objective: full
  rec_weight: 2.5
  info_budget_nats: 100
  dual_lr: 1.0e-4
  gamma_kl_init: 0
  kl_weight: 1.0
  gamma_c: 0.01
  posture_clamps: [0.45, 0.70]
  posture_steps: 5
  posture_lr: 1.0e-3

training:
  epochs: 100
  batch: 64
  lr: 1.0e-3
  lr_decay_epochs: [60, 80]
  lr_decay: 0.3
  freeze_last_epochs: 0
  seed: 0

flow:
  blocks: 8
  hidden: 512
  hidden_layers: 2
  epochs: 200
  batch: 64
  lr: 2.0e-4
  beta1: 0.5
  beta2: 0.9
  seed: 0
