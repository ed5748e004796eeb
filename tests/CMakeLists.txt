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

# The installed tree works away from the source tree (tests/install/test_install.sh, ~1 min).
add_test(NAME install_demo_transfer COMMAND ${CMAKE_SOURCE_DIR}/tests/install/test_install.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(install_demo_transfer PROPERTIES LABELS install TIMEOUT 600 SKIP_RETURN_CODE 77)
# Every file of tests/data/manifest.tsv is in the test data with its sha256 (the data in use:
# $REENACT_TEST_DATA, else ../shared/data), and the check catches a changed and a missing file.
add_test(NAME test_data_manifest COMMAND sh -c "exec '${CMAKE_SOURCE_DIR}/tests/data/test_manifest.sh' '${CMAKE_SOURCE_DIR}' \"\${REENACT_TEST_DATA:-${REENACT_DEFAULT_TEST_DATA}}\"")
set_tests_properties(test_data_manifest PROPERTIES LABELS docs)
# docs/cli.md is what `reenact … --help` prints; docs/results/appearance-tables.md is what
# scripts/appearance/eval_table.py makes of the committed JSON (REENACT_UPDATE_DOCS=1 rewrites both).
add_test(NAME docs_generated_current COMMAND ${CMAKE_SOURCE_DIR}/scripts/docs/generate.sh --check $<TARGET_FILE:reenact>)
set_tests_properties(docs_generated_current PROPERTIES LABELS docs)
# The layout rules on the source tree (tests/layout/check_layout.py): one namespace per folder,
# includes in one direction, no pose tracker outside pose/ (one track for every stage).
add_test(NAME source_layout COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tests/layout/check_layout.py ${CMAKE_SOURCE_DIR})
set_tests_properties(source_layout PROPERTIES LABELS docs)
