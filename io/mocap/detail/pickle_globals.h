// The only Python callables a pickle may name (GLOBAL / STACK_GLOBAL), and what REDUCE, NEWOBJ and
// BUILD do with them, re-implemented on PickleTree values: nothing is ever executed, so a pickle
// naming anything else (os.system, subprocess.Popen, ...) is refused by name.
//
// Whitelist (NumPy 2 spells numpy.core as numpy._core; Python 2 spells builtins as __builtin__):
//   numpy.core.multiarray._reconstruct, numpy.core.multiarray.scalar, numpy.core.numeric._frombuffer,
//   numpy.ndarray, numpy.dtype, _codecs.encode (latin-1 only: protocol 2's bytes),
//   builtins.{bytes, bytearray, list, tuple, set, frozenset, dict}, collections.OrderedDict.
//
// Internal to io/detail/pickle.cpp; all functions throw PickleFault on bad arguments.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "io/mocap/detail/pickle_value.h"

namespace reenact::io::detail {

// The callable `module.name` refers to, under its canonical (Python 3, numpy.core) name; nullopt
// when it is not on the whitelist.
std::optional<PyGlobal> resolve_global(const std::string& module, const std::string& name);

// REDUCE and NEWOBJ: `callable(*args)`. For the whitelisted classes cls.__new__(cls, *args)
// followed by BUILD gives the same value as cls(*args), so NEWOBJ shares this path.
NodeId call_global(PickleTree& tree, const PyGlobal& callable, const std::vector<NodeId>& args);

// BUILD: `object.__setstate__(state)` for ndarrays and dtypes (numpy's state tuples).
void build_object(PickleTree& tree, NodeId object, NodeId state);

}  // namespace reenact::io::detail
