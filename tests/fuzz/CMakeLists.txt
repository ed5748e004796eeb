# libFuzzer targets of the parsers (tests/fuzz/README.md). Configured only with -DREENACT_FUZZ=ON
# and clang (scripts/fuzz/run.sh sets up build-fuzz/ with clang-16), where every target of the
# build is compiled with ASan + UBSan (see the top-level CMakeLists.txt).
set(REENACT_FUZZ_TARGETS bvh asf_amc deepmimic npy npz pickle dataset_yaml)
foreach(name ${REENACT_FUZZ_TARGETS})
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE reenact_io)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endforeach()
# Parsers in the torch-using stages.
add_executable(fuzz_tfjs_model fuzz_tfjs_model.cpp)
target_link_libraries(fuzz_tfjs_model PRIVATE reenact_pose)
add_executable(fuzz_config_yaml fuzz_config_yaml.cpp)
target_link_libraries(fuzz_config_yaml PRIVATE reenact_pose reenact_behavior reenact_appearance)
add_executable(fuzz_model_file fuzz_model_file.cpp)
target_link_libraries(fuzz_model_file PRIVATE reenact_behavior reenact_appearance)
foreach(name tfjs_model config_yaml model_file)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  list(APPEND REENACT_FUZZ_TARGETS ${name})
endforeach()
# The batch job list: its reader alone, without the rest of the pipeline library.
add_executable(fuzz_batch_csv fuzz_batch_csv.cpp ${CMAKE_SOURCE_DIR}/pipeline/batch/batch_jobs.cpp)
target_link_libraries(fuzz_batch_csv PRIVATE reenact_io)
target_link_options(fuzz_batch_csv PRIVATE -fsanitize=fuzzer)
list(APPEND REENACT_FUZZ_TARGETS batch_csv)
add_custom_target(fuzz_all)
foreach(name ${REENACT_FUZZ_TARGETS})
  add_dependencies(fuzz_all fuzz_${name})
endforeach()
