# Evaluation run "full" with gamma_c 0.1, the paper text's value (the reference code, and
# eval/full.yaml, use 0.01): configs/behavior/cpu.yaml with objective 'full' and 60 epochs (decays at 60/80 % of them), trained on configs/motion/cmu_bandai.yaml's
# training split (~42 iterations per epoch, 2.5 k in all) and scored on its held-out split with
#   reenact eval behavior --model full.pt --data cmu_bandai.npz
# Differs from eval/full.yaml only in objective.gamma_c. Keys: configs/behavior/paper.yaml.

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
  gamma_c: 0.1
  posture_clamps: [0.45, 0.70]
  posture_steps: 5
  posture_lr: 1.0e-3

training:
  epochs: 60
  batch: 64
  lr: 1.0e-3
  lr_decay_epochs: [36, 48]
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
