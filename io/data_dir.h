// Where reenact's shipped data lives — the models (behavior, appearance, the pinned pose graphs)
// and the configs — found from the running executable, so a build tree, an install prefix and an
// unpacked .deb all work wherever they are moved (nothing of the source tree is compiled in).
//
//   $REENACT_DATA_DIR, else the first `share/reenact` in the executable's folder or up to three
//   folders above it: <prefix>/bin/reenact -> <prefix>/share/reenact; build/pipeline/reenact and
//   build/tests/<stage>/test_<stage> -> build/share/reenact (links into the source tree that CMake
//   makes at configure time).
//
//   std::string m = io::data_path("models/behavior/cmu.pt");
#pragma once

#include <string>

namespace reenact::io {

// The data folder as above; when none exists, the place an install would have it
// (<executable folder>/../share/reenact), so the error of whatever is then missing names it.
std::string data_dir();

// data_dir() / relative.
std::string data_path(const std::string& relative);

}  // namespace reenact::io
