# The paper's behavior model (Blattmann et al., CVPR 2021, §4.1) with the reference code's values
# (../shared/docs/behavior-reference.md). About 11 M parameters in the cVAE and ~630 M in the flow:
# one training iteration costs ~0.7 s on 2 cores, so this config is for a big machine; the
# CPU default is configs/behavior/cpu.yaml. Every key is optional; the values are the defaults.

network:
  pose_dim: 51              # 17 joints x 3 coordinates (H36M-17), z-scored per dimension
  latent_dim: 1024          # behavior code z: also the encoder's and the decoder's LSTM hidden size,
                            # because the decoder's hidden and cell state start at z (paper §4.1)
  seq_len: 50               # frames the encoder reads; the decoder predicts as many (windows of 51)
  posture_hidden: [1024, 512, 256]   # posture model p̂ψ: MLP on μ (ReLU)
  posture_frame_embed: 128  # posture model: embedding of the one-hot frame index (50 -> 128)

objective:
  objective: full           # full (Eq. 5) | no_posture (Eq. 4, "gamma_C = 0") | cvae (Eq. 1) | cae
  rec_weight: 2.5           # weight of the reconstruction MSE (reference code)
  info_budget_nats: 100     # I_KL: the KL (nats per sequence) the dual step steers to (paper: 100)
  dual_lr: 1.0e-5           # η: step of the Lagrange multiplier, γ_KL <- max(0, γ_KL - η (I_KL - KL))
  gamma_kl_init: 0          # γ_KL at the start
  kl_weight: 1.0            # cvae only: the fixed KL weight of Eq. 1
  gamma_c: 0.01             # weight of the disentanglement term: reference code 0.01 (the paper's text says 0.1)
  posture_clamps: [0.45, 0.70]   # the term is -γ_C Σ min(L_ψ, c): no more push once ψ's MSE reaches c
  posture_steps: 5          # Adam steps of the posture model per iteration (alternating, adversarial)
  posture_lr: 1.0e-4

training:
  epochs: 50
  batch: 64
  lr: 1.0e-4                # Adam on encoder + decoder
  lr_decay_epochs: [10, 22, 35]   # lr *= lr_decay when these (0-based) epochs start
  lr_decay: 0.3
  freeze_last_epochs: 10    # the VAE stays fixed for the last epochs while the posture model trains on
  seed: 0                   # data order and noise: the same seed gives the same model

flow:
  blocks: 15                # [ActNorm, 2 affine couplings, fixed permutation] x blocks
  hidden: 2048              # width of each coupling's s/t MLP (reference: 512 -> 2048 x 3 -> 512)
  hidden_layers: 3
  epochs: 5
  batch: 64
  lr: 2.88e-5               # Adam
  beta1: 0.5
  beta2: 0.9
  seed: 0                   # permutations, data order and noise
