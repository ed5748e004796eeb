# libFuzzer targets of the parsers (tests/fuzz/README.md). Configured only with -DREENACT_FUZZ=ON
# and clang (scripts/fuzz/run.sh sets up build-fuzz/ with clang-16), where every target of the
# build is compiled with ASan + UBSan (see the top-level CMakeLists.txt).
set(REENACT_FUZZ_TARGETS bvh asf_amc deepmimic npy npz pickle dataset_yaml)
foreach(name ${REENACT_FUZZ_TARGETS})
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE reenact_io)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endforeach()
add_custom_target(fuzz_all)
foreach(name ${REENACT_FUZZ_TARGETS})
  add_dependencies(fuzz_all fuzz_${name})
endforeach()
