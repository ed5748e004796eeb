# One binary for the behavior stage: each torch test process costs ~0.6 s to start.
add_executable(test_behavior behavior_model_test.cpp training_test.cpp evaluation_test.cpp shipped_model_test.cpp)
target_link_libraries(test_behavior PRIVATE reenact_behavior reenact_io reenact_test_support GTest::gtest_main)
target_compile_definitions(test_behavior PRIVATE REENACT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(test_behavior DISCOVERY_TIMEOUT 60 PROPERTIES LABELS behavior)
