# Test support: data location, temp folders, ffmpeg/ffprobe fixtures and references, motion-reader checks.
add_library(reenact_test_support STATIC support/test_support.cpp support/motion_checks.cpp)
target_include_directories(reenact_test_support PUBLIC ${CMAKE_SOURCE_DIR})
target_compile_definitions(reenact_test_support PRIVATE
  REENACT_DEFAULT_TEST_DATA="${REENACT_DEFAULT_TEST_DATA}")
target_link_libraries(reenact_test_support PUBLIC reenact_io GTest::gtest nlohmann_json::nlohmann_json ${OpenCV_LIBS})
if(REENACT_SANITIZE)  # tests that time the product allow for the sanitizers' slowdown
  target_compile_definitions(reenact_test_support PUBLIC REENACT_SANITIZED=1)
endif()

add_subdirectory(io)
add_subdirectory(pose)
add_subdirectory(behavior)
add_subdirectory(appearance)
add_subdirectory(pipeline)

# A real one-node Slurm cluster on this machine (slurm-wlm and munge from scripts/setup.sh): a
# 4-task array over `reenact batch`, outputs checked against an unsharded run (~1.5 min).
add_test(NAME slurm_local_cluster COMMAND ${CMAKE_SOURCE_DIR}/scripts/slurm/test_local_cluster.sh ${CMAKE_BINARY_DIR})
set_tests_properties(slurm_local_cluster PROPERTIES LABELS slurm TIMEOUT 900 RUN_SERIAL TRUE)
