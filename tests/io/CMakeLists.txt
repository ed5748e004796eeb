add_executable(test_io video_reader_test.cpp video_writer_test.cpp bad_input_test.cpp npz_test.cpp bvh_test.cpp bvh_writer_test.cpp motion_test.cpp motion_dataset_test.cpp h36m_test.cpp asf_amc_test.cpp deepmimic_test.cpp)
target_link_libraries(test_io PRIVATE reenact_io reenact_test_support GTest::gtest_main ${OpenCV_LIBS})
target_compile_definitions(test_io PRIVATE REENACT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(test_io DISCOVERY_TIMEOUT 60 PROPERTIES LABELS io)
