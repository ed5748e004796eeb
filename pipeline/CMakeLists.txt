# reenact_pipeline: the rooms above the stages — cli/ (the subcommands: parse, call, print),
# transfer/ (tracks with plate and camera motion, placement, backdrop, compositing, the fit),
# render/ (skeleton drawings, pose overlays, loss plots), batch/ (many jobs, Slurm), process/
# (progress bar, Ctrl-C, process settings, atomic outputs); reenact: the binary (main.cpp).
add_library(reenact_pipeline
  process/progress.cpp
  process/process_settings.cpp
  process/interrupt.cpp
  process/file_output.cpp
  render/skeleton_render.cpp
  render/body_side.cpp
  render/pose_overlay.cpp
  render/loss_plot.cpp
  transfer/camera_motion.cpp
  transfer/clean_plate.cpp
  transfer/patch_fill.cpp
  transfer/tracked_video.cpp
  transfer/reenactment_video.cpp
  transfer/backdrop.cpp
  transfer/appearance_fit.cpp
  transfer/debug_viewer.cpp
  transfer/placement.cpp
  batch/batch_jobs.cpp
  batch/batch_hash.cpp
  batch/batch_runner.cpp
  cli/info.cpp
  cli/frames.cpp
  cli/motion.cpp
  cli/bvh_options.cpp
  cli/dataset.cpp
  cli/dataset_input.cpp
  cli/pose.cpp
  cli/train.cpp
  cli/behavior.cpp
  cli/eval.cpp
  cli/appearance.cpp
  cli/train_appearance.cpp
  cli/appearance_render.cpp
  cli/transfer.cpp
  cli/batch.cpp
)
target_include_directories(reenact_pipeline PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(reenact_pipeline
  PUBLIC reenact_io reenact_pose reenact_behavior reenact_appearance reenact_training
  PRIVATE ${TORCH_LIBRARIES} CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog fmt::fmt ${CMAKE_DL_LIBS})

add_executable(reenact main.cpp)
target_link_libraries(reenact PRIVATE reenact_pipeline reenact_io CLI11::CLI11 spdlog::spdlog PkgConfig::LIBAV)
