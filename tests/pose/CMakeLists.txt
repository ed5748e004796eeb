# test_pose: every unit of reenact_pose. Units add their files with their own target_sources line.
add_executable(test_pose)
target_link_libraries(test_pose PRIVATE reenact_pose reenact_io reenact_test_support GTest::gtest_main)
target_compile_definitions(test_pose PRIVATE REENACT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# Graph runner vs TF.js references in tests/pose/data (scripts/tfjs/reference.js).
target_sources(test_pose PRIVATE graph_model_test.cpp)
# Lifting against synthetic cameras with known translation and tilt.
target_sources(test_pose PRIVATE lifting_test.cpp scene_verticals_test.cpp)
# Pose maths against hand-computed values (anchors, detection, ROI, landmarks, One-Euro, H36M mapping).
target_sources(test_pose PRIVATE anchors_test.cpp detection_test.cpp roi_test.cpp landmarks_test.cpp one_euro_test.cpp h36m_from_blazepose_test.cpp)
# The whole stage on the real videos and images (slow: decodes and tracks ~2,100 frames).
target_sources(test_pose PRIVATE tracker_test.cpp)
# The whole-track left/right decision with planted swaps on a real clip (tracks 220 frames).
target_sources(test_pose PRIVATE sides_test.cpp)
gtest_discover_tests(test_pose DISCOVERY_TIMEOUT 60 PROPERTIES LABELS pose)
# The one pose track of a video (pose/video_track.h): the cache round trip, the key, the visitor.
target_sources(test_pose PRIVATE video_track_test.cpp)
