#include "io/mocap/rig_mapping.h"

#include <algorithm>
#include <cctype>
#include <functional>
#include <map>

#include "io/mocap/asf_amc.h"
#include "io/mocap/deepmimic.h"
#include "io/core/error.h"

namespace reenact::io {
namespace {

using Terms = std::vector<std::pair<std::string, float>>;

// The joints a rig provides; the H36M-17 joints are derived from them the same way for every rig:
// pelvis = hip midpoint, thorax = shoulder midpoint, spine = halfway between them,
// neck_nose = the head joint (skull base), head_top = the head's end point (or an extrapolation).
struct RigJoints {
  std::string l_hip, l_knee, l_ankle, r_hip, r_knee, r_ankle;
  std::string l_shoulder, l_elbow, l_wrist, r_shoulder, r_elbow, r_wrist;
  std::string head;
  Terms head_top;  // weighted rig joints
};

RigMapping build(const std::string& name, const RigJoints& r) {
  RigMapping m;
  m.name = name;
  m.joints.resize(h36m::kCount);
  auto one = [](const std::string& j) { return JointRecipe{{{j, 1.0f}}}; };
  m.joints[h36m::kPelvis] = {{{r.l_hip, 0.5f}, {r.r_hip, 0.5f}}};
  m.joints[h36m::kRHip] = one(r.r_hip);
  m.joints[h36m::kRKnee] = one(r.r_knee);
  m.joints[h36m::kRAnkle] = one(r.r_ankle);
  m.joints[h36m::kLHip] = one(r.l_hip);
  m.joints[h36m::kLKnee] = one(r.l_knee);
  m.joints[h36m::kLAnkle] = one(r.l_ankle);
  m.joints[h36m::kSpine] = {{{r.l_hip, 0.25f}, {r.r_hip, 0.25f}, {r.l_shoulder, 0.25f}, {r.r_shoulder, 0.25f}}};
  m.joints[h36m::kThorax] = {{{r.l_shoulder, 0.5f}, {r.r_shoulder, 0.5f}}};
  m.joints[h36m::kNeckNose] = one(r.head);
  m.joints[h36m::kHeadTop] = {r.head_top};
  m.joints[h36m::kLShoulder] = one(r.l_shoulder);
  m.joints[h36m::kLElbow] = one(r.l_elbow);
  m.joints[h36m::kLWrist] = one(r.l_wrist);
  m.joints[h36m::kRShoulder] = one(r.r_shoulder);
  m.joints[h36m::kRElbow] = one(r.r_elbow);
  m.joints[h36m::kRWrist] = one(r.r_wrist);
  return m;
}

// The built-in tables. Joint positions of a BVH joint are its origin, so "LeftLeg" is the knee.
const std::map<std::string, std::function<RigMapping()>>& tables() {
  static const std::map<std::string, std::function<RigMapping()>> kTables = {
      // CMU in B. Hahne's MotionBuilder-friendly BVH (cgspeed, e.g. 01_01): 31 joints.
      {"cmu_cgspeed", [] {
         return build("cmu_cgspeed", {"LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg", "RightLeg", "RightFoot",
                                      "LeftArm", "LeftForeArm", "LeftHand", "RightArm", "RightForeArm", "RightHand",
                                      "Head", {{"Head_end", 1.0f}}});
       }},
      // CMU in the 3dsMax-friendly cgspeed BVH (e.g. 131_01): same 31 joints, other names.
      {"cmu_cgspeed_max", [] {
         return build("cmu_cgspeed_max", {"LeftHip", "LeftKnee", "LeftAnkle", "RightHip", "RightKnee", "RightAnkle",
                                          "LeftShoulder", "LeftElbow", "LeftWrist", "RightShoulder", "RightElbow",
                                          "RightWrist", "Head", {{"Head_end", 1.0f}}});
       }},
      // CMU salsa (subjects 60/61) in the Second-Life/Daz 43-joint rig. The head has only eye
      // children: its top is extrapolated along neck -> head (measured: head_top 0.19 m above head).
      {"salsa43", [] {
         return build("salsa43", {"lThigh", "lShin", "lFoot", "rThigh", "rShin", "rFoot", "lShldr", "lForeArm", "lHand",
                                  "rShldr", "rForeArm", "rHand", "head", {{"head", 2.0f}, {"neck", -1.0f}}});
       }},
      // Reallusion Character Creator rig (CMU retargeted by iClone): 100-101 joints.
      {"cc_base", [] {
         return build("cc_base", {"CC_Base_L_Thigh", "CC_Base_L_Calf", "CC_Base_L_Foot", "CC_Base_R_Thigh",
                                  "CC_Base_R_Calf", "CC_Base_R_Foot", "CC_Base_L_Upperarm", "CC_Base_L_Forearm",
                                  "CC_Base_L_Hand", "CC_Base_R_Upperarm", "CC_Base_R_Forearm", "CC_Base_R_Hand",
                                  "CC_Base_Head", {{"CC_Base_Head", 2.0f}, {"CC_Base_NeckTwist01", -1.0f}}});
       }},
      // Bandai Namco Research Motiondataset: 22 joints, End Sites of length 0; its neck bone is short
      // (6.5 cm), so the head top is two neck lengths above the skull base.
      {"bandai22", [] {
         return build("bandai22", {"UpperLeg_L", "LowerLeg_L", "Foot_L", "UpperLeg_R", "LowerLeg_R", "Foot_R",
                                   "UpperArm_L", "LowerArm_L", "Hand_L", "UpperArm_R", "LowerArm_R", "Hand_R", "Head",
                                   {{"Head", 3.0f}, {"Neck", -2.0f}}});
       }},
      // Original CMU ASF/AMC and DeepMimic's humanoid3d: tables beside their readers.
      {"cmu_asf", [] { return cmu_asf_mapping(); }},
      // reenact's own BVH export (io/mocap/bvh_writer.h): the 17 joints under their own names.
      {"reenact17", [] {
         RigMapping m;
         m.name = "reenact17";
         for (const std::string& name : Skeleton::h36m17().joints()) m.joints.push_back({{{name, 1.0f}}});
         return m;
       }},
      {"deepmimic", [] { return deepmimic_mapping(); }},
  };
  return kTables;
}

bool fits(const RigMapping& m, const Skeleton& rig) {
  for (const JointRecipe& r : m.joints)
    for (const auto& [name, w] : r.terms)
      if (rig.index_of(name) < 0) return false;
  return true;
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

std::vector<std::string> rig_mapping_names() {
  std::vector<std::string> names;
  for (const auto& [name, fn] : tables()) names.push_back(name);
  return names;
}

RigMapping rig_mapping(const std::string& name) {
  auto it = tables().find(name);
  if (it != tables().end()) return it->second();
  std::string known;
  for (const auto& n : rig_mapping_names()) known += (known.empty() ? "" : ", ") + n;
  throw Error(ErrorCode::kConfig, "unknown rig mapping '" + name + "'; known: " + known);
}

RigMapping find_rig_mapping(const Skeleton& rig) {
  for (const auto& [name, fn] : tables()) {
    RigMapping m = fn();
    if (fits(m, rig)) return m;
  }
  return map_by_names(rig);
}

RigMapping map_by_names(const Skeleton& rig) {
  // Candidate names per slot, most specific first; matched case-insensitively as whole names
  // after removing separators, with the side given as a prefix or suffix.
  auto find = [&](const std::vector<std::string>& stems, char side) -> std::string {
    const std::vector<std::string> left = {"left", "l"}, right = {"right", "r"};
    const auto& prefixes = side == 'l' ? left : side == 'r' ? right : std::vector<std::string>{""};
    for (const std::string& stem : stems) {
      for (int j = 0; j < rig.size(); ++j) {
        std::string n = lower(rig.joint(j));
        n.erase(std::remove_if(n.begin(), n.end(), [](char c) { return c == '_' || c == ' ' || c == '.'; }), n.end());
        for (const std::string& p : prefixes)
          if (n == p + stem || n == stem + p || (side == 0 && n == stem)) return rig.joint(j);
      }
    }
    return "";
  };
  RigJoints r;
  r.l_hip = find({"upleg", "thigh", "hip", "upperleg", "femur"}, 'l');
  r.r_hip = find({"upleg", "thigh", "hip", "upperleg", "femur"}, 'r');
  r.l_knee = find({"leg", "knee", "shin", "calf", "lowerleg", "tibia"}, 'l');
  r.r_knee = find({"leg", "knee", "shin", "calf", "lowerleg", "tibia"}, 'r');
  r.l_ankle = find({"foot", "ankle"}, 'l');
  r.r_ankle = find({"foot", "ankle"}, 'r');
  r.l_shoulder = find({"arm", "upperarm", "shoulder", "shldr", "humerus"}, 'l');
  r.r_shoulder = find({"arm", "upperarm", "shoulder", "shldr", "humerus"}, 'r');
  r.l_elbow = find({"forearm", "elbow", "lowerarm", "radius"}, 'l');
  r.r_elbow = find({"forearm", "elbow", "lowerarm", "radius"}, 'r');
  r.l_wrist = find({"hand", "wrist"}, 'l');
  r.r_wrist = find({"hand", "wrist"}, 'r');
  r.head = find({"head"}, 0);
  const std::string neck = find({"neck", "neck1", "upperneck"}, 0);
  const std::string head_end = find({"headend", "headtop", "headtopend"}, 0);
  if (!head_end.empty()) r.head_top = {{head_end, 1.0f}};
  else if (!r.head.empty() && !neck.empty()) r.head_top = {{r.head, 2.0f}, {neck, -1.0f}};

  const std::pair<const char*, const std::string*> slots[] = {
      {"l_hip", &r.l_hip}, {"r_hip", &r.r_hip}, {"l_knee", &r.l_knee}, {"r_knee", &r.r_knee},
      {"l_ankle", &r.l_ankle}, {"r_ankle", &r.r_ankle}, {"l_shoulder", &r.l_shoulder},
      {"r_shoulder", &r.r_shoulder}, {"l_elbow", &r.l_elbow}, {"r_elbow", &r.r_elbow},
      {"l_wrist", &r.l_wrist}, {"r_wrist", &r.r_wrist}, {"head", &r.head}};
  std::vector<std::string> missing;
  for (const auto& [slot, value] : slots)
    if (value->empty()) missing.push_back(slot);
  if (r.head_top.empty()) missing.push_back("head_top");
  if (!missing.empty()) {
    std::string list;
    for (const auto& m : missing) list += (list.empty() ? "" : ", ") + m;
    throw Error(ErrorCode::kInput, "rig '" + rig.name() + "' (" + std::to_string(rig.size()) +
                                       " joints): no joint found by name for " + list +
                                       "; add a mapping table for this rig (io/rig_mapping.cpp)");
  }
  RigMapping m = build("by_names", r);
  return m;
}

PoseSequence map_to_h36m(const PoseSequence& rig, const RigMapping& mapping) {
  if (static_cast<int>(mapping.joints.size()) != h36m::kCount)
    throw Error(ErrorCode::kInternal, "rig mapping '" + mapping.name + "' has " +
                                          std::to_string(mapping.joints.size()) + " joints, expected 17");
  std::vector<std::vector<std::pair<int, float>>> recipes(h36m::kCount);
  for (int k = 0; k < h36m::kCount; ++k)
    for (const auto& [name, w] : mapping.joints[k].terms) {
      const int j = rig.skeleton.index_of(name);
      if (j < 0)
        throw Error(ErrorCode::kInput, "'" + rig.source + "': rig mapping '" + mapping.name + "' needs joint '" + name +
                                           "', which the skeleton lacks");
      recipes[k].emplace_back(j, w);
    }
  PoseSequence out(Skeleton::h36m17(), rig.fps, rig.frames);
  out.valid = rig.valid;
  out.source = rig.source;
  out.format = rig.format;
  out.subject = rig.subject;
  out.action = rig.action;
  for (int64_t t = 0; t < rig.frames; ++t)
    for (int k = 0; k < h36m::kCount; ++k) {
      Eigen::Vector3f p = Eigen::Vector3f::Zero();
      for (const auto& [j, w] : recipes[k]) p += w * rig.at(t, j);
      out.set(t, k, p);
    }
  return out;
}

}  // namespace reenact::io
