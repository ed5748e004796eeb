// parse_pickle: a safe reader of Python pickles as numpy and pickle.dump write them (the payload of
// a '|O' .npy entry, e.g. VideoPose3D's data_3d_h36m.npz), producing a PickleTree of plain values
// (io/mocap/detail/pickle_value.h): None, bool, int, float, str, bytes, list, tuple, dict, numpy dtype
// and ndarray {dtype.str, shape, raw bytes or object elements}.
//
// Safe: nothing is executed. GLOBAL / STACK_GLOBAL resolve only to the whitelist in
// io/mocap/detail/pickle_globals.h, whose REDUCE / BUILD semantics are re-implemented here; any other
// global (os.system, ...) is Error(kInput) naming it. Every read is bounds-checked and nothing
// recurses, so truncated, malformed or hostile input is Error(kInput), never a crash.
//
// Opcodes: the binary ones of protocols 1-5 — PROTO FRAME STOP MARK POP POP_MARK DUP, NONE NEWTRUE
// NEWFALSE BININT BININT1 BININT2 LONG1 LONG4 BINFLOAT, BINUNICODE SHORT_BINUNICODE BINUNICODE8,
// BINBYTES SHORT_BINBYTES BINBYTES8 BYTEARRAY8, BINSTRING SHORT_BINSTRING, EMPTY_TUPLE TUPLE
// TUPLE1-3, EMPTY_LIST LIST APPEND APPENDS, EMPTY_DICT DICT SETITEM SETITEMS, EMPTY_SET ADDITEMS
// FROZENSET, BINPUT LONG_BINPUT BINGET LONG_BINGET MEMOIZE, GLOBAL STACK_GLOBAL REDUCE BUILD NEWOBJ.
// Not supported (Error naming the opcode): protocol 0's text opcodes, persistent ids, extension
// registry codes, INST/OBJ/NEWOBJ_EX and out-of-band buffers.
//
// Integers must fit int64; ints beyond are Error(kInput).
//
//   PickleTree tree = parse_pickle(npy.data, "data_3d_h36m.npz:positions_3d");
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "io/mocap/detail/pickle_value.h"

namespace reenact::io::detail {

// `where` names the input in messages ("'<where>': pickle byte 42: ..."). The tree refers into
// `data`: keep it alive while reading the tree.
PickleTree parse_pickle(const uint8_t* data, std::size_t size, const std::string& where);
inline PickleTree parse_pickle(const std::vector<uint8_t>& bytes, const std::string& where) {
  return parse_pickle(bytes.data(), bytes.size(), where);
}

}  // namespace reenact::io::detail
