# reenact_pipeline: the CLI subcommands, progress bar and process settings; reenact: the binary.
add_library(reenact_pipeline
  progress.cpp
  process_settings.cpp
  skeleton_render.cpp
  body_side.cpp
  cli/info.cpp
  cli/frames.cpp
  cli/motion.cpp
  cli/bvh_options.cpp
  cli/dataset.cpp
  cli/pose.cpp
  pose_overlay.cpp
  file_output.cpp
  loss_plot.cpp
  dataset_input.cpp
  cli/train.cpp
  cli/behavior.cpp
  cli/eval.cpp
  cli/appearance.cpp
  cli/train_appearance.cpp
  cli/appearance_render.cpp
  clean_plate.cpp
  camera_motion.cpp
  interrupt.cpp
  transfer/tracked_video.cpp
  transfer/reenactment_video.cpp
  transfer/backdrop.cpp
  transfer/appearance_fit.cpp
  transfer/debug_viewer.cpp
  cli/transfer.cpp
  batch/batch_jobs.cpp batch/batch_hash.cpp
  batch/batch_runner.cpp
  cli/batch.cpp
  distributed.cpp
)
target_include_directories(reenact_pipeline PUBLIC ${CMAKE_SOURCE_DIR})
# c10d's Gloo process group: its code is in Debian's libtorch, its headers need libgloo-dev.
find_path(GLOO_INCLUDE_DIR gloo/algorithm.h REQUIRED)
set_source_files_properties(distributed.cpp PROPERTIES COMPILE_DEFINITIONS USE_C10D_GLOO)
target_link_libraries(reenact_pipeline
  PUBLIC reenact_io reenact_pose reenact_behavior reenact_appearance
  PRIVATE ${TORCH_LIBRARIES} CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog fmt::fmt ${CMAKE_DL_LIBS})

add_executable(reenact main.cpp)
target_link_libraries(reenact PRIVATE reenact_pipeline reenact_io CLI11::CLI11 spdlog::spdlog PkgConfig::LIBAV)
