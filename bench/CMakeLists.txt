# Benchmarks: run on demand (make bench), never under ctest. Each prints a markdown table.
add_executable(transcode_bench transcode_bench.cpp)
target_link_libraries(transcode_bench PRIVATE reenact_io)
target_compile_definitions(transcode_bench PRIVATE REENACT_DEFAULT_TEST_DATA="${REENACT_DEFAULT_TEST_DATA}")

add_executable(motion_parse_bench motion_parse_bench.cpp)
target_link_libraries(motion_parse_bench PRIVATE reenact_io)
target_compile_definitions(motion_parse_bench PRIVATE REENACT_DEFAULT_TEST_DATA="${REENACT_DEFAULT_TEST_DATA}")

add_executable(pose_model_bench pose_model_bench.cpp)
target_link_libraries(pose_model_bench PRIVATE reenact_pose nlohmann_json::nlohmann_json)
target_compile_definitions(pose_model_bench PRIVATE REENACT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

add_executable(behavior_bench behavior_bench.cpp)
target_link_libraries(behavior_bench PRIVATE reenact_behavior nlohmann_json::nlohmann_json spdlog::spdlog)
target_compile_definitions(behavior_bench PRIVATE REENACT_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  REENACT_DEFAULT_TEST_DATA="${REENACT_DEFAULT_TEST_DATA}")

add_executable(appearance_bench appearance_bench.cpp)
target_link_libraries(appearance_bench PRIVATE reenact_appearance reenact_pipeline nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})
target_compile_definitions(appearance_bench PRIVATE REENACT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

add_executable(side_bench side_bench.cpp)
target_link_libraries(side_bench PRIVATE reenact_pose)

add_executable(up_check up_check.cpp)
target_link_libraries(up_check PRIVATE reenact_pose ${OpenCV_LIBS})

add_executable(focal_check focal_check.cpp)
target_link_libraries(focal_check PRIVATE reenact_pose)

add_executable(mask_check mask_check.cpp)
target_link_libraries(mask_check PRIVATE reenact_pose ${OpenCV_LIBS})

# Rendering at the person's size (appearance/native_render.h): ms per frame at 720p and 1080p, peak RSS.
add_executable(native_render_bench native_render_bench.cpp)
target_link_libraries(native_render_bench PRIVATE reenact_appearance reenact_pipeline)
target_compile_definitions(native_render_bench PRIVATE REENACT_DEFAULT_TEST_DATA="${REENACT_DEFAULT_TEST_DATA}")

# The clean plate's never-seen region, filled by each method (pipeline/transfer/clean_plate.h).
add_executable(plate_check plate_check.cpp)
target_link_libraries(plate_check PRIVATE reenact_pipeline)
