cmake_minimum_required(VERSION 3.25)
project(reenact VERSION 0.1.0 LANGUAGES CXX)

# C++17: the OpenCV 4.6 headers warn under C++20.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(REENACT_BUILD_TESTS "Build the GoogleTest suites" ON)
option(REENACT_BUILD_BENCH "Build the benchmarks in bench/" ON)
# Fuzzing build (scripts/fuzz/run.sh, `make fuzz`): clang, everything under ASan + UBSan with
# -fno-sanitize-recover, and the libFuzzer targets of tests/fuzz/.
option(REENACT_FUZZ "Build the libFuzzer targets (clang only)" OFF)
# Sanitizer build of everything, tests included (scripts/test_asan.sh, `make test-asan`): ASan +
# UBSan, the first error ends the process. Any compiler (GCC's runtime comes with g++).
option(REENACT_SANITIZE "Build with -fsanitize=address,undefined -fno-sanitize-recover=all" OFF)

find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBAV REQUIRED IMPORTED_TARGET libavformat libavcodec libswscale libavutil)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs photo video calib3d)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Torch REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(libzip REQUIRED)
find_package(yaml-cpp REQUIRED)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(REENACT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "REENACT_FUZZ needs clang (e.g. -DCMAKE_CXX_COMPILER=clang++-16)")
  endif()
  add_compile_options(-g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all
                      -fsanitize=fuzzer-no-link)
  add_link_options(-fsanitize=address,undefined)
elseif(REENACT_SANITIZE)
  add_compile_options(-g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

# Where tests find ../shared/data unless REENACT_TEST_DATA overrides it at run time.
set(REENACT_DEFAULT_TEST_DATA "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Real test data")

add_subdirectory(io)
add_subdirectory(pose)
add_subdirectory(behavior)
add_subdirectory(appearance)
add_subdirectory(pipeline)

if(REENACT_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(REENACT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(REENACT_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
