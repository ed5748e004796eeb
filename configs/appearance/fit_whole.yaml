# The fit as it was before configs/appearance/fit.yaml (issue #33): the whole network trained with
# the base model's own schedule — lr 5e-4, flips and colour jitter — for `--fit-appearance 10`'s
# 240 steps (2.5 s per step assumed). Kept to compare against (docs/results/fit.md) and for a user
# who wants it: `reenact transfer … --fit-appearance 10 --fit-config configs/appearance/fit_whole.yaml`.
# Fields: see fit.yaml.
frozen: []
lr: 5.0e-4
augment_flip: true
augment_color: 0.05
seconds_per_step: 2.5
