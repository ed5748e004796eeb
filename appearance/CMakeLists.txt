# reenact_appearance: the shape/appearance renderer (variational U-Net on stickmen), its person
# datasets from video, training, rendering and evaluation. Links io and pose only.
add_library(reenact_appearance)
target_include_directories(reenact_appearance PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(reenact_appearance
  PUBLIC reenact_io reenact_pose reenact_training ${TORCH_LIBRARIES} ${OpenCV_LIBS} Eigen3::Eigen
  PRIVATE spdlog::spdlog fmt::fmt yaml-cpp)
# Options, stickman, part warp, crops, person datasets (appearance_options.h, stickman.h, part_warp.h,
# person_crop.h, person_dataset.h).
target_sources(reenact_appearance PRIVATE appearance_options.cpp stickman.cpp part_warp.cpp person_crop.cpp person_dataset.cpp)
# Networks, perceptual and look losses, model file, training (vunet.h, perceptual_loss.h, look_loss.h,
# appearance_model.h, trainer.h).
target_sources(reenact_appearance PRIVATE vunet.cpp perceptual_loss.cpp look_loss.cpp appearance_model.cpp trainer.cpp detail/batch.cpp detail/elu_dropout.cpp renderer.cpp)
# Held-out evaluation (evaluation.h): the metrics, the baselines, MoveNet pose consistency.
target_sources(reenact_appearance PRIVATE evaluation.cpp evaluation_metrics.cpp)
# At the person's size (native_render.h) and judged there (native_evaluation.h).
target_sources(reenact_appearance PRIVATE native_render.cpp native_evaluation.cpp)
# Swaps (evaluation.h evaluate_swaps): the appearance of one person in the poses of another.
target_sources(reenact_appearance PRIVATE swap_evaluation.cpp)
