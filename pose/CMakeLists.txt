# reenact_pose: TF.js graph-model runner on ATen, person detector, landmark model, tracking,
# smoothing, H36M-17 mapping, lifting. Each unit adds its files with its own target_sources line.
add_library(reenact_pose)
target_include_directories(reenact_pose PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(reenact_pose
  PUBLIC reenact_io ${TORCH_LIBRARIES}
  PRIVATE nlohmann_json::nlohmann_json spdlog::spdlog fmt::fmt)  # the one spdlog registry of the program (a header-only copy logged to stdout)
# Graph runner (pose/graph_model.h; torch entry pose/detail/graph_model_torch.h; ops in pose/detail/).
target_sources(reenact_pose PRIVATE
  graph_model.cpp
  detail/graph_attr.cpp
  detail/graph_weights.cpp
  detail/graph_model_load.cpp
  detail/graph_plan.cpp
  detail/graph_ops.cpp
  detail/graph_ops_conv.cpp
  detail/graph_ops_tensor.cpp
  detail/graph_ops_control.cpp)
# Pure maths of the pose stage: anchors, detection decode/NMS/letterbox, ROI and crop, landmark decode, One-Euro, H36M mapping.
target_sources(reenact_pose PRIVATE anchors.cpp detection.cpp roi.cpp landmarks.cpp one_euro.cpp h36m_from_blazepose.cpp)
# Lifting, models, tracker, smoothing, the side decision, whole-video track (pose/lifting.h, pose_models.h,
# tracker.h, pose_smoother.h, sides.h, pose_track.h).
target_sources(reenact_pose PRIVATE lifting.cpp scene_verticals.cpp pose_models.cpp tracker.cpp pose_smoother.cpp sides.cpp pose_track.cpp pose_config.cpp video_track.cpp)
# Person matte from the RVM model (pose/matting.h).
target_sources(reenact_pose PRIVATE matting.cpp)
