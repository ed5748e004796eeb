# reenact_training: the training infrastructure the model stages share, on torch — data-parallel
# training (data_parallel.h, as the trainers see it; distributed.h, c10d's TCPStore + Gloo process
# group that sums across processes) and the allocation cap while a model file's networks are built.
add_library(reenact_training distributed.cpp)
target_include_directories(reenact_training PUBLIC ${CMAKE_SOURCE_DIR})
# c10d's Gloo process group: its code is in Debian's libtorch, its headers need libgloo-dev.
find_path(GLOO_INCLUDE_DIR gloo/algorithm.h REQUIRED)
target_compile_definitions(reenact_training PRIVATE USE_C10D_GLOO)
target_link_libraries(reenact_training PUBLIC reenact_io ${TORCH_LIBRARIES} PRIVATE spdlog::spdlog fmt::fmt)
