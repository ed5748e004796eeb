add_executable(test_io video_reader_test.cpp video_writer_test.cpp bad_input_test.cpp npz_test.cpp bvh_test.cpp bvh_writer_test.cpp motion_test.cpp motion_dataset_test.cpp h36m_test.cpp asf_amc_test.cpp deepmimic_test.cpp file_lock_test.cpp)
target_link_libraries(test_io PRIVATE reenact_io reenact_test_support GTest::gtest_main ${OpenCV_LIBS})
target_compile_definitions(test_io PRIVATE REENACT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(test_io DISCOVERY_TIMEOUT 60 PROPERTIES LABELS io)

# Every committed fuzzing finding (tests/fuzz/regressions/<target>/) replayed through its fuzz
# target's code in the normal build: a regression would throw something other than reenact::Error.
file(GLOB REENACT_FUZZ_SOURCES ${CMAKE_SOURCE_DIR}/tests/fuzz/fuzz_*.cpp)
add_executable(test_fuzz_regressions fuzz_regression_test.cpp ${REENACT_FUZZ_SOURCES})
target_link_libraries(test_fuzz_regressions PRIVATE reenact_io reenact_pose reenact_behavior reenact_appearance reenact_pipeline GTest::gtest_main)
target_compile_definitions(test_fuzz_regressions PRIVATE REENACT_FUZZ_REPLAY REENACT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(test_fuzz_regressions DISCOVERY_TIMEOUT 60 PROPERTIES LABELS io)
