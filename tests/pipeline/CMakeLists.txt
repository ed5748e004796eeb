add_executable(test_pipeline cli_test.cpp batch_cli_test.cpp distributed_train_test.cpp bvh_export_test.cpp motion_cli_test.cpp pose_cli_test.cpp skeleton_render_test.cpp behavior_cli_test.cpp
  appearance_cli_test.cpp clean_plate_test.cpp camera_motion_test.cpp transfer_cli_test.cpp bad_input_matrix_test.cpp
  json_output_test.cpp signals_test.cpp cache_concurrency_test.cpp placement_test.cpp placement_cli_test.cpp patch_fill_test.cpp)
target_link_libraries(test_pipeline PRIVATE reenact_pipeline reenact_io reenact_test_support GTest::gtest_main)
target_compile_definitions(test_pipeline PRIVATE REENACT_BINARY="$<TARGET_FILE:reenact>" REENACT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(test_pipeline reenact)
gtest_discover_tests(test_pipeline DISCOVERY_TIMEOUT 60 PROPERTIES LABELS pipeline)
