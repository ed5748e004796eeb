// Reading and validating dataset configs (configs/motion/*.yaml).
#include <fstream>
#include <sstream>

#include "io/config_reader.h"
#include "io/core/error.h"
#include "io/mocap/motion_dataset.h"

namespace reenact::io {
namespace {

MotionSource read_source(const YAML::Node& node, const std::string& where) {
  MotionSource s;
  io::ConfigReader in(node, where);
  in.read("name", s.name);
  in.read("path", s.path);
  in.read("manifest", s.manifest);
  in.read("extension", s.extension);
  in.read("match", s.match);
  in.read("licence", s.licence);
  in.read("labels", s.labels);
  in.read("split_by", s.split_by);
  in.read("unit", s.read.unit);
  in.read("fps", s.read.fps);
  in.read("asf", s.read.asf);
  in.read("character", s.read.character);
  in.read("rig_mapping", s.read.rig_mapping);
  in.read("skip_start_frames", s.skip_start_frames);
  in.reject_unknown();
  auto fail = [&](const std::string& field, const std::string& value, const std::string& why) {
    throw Error(ErrorCode::kConfig, where + "." + field + " = '" + value + "': " + why);
  };
  if (s.name.empty()) fail("name", s.name, "every source needs a name");
  if (s.path.empty() == s.manifest.empty()) fail("path", s.path, "give either a path or a manifest");
  if (s.extension != ".bvh" && s.extension != ".amc" && s.extension != ".txt" && s.extension != ".npz")
    fail("extension", s.extension, "must be .bvh, .amc, .txt or .npz");
  if (s.labels != "cmu_index" && s.labels != "bandai" && s.labels != "filename")
    fail("labels", s.labels, "must be cmu_index, bandai or filename");
  if (s.skip_start_frames < 0) fail("skip_start_frames", std::to_string(s.skip_start_frames), "must be >= 0");
  if (s.split_by != "subject" && s.split_by != "clip") fail("split_by", s.split_by, "must be subject or clip");
  try {
    s.read.validate();
  } catch (const Error& e) {
    throw Error(ErrorCode::kConfig, where + ": " + e.what());
  }
  return s;
}

}  // namespace

void DatasetOptions::validate() const {
  auto fail = [](const std::string& field, const std::string& value, const std::string& why) {
    throw Error(ErrorCode::kConfig, "dataset." + field + " = " + value + ": " + why);
  };
  if (!(fps > 0)) fail("fps", std::to_string(fps), "must be positive");
  if (window < 2) fail("window", std::to_string(window), "must be at least 2 frames");
  if (stride < 1) fail("stride", std::to_string(stride), "must be at least 1");
  if (!(test_fraction > 0 && test_fraction < 1)) fail("test_fraction", std::to_string(test_fraction), "must be in (0, 1)");
  if (sources.empty()) fail("sources", "[]", "list at least one source");
  canonical.validate();
}

CanonicalOptions read_canonical_options(const YAML::Node& node, const std::string& where) {
  CanonicalOptions o;
  io::ConfigReader c(node, where);
  std::string mode = "canonical";
  c.read("mode", mode);
  c.read("normalize_scale", o.normalize_scale);
  c.read("reference_stature_m", o.reference_stature_m);
  c.reject_unknown();
  if (mode == "canonical") o.mode = CanonicalOptions::Mode::kCanonical;
  else if (mode == "absolute") o.mode = CanonicalOptions::Mode::kAbsolute;
  else throw Error(ErrorCode::kConfig, where + ".mode = '" + mode + "': must be canonical or absolute");
  o.validate();
  return o;
}

DatasetOptions read_dataset_options(const std::string& yaml_path) {
  const YAML::Node root = io::load_yaml_file(yaml_path);
  DatasetOptions o;
  io::ConfigReader in(root, yaml_path);
  in.read("data_root", o.data_root);
  in.read("fps", o.fps);
  in.read("window", o.window);
  in.read("stride", o.stride);
  in.read("test_fraction", o.test_fraction);
  in.read("seed", o.seed);
  in.read("dedupe_cmu_takes", o.dedupe_cmu_takes);
  in.read("cmu_index", o.cmu_index);
  const YAML::Node canonical = in.child("canonical");
  if (canonical) o.canonical = read_canonical_options(canonical, yaml_path + ":canonical");
  const YAML::Node sources = in.child("sources");
  if (sources && !sources.IsSequence())
    throw Error(ErrorCode::kConfig, yaml_path + ":sources: must be a list of sources");
  for (size_t i = 0; sources && i < sources.size(); ++i)
    o.sources.push_back(read_source(sources[i], yaml_path + ":sources[" + std::to_string(i) + "]"));
  in.reject_unknown();
  try {
    o.validate();
  } catch (const Error& e) {
    throw Error(ErrorCode::kConfig, yaml_path + ": " + e.what());
  }
  std::ifstream file(yaml_path);
  std::stringstream text;
  text << file.rdbuf();
  o.config_text = text.str();
  return o;
}

}  // namespace reenact::io
