# reenact_io: shared vocabulary (Error, Skeleton, PoseSequence), video decode/encode on FFmpeg's
# libav*, numpy .npz files, motion-capture readers.
add_library(reenact_io
  error.cpp
  atomic_file.cpp
  data_dir.cpp
  file_lock.cpp
  cache.cpp
  video_info.cpp
  video_reader.cpp
  video_writer.cpp
  detail/av_util.cpp
  skeleton.cpp
  pose_sequence.cpp
  npz.cpp
  bvh.cpp
  bvh_writer.cpp
  rig_mapping.cpp
  asf_amc.cpp
  detail/asf_parser.cpp
  deepmimic.cpp
  motion.cpp
  motion_file.cpp
  config_reader.cpp
  motion_dataset.cpp
  motion_dataset_options.cpp
  h36m.cpp
  detail/pickle.cpp
  detail/pickle_globals.cpp
  detail/pickle_value.cpp
)
target_include_directories(reenact_io PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(reenact_io
  PUBLIC ${OpenCV_LIBS} Eigen3::Eigen yaml-cpp
  PRIVATE PkgConfig::LIBAV spdlog::spdlog fmt::fmt libzip::zip nlohmann_json::nlohmann_json)
