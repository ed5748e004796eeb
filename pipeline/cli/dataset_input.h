// A motion dataset given on the command line: a built dataset (.npz from `reenact dataset build`)
// or a dataset config (.yaml), which is built on the spot (with a progress bar).
#pragma once

#include <string>

#include "io/mocap/motion_dataset.h"

namespace reenact::pipeline {

io::MotionDataset load_or_build_dataset(const std::string& path, bool quiet);

}  // namespace reenact::pipeline
