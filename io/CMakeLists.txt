# reenact_io: the project's vocabulary (core/: Error, Skeleton, PoseSequence and motion maths),
# files on disk (npz, atomic writes, locks, the cache, the data folder, YAML configs), video
# decode/encode on FFmpeg's libav* (video/), motion-capture readers and datasets (mocap/).
add_library(reenact_io
  core/error.cpp
  core/skeleton.cpp
  core/pose_sequence.cpp
  core/motion.cpp
  atomic_file.cpp
  cache.cpp
  config_reader.cpp
  data_dir.cpp
  file_lock.cpp
  npz.cpp
  video/video_info.cpp
  video/video_reader.cpp
  video/video_writer.cpp
  video/detail/av_util.cpp
  mocap/bvh.cpp
  mocap/bvh_writer.cpp
  mocap/rig_mapping.cpp
  mocap/asf_amc.cpp
  mocap/detail/asf_parser.cpp
  mocap/deepmimic.cpp
  mocap/motion_file.cpp
  mocap/motion_dataset.cpp
  mocap/motion_dataset_options.cpp
  mocap/h36m.cpp
  mocap/detail/pickle.cpp
  mocap/detail/pickle_globals.cpp
  mocap/detail/pickle_value.cpp
)
target_include_directories(reenact_io PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(reenact_io
  PUBLIC ${OpenCV_LIBS} Eigen3::Eigen yaml-cpp
  PRIVATE PkgConfig::LIBAV spdlog::spdlog fmt::fmt libzip::zip nlohmann_json::nlohmann_json)
