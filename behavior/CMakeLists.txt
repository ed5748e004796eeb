# reenact_behavior: the behavior model of the paper (cVAE with LSTM encoder/decoder, posture model,
# information budget, normalizing flow), its training, transfer and sampling on PoseSequences, and
# the paper's evaluation. Each unit adds its files with its own target_sources line.
add_library(reenact_behavior)
target_include_directories(reenact_behavior PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(reenact_behavior
  PUBLIC reenact_io reenact_training ${TORCH_LIBRARIES}
  PRIVATE spdlog::spdlog fmt::fmt yaml-cpp)
# Options, networks, flow, model file, training (behavior/behavior_options.h, behavior_net.h, flow.h, behavior_model.h, trainer.h).
target_sources(reenact_behavior PRIVATE behavior_options.cpp behavior_net.cpp flow.cpp behavior_model.cpp
  trainer.cpp flow_trainer.cpp detail/training_state.cpp)
# Transfer, sampling, encoding on PoseSequences (behavior/reenactment.h).
target_sources(reenact_behavior PRIVATE reenactment.cpp)
# The paper's evaluation, Tables 1-4 (behavior/evaluation.h; auxiliary networks in detail/eval_nets.h).
target_sources(reenact_behavior PRIVATE evaluation.cpp evaluation_report.cpp detail/eval_nets.cpp)
target_link_libraries(reenact_behavior PRIVATE nlohmann_json::nlohmann_json)
