#include "io/mocap/motion_file.h"

#include <filesystem>
#include <fstream>

#include "io/mocap/asf_amc.h"
#include "io/mocap/bvh.h"
#include "io/mocap/deepmimic.h"
#include "io/core/error.h"
#include "io/mocap/h36m.h"
#include "io/npz.h"
#include "io/mocap/rig_mapping.h"

namespace reenact::io {
namespace {

namespace fs = std::filesystem;

std::string find_asf(const std::string& amc) {
  std::vector<fs::path> found;
  const fs::path dir = fs::path(amc).parent_path().empty() ? fs::path(".") : fs::path(amc).parent_path();
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".asf") found.push_back(e.path());
  if (found.size() != 1)
    throw Error(ErrorCode::kInput, "'" + amc + "': " + (found.empty() ? "no" : "more than one") +
                                       " .asf skeleton in its folder; give it with --asf");
  return found[0].string();
}

std::string find_character(const std::string& motion) {
  const fs::path p = fs::path(motion).parent_path() / "characters" / "humanoid3d.txt";
  if (!fs::exists(p))
    throw Error(ErrorCode::kInput, "'" + motion + "': no character file at '" + p.string() +
                                       "'; give it with --character");
  return p.string();
}

}  // namespace

void MotionReadOptions::validate() const {
  BvhOptions bvh;
  bvh.unit = unit;
  bvh.fps = fps;
  bvh.validate();
  if (!rig_mapping.empty()) io::rig_mapping(rig_mapping);  // throws for an unknown name
}

const char* to_string(MotionFormat format) {
  switch (format) {
    case MotionFormat::kBvh: return "bvh";
    case MotionFormat::kAsfAmc: return "asf/amc";
    case MotionFormat::kDeepMimic: return "deepmimic";
    case MotionFormat::kPoseSequence: return "pose sequence (npz)";
    case MotionFormat::kH36m: return "human3.6m (npz)";
  }
  return "?";
}

MotionFormat detect_motion_format(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(ErrorCode::kInput, "cannot open '" + path + "': no such file; check the path");
  const std::string ext = fs::path(path).extension().string();
  if (ext == ".bvh") return MotionFormat::kBvh;
  if (ext == ".amc") return MotionFormat::kAsfAmc;
  if (ext == ".txt") return MotionFormat::kDeepMimic;
  if (ext == ".npz") {
    const io::NpzArchive npz = io::NpzArchive::read(path);
    if (npz.has("positions")) return MotionFormat::kPoseSequence;
    if (npz.has("positions_3d")) return MotionFormat::kH36m;
    throw Error(ErrorCode::kInput, "'" + path + "': an .npz with neither 'positions' (reenact pose sequence) "
                                                "nor 'positions_3d' (Human3.6M)");
  }
  throw Error(ErrorCode::kInput, "'" + path + "': unknown motion format '" + ext +
                                     "'; reenact reads .bvh, .amc (+ .asf), DeepMimic .txt and .npz");
}

std::vector<PoseSequence> read_motion_file(const std::string& path, const MotionReadOptions& options) {
  options.validate();
  switch (detect_motion_format(path)) {
    case MotionFormat::kBvh: {
      BvhOptions bvh;
      bvh.unit = options.unit;
      bvh.fps = options.fps;
      return {read_bvh(path, bvh)};
    }
    case MotionFormat::kAsfAmc:
      return {read_asf_amc(options.asf.empty() ? find_asf(path) : options.asf, path,
                           options.fps > 0 ? options.fps : 120.0)};
    case MotionFormat::kDeepMimic: {
      PoseSequence seq = read_deepmimic(path, options.character.empty() ? find_character(path) : options.character);
      if (options.fps > 0) seq.fps = options.fps;
      return {seq};
    }
    case MotionFormat::kPoseSequence: return {load_pose_sequence(path)};
    case MotionFormat::kH36m: return read_h36m_npz(path);
  }
  return {};
}

PoseSequence to_h36m(const PoseSequence& rig, const std::string& rig_mapping_name) {
  if (rig.skeleton == Skeleton::h36m17()) return rig;
  return map_to_h36m(rig, rig_mapping_name.empty() ? find_rig_mapping(rig.skeleton) : rig_mapping(rig_mapping_name));
}

}  // namespace reenact::io
