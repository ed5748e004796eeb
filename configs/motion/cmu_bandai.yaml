# Motion dataset of the CMU and Bandai Namco clips of ../shared/data: the evaluation protocol of
# issue 5 (paper Tables 1-4 on held-out clips). Bandai Namco is CC BY-NC 4.0 (non-commercial):
# models trained on this config must not ship. configs/motion/all.yaml adds DeepMimic. Build with
#   reenact dataset build --config configs/motion/cmu_bandai.yaml -o cmu_bandai.npz
# Every key is optional except sources; the values shown are the defaults unless noted.

data_root: ../shared/data   # folder the source paths are relative to (relative to the working directory)
fps: 25                     # output rate in Hz: the paper's (Human3.6M 50 Hz subsampled by 2)
window: 51                  # frames per sample: 50 encoded + the one the decoder predicts last (paper)
stride: 10                  # frames between window starts (0.4 s): overlapping windows for small data
test_fraction: 0.2          # share of split units (subjects here) held out for evaluation
seed: 0                     # seed of the train/test split
dedupe_cmu_takes: true      # a CMU take in several conversions is kept once, from the first source below
cmu_index: cmu_mocap/index/cmu-mocap-index.csv   # CMU trial descriptions, for action labels
canonical:
  mode: canonical           # canonical: each window relative to its first frame (pelvis at the origin,
                            # floor y = 0, facing +z); absolute: world coordinates as captured (paper)
  normalize_scale: true     # scale every body to reference_stature_m (captures differ in size/units)
  reference_stature_m: 1.70

# Each source: name, path (a folder searched recursively, or a file) or manifest (a text file listing
# motion files, one per line, relative to data_root; # starts a comment), extension (.bvh .amc .txt
# .npz), match (file-name substring), licence,
# labels (cmu_index | bandai | filename), split_by (subject | clip), and reader settings:
# unit (BVH: auto | m | cm | mm | inch | cmu | metres per unit), fps (0 = the file's),
# asf / character (skeleton files), rig_mapping (a built-in table name), skip_start_frames.
sources:
  - name: cmu_asf_amc       # the original ASF/AMC: listed first so it wins the de-duplication
    path: cmu_mocap/asf_amc
    extension: .amc
    fps: 120
    licence: CMU
    labels: cmu_index
    split_by: subject
  - name: cmu_cgspeed
    path: cmu_mocap/bvh_cgspeed
    extension: .bvh
    licence: CMU
    labels: cmu_index
    split_by: subject
  - name: cmu_iclone
    path: cmu_mocap/bvh_iclone_ccrig
    extension: .bvh
    skip_start_frames: 1    # frame 0 is the T-pose iClone prepends (data README)
    licence: CMU
    labels: cmu_index
    split_by: subject
  - name: cmu_salsa
    path: cmu_mocap/bvh_salsa_60_61
    extension: .bvh
    fps: 60                 # the headers say 120; CMU lists subjects 60/61 at 60 fps (data README)
    unit: m                 # rescaled by their redistributor to ~1.2 m tall figures; scale is normalised
    licence: CMU
    labels: cmu_index
    split_by: subject
  - name: bandai_1
    path: bandai_namco/dataset-1/data
    extension: .bvh
    licence: CC BY-NC 4.0
    labels: bandai          # content id of the JSON twin -> cfg/content_label.txt
    split_by: clip          # the files do not say which of the three actors is in which clip
  - name: bandai_2
    path: bandai_namco/dataset-2_subset/data
    extension: .bvh
    licence: CC BY-NC 4.0
    labels: bandai
    split_by: clip
