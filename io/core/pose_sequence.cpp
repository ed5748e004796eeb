#include "io/core/pose_sequence.h"

#include <cmath>

#include "io/core/error.h"

namespace reenact {

PoseSequence::PoseSequence(Skeleton s, double fps_hz, int64_t frame_count)
    : skeleton(std::move(s)), fps(fps_hz), frames(frame_count), xyz(frame_count * skeleton.size() * 3, 0.0f) {}

void PoseSequence::validate(const std::string& where) const {
  if (!(fps > 0) || !std::isfinite(fps))
    throw Error(ErrorCode::kInput, "'" + where + "': frame rate " + std::to_string(fps) + " must be positive");
  if (static_cast<int64_t>(xyz.size()) != frames * joints() * 3)
    throw Error(ErrorCode::kInput, "'" + where + "': " + std::to_string(xyz.size()) + " coordinates for " +
                                       std::to_string(frames) + " frames of " + std::to_string(joints()) + " joints");
  if (!valid.empty() && static_cast<int64_t>(valid.size()) != frames)
    throw Error(ErrorCode::kInput, "'" + where + "': 'valid' has " + std::to_string(valid.size()) + " entries for " +
                                       std::to_string(frames) + " frames");
  for (size_t i = 0; i < xyz.size(); ++i)
    if (!std::isfinite(xyz[i]) && is_valid(static_cast<int64_t>(i / (joints() * 3))))
      throw Error(ErrorCode::kInput, "'" + where + "': non-finite coordinate at frame " +
                                         std::to_string(i / (joints() * 3)) + ", joint '" +
                                         skeleton.joint(static_cast<int>(i / 3 % joints())) + "'");
}

io::NpzArchive to_npz(const PoseSequence& seq) {
  using io::NpyArray;
  seq.validate(seq.source.empty() ? "pose sequence" : seq.source);
  io::NpzArchive npz;
  npz.set("positions", NpyArray::floats(seq.xyz, {seq.frames, seq.joints(), 3}));
  npz.set("fps", NpyArray::scalar(seq.fps));
  npz.set("joint_names", NpyArray::strings(seq.skeleton.joints(), {seq.joints()}));
  std::vector<int32_t> parents(seq.skeleton.parents().begin(), seq.skeleton.parents().end());
  npz.set("parents", NpyArray::int32s(parents, {seq.joints()}));
  std::vector<uint8_t> valid = seq.valid.empty() ? std::vector<uint8_t>(seq.frames, 1) : seq.valid;
  npz.set("valid", NpyArray::bools(valid, {seq.frames}));
  npz.set("skeleton", NpyArray::string(seq.skeleton.name()));
  npz.set("source", NpyArray::string(seq.source));
  npz.set("format", NpyArray::string(seq.format));
  npz.set("subject", NpyArray::string(seq.subject));
  npz.set("action", NpyArray::string(seq.action));
  return npz;
}

PoseSequence from_npz(const io::NpzArchive& npz) {
  const std::string& where = npz.path();
  const io::NpyArray& positions = npz.get("positions");
  if (positions.shape.size() != 3 || positions.shape[2] != 3)
    throw Error(ErrorCode::kInput, "'" + where + "': 'positions' has shape " + positions.shape_str() +
                                       ", expected (frames, joints, 3)");
  std::vector<std::string> names = npz.get("joint_names").to_strings();
  std::vector<int64_t> parents64 = npz.get("parents").to_ints();
  std::vector<int> parents(parents64.begin(), parents64.end());
  auto text = [&](const char* key) { return npz.has(key) ? npz.get(key).to_strings().at(0) : std::string(); };
  PoseSequence seq;
  seq.skeleton = Skeleton(text("skeleton"), names, parents);
  if (seq.skeleton.size() != positions.shape[1])
    throw Error(ErrorCode::kInput, "'" + where + "': " + std::to_string(names.size()) + " joint names for " +
                                       std::to_string(positions.shape[1]) + " joints");
  seq.fps = npz.get("fps").to_scalar();
  seq.frames = positions.shape[0];
  seq.xyz = positions.to_floats();
  if (npz.has("valid")) {
    for (int64_t v : npz.get("valid").to_ints()) seq.valid.push_back(v != 0);
  }
  seq.source = text("source");
  seq.format = text("format");
  seq.subject = text("subject");
  seq.action = text("action");
  seq.validate(where);
  return seq;
}

void save_pose_sequence(const PoseSequence& seq, const std::string& path) { to_npz(seq).write(path); }

PoseSequence load_pose_sequence(const std::string& path) { return from_npz(io::NpzArchive::read(path)); }

std::vector<float> bone_lengths(const PoseSequence& seq) {
  const auto bones = seq.skeleton.bones();
  std::vector<float> out;
  out.reserve(seq.frames * bones.size());
  for (int64_t t = 0; t < seq.frames; ++t)
    for (const auto& [p, c] : bones) out.push_back((seq.at(t, c) - seq.at(t, p)).norm());
  return out;
}

}  // namespace reenact
