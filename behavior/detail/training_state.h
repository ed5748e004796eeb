// Checkpoints of a training run: the model file's entries plus the optimisers' state and the
// epoch history, in one archive written atomically. Resuming checks that the checkpoint was made
// by the same kind of run with the same options, so a changed config never continues silently.
#pragma once

#include <torch/optim/optimizer.h>

#include <string>
#include <utility>
#include <vector>

#include "behavior/behavior_model.h"
#include "behavior/trainer.h"
#include "io/mocap/motion_dataset.h"

namespace reenact::behavior::detail {

struct TrainingState {
  std::string kind;  // "behavior" or "flow"
  BehaviorModel* model;
  std::vector<std::pair<std::string, torch::optim::Optimizer*>> optimizers;
  std::vector<EpochRecord>* history;
};

void save_training_state(const std::string& path, const TrainingState& state);
// Fills `state` from `path`; its model's options must equal those in the file (Error kConfig).
void load_training_state(const std::string& path, TrainingState& state);

// The canonical-frame options the dataset was built with (from its stored config text).
CanonicalOptions dataset_canonical_options(const io::MotionDataset& data);

}  // namespace reenact::behavior::detail
