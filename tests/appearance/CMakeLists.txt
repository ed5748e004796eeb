# test_appearance: every unit of reenact_appearance, one binary (each torch test process costs ~0.6 s
# to start). Units add their files with their own target_sources line.
add_executable(test_appearance)
target_link_libraries(test_appearance PRIVATE reenact_appearance reenact_pose reenact_io reenact_test_support GTest::gtest_main)
target_compile_definitions(test_appearance PRIVATE REENACT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# Evaluation metrics against hand-computed values, and its error paths.
target_sources(test_appearance PRIVATE evaluation_test.cpp)
# Swaps on a real two-person dataset: pairs, frame counts, the grid.
target_sources(test_appearance PRIVATE swap_evaluation_test.cpp)
# Stickman, crops, objective, model file, options, perceptual features.
target_sources(test_appearance PRIVATE appearance_test.cpp)
# The part warp (network.warp_appearance) on hand-placed poses and real frames.
target_sources(test_appearance PRIVATE part_warp_test.cpp)
# The fused ELU + dropout of the residual blocks.
target_sources(test_appearance PRIVATE elu_dropout_test.cpp)
# The shipped model (models/appearance/default.pt).
target_sources(test_appearance PRIVATE shipped_model_test.cpp)
# Rendering at the person's size and its evaluation at native resolution (native_render.h, native_evaluation.h).
target_sources(test_appearance PRIVATE native_render_test.cpp)
gtest_discover_tests(test_appearance DISCOVERY_TIMEOUT 60 PROPERTIES LABELS appearance)
