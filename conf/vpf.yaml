# VPF configuration, shared by vpf-record, vpf-train, vpf-eval and vpf-run, so one set of
# overrides means the same thing to every stage. Paper defaults unless noted.
defaults:
  - path: path1
  - scene: auto
  - camera: cpu
  - policy: default
  - _self_
  # After _self_, so that a preset may also set flight.expert_max_turn (declared below).
  - augment: paper          # training-data recipe: paper (±1 m, ±0.1 rad jitter) | wide (±0.3 rad)
                            # | wide_smooth (±0.3 rad, and an expert that rounds corners; our best)

seed: 0                     # every random draw (jitter, init, shuffling) derives from this

flight:
  step: 0.2                 # metres per step along the heading (paper: 0.2)
  capture_radius: 0.5       # metres: a waypoint this close counts as reached (see vpf_data/flight.py)
  expert_max_turn: null     # rad per step the recording expert may turn; null = instant turns (paper).
                            # A limit makes the expert round its corners over several steps, so
                            # the data holds mid-turn poses with large labels (see BENCHMARKS.md)

# jitter: {position, heading} comes from the augment group (conf/augment/); jitter.heading=0.2
# still overrides one field.

dataset:
  repo_id: null             # null = vpf/<path>-<scene>-<camera>-<config hash>
  root: null                # null = LeRobot's home ($HF_LEROBOT_HOME/<repo_id>)
  n_augmented: 16           # jittered copies in the `train` split (paper: 16)
  n_test: 4                 # fresh jittered copies, other seeds, in the `test` split (paper: 4)
  fps: 10                   # frame rate stored in the dataset (0.2 m steps -> 2 m/s)
  video: true               # true: frames as video (AV1 via PyAV); false: lossless PNG frames
  vcodec: libsvtav1         # LeRobot's encoder choice when video=true (libsvtav1, h264, hevc)
  workers: 1                # rendering processes (each with its own renderer); 2 uses both cores
  overwrite: false          # replace an existing dataset at root (only once the new one is complete)

train:
  epochs: 100               # paper: 100
  batch_size: 64            # paper: 64
  lr: 1.0e-4                # Adam (paper: 1e-4)
  lr_step_epochs: 25        # lr halves every this many epochs (paper: 25)
  lr_gamma: 0.5
  device: auto              # auto = cuda when present, else cpu
  feature_cache: true       # cache frozen-backbone features on disk (ignored when not frozen)
  cache_dir: null           # null = ~/.cache/vpf/features
  feature_dtype: auto       # auto = bf16 on CPUs with AMX/AVX512-bf16 and on CUDA, else fp32
  num_workers: 0            # decode workers for the uncached path
  output_dir: null          # null = the run directory; the checkpoint lands in <dir>/checkpoint
  resume: true              # continue from <output_dir>/checkpoint/training_state.pt if it exists
  train_episodes: null      # train on the first N train-split copies only (paper's Figure 4); null = all

eval:
  policy_path: null         # checkpoint dir (pretrained_model); null = vpf-run's own
  start_offset: [0.0, 0.0]  # metres (along, lateral) from the first waypoint
  start_heading_offset: 0.0 # rad added to the start heading
  max_turn: null            # rad per step; null = unlimited (paper)
  budget_factor: 3.0        # step budget = factor * path length / step
  lost_distance: 10.0       # metres of cross-track beyond which the drone counts as lost
  seeds: [0]                # one rollout per seed (seed offsets the start when start_jitter > 0)
  start_jitter: [0.0, 0.0]  # U[-a, a] metres lateral and U[-b, b] rad heading, per seed
  rerun:
    save: true              # write rollout_<n>.rrd in the run directory
    spawn: false            # also stream to a live viewer
    serve: false            # also serve over gRPC for a remote viewer

hydra:
  run:
    dir: outputs/${hydra:job.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${hydra:job.name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra:job.num}_${path.name}
  job:
    chdir: false
