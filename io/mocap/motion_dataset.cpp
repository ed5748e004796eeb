#include "io/mocap/motion_dataset.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <regex>
#include <set>

#include "io/core/error.h"
#include "io/npz.h"

namespace reenact::io {
namespace {

namespace fs = std::filesystem;

// "02_01,walk,Subject #2" / "01_01,\"playground - forward jumps, turn around\",..." -> id, description.
std::map<std::string, std::string> read_cmu_index(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(ErrorCode::kInput, "cannot open the CMU index '" + path + "'");
  std::map<std::string, std::string> out;
  static const std::regex kRow(R"re(^(\d+_\d+),(?:"([^"]*)"|([^,]*)),)re");
  for (std::string line; std::getline(in, line);) {
    std::smatch m;
    if (std::regex_search(line, m, kRow)) out[m[1]] = m[2].matched ? m[2].str() : m[3].str();
  }
  return out;
}

// Leading "<subject>_<trial>" of a CMU file name ("002_01", "60_01_scaled", "01_01") -> "2_1".
std::string cmu_take(const std::string& stem, int* subject = nullptr) {
  static const std::regex kTake(R"(^0*(\d+)_0*(\d+))");
  std::smatch m;
  if (!std::regex_search(stem, m, kTake)) return "";
  if (subject) *subject = std::stoi(m[1]);
  return m[1].str() + "_" + m[2].str();
}

// Bandai: the JSON twin's content id indexes ../cfg/content_label.txt ("dataset-1_walk" -> "walk").
std::string bandai_action(const fs::path& bvh) {
  const fs::path json = fs::path(bvh).replace_extension(".json");
  const fs::path labels = bvh.parent_path().parent_path() / "cfg" / "content_label.txt";
  std::ifstream jin(json), lin(labels);
  if (!jin || !lin) throw Error(ErrorCode::kInput, "'" + bvh.string() + "': Bandai labels need '" + json.string() +
                                                       "' and '" + labels.string() + "'");
  const int content = nlohmann::json::parse(jin).at("content").get<int>();
  std::vector<std::string> names;
  for (std::string l; std::getline(lin, l);) {
    if (!l.empty() && l.back() == '\r') l.pop_back();
    if (!l.empty()) names.push_back(l.substr(l.find('_') + 1));
  }
  if (content < 0 || content >= static_cast<int>(names.size()))
    throw Error(ErrorCode::kInput, "'" + json.string() + "': content id " + std::to_string(content) + " out of range");
  return names[content];
}

std::vector<fs::path> manifest_files(const MotionSource& s, const fs::path& root) {
  const fs::path list = root / s.manifest;
  std::ifstream in(list);
  if (!in) throw Error(ErrorCode::kInput, "dataset source '" + s.name + "': cannot open manifest '" + list.string() + "'");
  std::vector<fs::path> out;
  int line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    line = line.substr(0, line.find('#'));
    line.erase(0, line.find_first_not_of(" \t\r"));
    line.erase(line.find_last_not_of(" \t\r") + 1);
    if (line.empty()) continue;
    const fs::path f = root / line;
    if (!fs::is_regular_file(f))
      throw Error(ErrorCode::kInput, "manifest '" + list.string() + "' line " + std::to_string(line_no) +
                                         ": no such file '" + f.string() + "'");
    out.push_back(f);
  }
  return out;
}

std::vector<fs::path> source_files(const MotionSource& s, const fs::path& root) {
  if (!s.manifest.empty()) return manifest_files(s, root);
  const fs::path p = root / s.path;
  std::vector<fs::path> out;
  if (fs::is_regular_file(p)) return {p};
  if (!fs::is_directory(p))
    throw Error(ErrorCode::kInput, "dataset source '" + s.name + "': no such file or folder '" + p.string() + "'");
  for (const auto& e : fs::recursive_directory_iterator(p))
    if (e.is_regular_file() && e.path().extension() == s.extension &&
        (s.match.empty() || e.path().filename().string().find(s.match) != std::string::npos))
      out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

void drop_start(PoseSequence& seq, int frames) {
  const int64_t n = std::min<int64_t>(frames, seq.frames);
  seq.xyz.erase(seq.xyz.begin(), seq.xyz.begin() + n * seq.joints() * 3);
  if (!seq.valid.empty()) seq.valid.erase(seq.valid.begin(), seq.valid.begin() + n);
  seq.frames -= n;
}

struct LoadedClip {
  DatasetClip info;
  PoseSequence body;  // H36M-17 at the dataset fps
  std::string group;  // split unit
};

void add_windows(const MotionDataset& d, const DatasetOptions& o, const LoadedClip& clip, int32_t clip_index,
                 int32_t action, std::vector<float>& xyz, std::vector<int32_t>& clips, std::vector<int32_t>& starts,
                 std::vector<int32_t>& actions) {
  const PoseSequence& b = clip.body;
  const BodyMeasures measures = o.canonical.mode == CanonicalOptions::Mode::kAbsolute ? BodyMeasures{} : measure_body(b);
  for (int64_t s = 0; s + o.window <= b.frames; s += o.stride) {
    bool valid = true;
    for (int64_t t = s; t < s + o.window && valid; ++t) valid = b.is_valid(t);
    if (!valid) continue;
    const CanonicalTransform c = canonical_transform(b, s, o.canonical, measures);
    for (int64_t t = s; t < s + o.window; ++t)
      for (int j = 0; j < h36m::kCount; ++j) {
        const Eigen::Vector3f p = c.apply(b.at(t, j));
        xyz.insert(xyz.end(), {p.x(), p.y(), p.z()});
      }
    clips.push_back(clip_index);
    starts.push_back(static_cast<int32_t>(s));
    actions.push_back(action);
  }
  (void)d;
}

std::vector<LoadedClip> load_clips(const DatasetOptions& o, const DatasetProgress& progress) {
  const fs::path root = o.data_root;
  std::map<std::string, std::string> index;
  std::vector<std::pair<const MotionSource*, fs::path>> files;
  for (const MotionSource& s : o.sources) {
    if (s.labels == "cmu_index" && index.empty()) index = read_cmu_index((root / o.cmu_index).string());
    for (const fs::path& f : source_files(s, root)) files.emplace_back(&s, f);
  }
  std::vector<LoadedClip> clips;
  std::set<std::string> takes;
  int64_t done = 0;
  for (const auto& [source, file] : files) {
    if (progress) progress(done++, static_cast<int64_t>(files.size()));
    const std::string stem = file.stem().string();
    int subject = -1;
    const std::string take = source->labels == "cmu_index" ? cmu_take(stem, &subject) : "";
    if (source->labels == "cmu_index" && take.empty())
      throw Error(ErrorCode::kInput, "'" + file.string() + "': labels: cmu_index needs CMU file names "
                                     "(<subject>_<trial>, e.g. 02_01.amc); use labels: filename for other files");
    if (o.dedupe_cmu_takes && !take.empty() && !takes.insert(take).second) {
      spdlog::debug("dataset: {} skipped, CMU take {} already loaded", file.string(), take);
      continue;
    }
    for (PoseSequence& rig : read_motion_file(file.string(), source->read)) {
      if (source->skip_start_frames > 0) drop_start(rig, source->skip_start_frames);
      LoadedClip c;
      c.body = resample(to_h36m(rig, source->read.rig_mapping), o.fps);
      c.info.source = source->name;
      c.info.path = rig.source;
      c.info.licence = source->licence;
      c.info.frames = c.body.frames;
      if (source->labels == "cmu_index") {
        const auto it = index.find(fmt::format("{:02}_{:02}", subject, std::stoi(take.substr(take.find('_') + 1))));
        c.info.action = it == index.end() ? "other" : cmu_action_class(it->second);
        c.info.subject = subject >= 0 ? "cmu" + std::to_string(subject) : stem;
      } else if (source->labels == "bandai") {
        c.info.action = bandai_action(file);
        c.info.subject = source->name;
      } else {
        c.info.action = rig.action.empty() ? stem : rig.action;
        c.info.subject = rig.subject.empty() ? source->name : rig.subject;
      }
      c.group = source->split_by == "subject" ? c.info.subject : c.info.path;
      clips.push_back(std::move(c));
    }
  }
  if (progress) progress(done, static_cast<int64_t>(files.size()));
  return clips;
}

// Held-out groups: a seeded shuffle of the sorted group names, the first test_fraction of them
// (at least one, and never all).
std::set<std::string> test_groups(const std::vector<LoadedClip>& clips, const DatasetOptions& o) {
  std::set<std::string> unique;
  for (const auto& c : clips) unique.insert(c.group);
  std::vector<std::string> groups(unique.begin(), unique.end());
  // Fisher-Yates by hand: std::shuffle's algorithm differs between standard libraries, and the
  // split must be the same everywhere for a given seed.
  std::mt19937_64 rng(o.seed);
  for (size_t i = groups.size(); i > 1; --i) std::swap(groups[i - 1], groups[rng() % i]);
  size_t n = static_cast<size_t>(std::ceil(o.test_fraction * static_cast<double>(groups.size())));
  n = std::min(std::max<size_t>(n, 1), groups.size() > 1 ? groups.size() - 1 : 0);
  return {groups.begin(), groups.begin() + static_cast<std::ptrdiff_t>(n)};
}

}  // namespace

std::string cmu_action_class(const std::string& description) {
  std::string d = description;
  for (char& ch : d) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  static const std::vector<std::pair<std::vector<std::string>, std::string>> kClasses = {
      {{"basketball", "dribble"}, "basketball"}, {{"salsa"}, "salsa"},     {{"dance", "pirouette", "arabesque"}, "dance"},
      {{"sword"}, "swordplay"},                  {{"punch", "strike", "box"}, "punch"}, {{"kick"}, "kick"},
      {{"run", "jog"}, "run"},                   {{"jump", "hop"}, "jump"},  {{"walk", "stride"}, "walk"},
      {{"wash"}, "wash"},                        {{"bend", "scoop", "lift", "pick up"}, "pick up"},
      {{"climb"}, "climb"}};
  for (const auto& [words, label] : kClasses)
    for (const auto& w : words)
      if (d.find(w) != std::string::npos) return label;
  return "other";
}

MotionDataset build_dataset(const DatasetOptions& o, const DatasetProgress& progress) {
  o.validate();
  std::vector<LoadedClip> clips = load_clips(o, progress);
  if (clips.empty()) throw Error(ErrorCode::kInput, "dataset: the sources hold no motion files");
  const std::set<std::string> held_out = test_groups(clips, o);
  MotionDataset d;
  d.fps = o.fps;
  d.window = o.window;
  d.config_text = o.config_text;
  std::set<std::string> actions;
  for (const auto& c : clips) actions.insert(c.info.action);
  d.actions.assign(actions.begin(), actions.end());
  for (size_t i = 0; i < clips.size(); ++i) {
    LoadedClip& c = clips[i];
    c.info.test = held_out.count(c.group) > 0;
    const int32_t action = static_cast<int32_t>(std::find(d.actions.begin(), d.actions.end(), c.info.action) - d.actions.begin());
    auto& xyz = c.info.test ? d.test : d.train;
    auto& ids = c.info.test ? d.test_clip : d.train_clip;
    const size_t before = ids.size();
    add_windows(d, o, c, static_cast<int32_t>(i), action, xyz, ids, c.info.test ? d.test_start : d.train_start,
                c.info.test ? d.test_action : d.train_action);
    c.info.windows = static_cast<int64_t>(ids.size() - before);
    d.clips.push_back(c.info);
  }
  if (d.train_clip.empty() || d.test_clip.empty())
    throw Error(ErrorCode::kInput, "dataset: " + std::to_string(d.train_windows()) + " train and " +
                                       std::to_string(d.test_windows()) + " test windows; clips are shorter than " +
                                       std::to_string(o.window) + " frames or the split left one side empty");
  // z-score statistics of the 51-d pose vector over every frame of every training window.
  const int dims = h36m::kCount * 3;
  std::vector<double> sum(dims, 0.0), sq(dims, 0.0);
  const size_t frames = d.train.size() / dims;
  for (size_t f = 0; f < frames; ++f)
    for (int k = 0; k < dims; ++k) {
      const double v = d.train[f * dims + k];
      sum[k] += v;
      sq[k] += v * v;
    }
  for (int k = 0; k < dims; ++k) {
    const double mean = sum[k] / static_cast<double>(frames);
    d.mean.push_back(static_cast<float>(mean));
    d.std.push_back(static_cast<float>(std::max(std::sqrt(std::max(sq[k] / frames - mean * mean, 0.0)), 1e-4)));
  }
  return d;
}

void save_dataset(const MotionDataset& d, const std::string& path) {
  using io::NpyArray;
  io::NpzArchive npz;
  const int64_t w = d.window;
  npz.set("train", NpyArray::floats(d.train, {d.train_windows(), w, h36m::kCount, 3}));
  npz.set("test", NpyArray::floats(d.test, {d.test_windows(), w, h36m::kCount, 3}));
  npz.set("train_clip", NpyArray::int32s(d.train_clip, {d.train_windows()}));
  npz.set("test_clip", NpyArray::int32s(d.test_clip, {d.test_windows()}));
  npz.set("train_start", NpyArray::int32s(d.train_start, {d.train_windows()}));
  npz.set("test_start", NpyArray::int32s(d.test_start, {d.test_windows()}));
  npz.set("train_action", NpyArray::int32s(d.train_action, {d.train_windows()}));
  npz.set("test_action", NpyArray::int32s(d.test_action, {d.test_windows()}));
  npz.set("mean", NpyArray::floats(d.mean, {static_cast<int64_t>(d.mean.size())}));
  npz.set("std", NpyArray::floats(d.std, {static_cast<int64_t>(d.std.size())}));
  npz.set("actions", NpyArray::strings(d.actions, {static_cast<int64_t>(d.actions.size())}));
  npz.set("fps", NpyArray::scalar(d.fps));
  npz.set("window", NpyArray::int64s({d.window}, {}));
  npz.set("config", NpyArray::string(d.config_text));
  npz.set("joint_names", NpyArray::strings(Skeleton::h36m17().joints(), {h36m::kCount}));
  std::vector<std::string> source, cpath, subject, action, licence;
  std::vector<int64_t> frames, windows;
  std::vector<uint8_t> test;
  for (const auto& c : d.clips) {
    source.push_back(c.source), cpath.push_back(c.path), subject.push_back(c.subject), action.push_back(c.action);
    licence.push_back(c.licence), frames.push_back(c.frames), windows.push_back(c.windows), test.push_back(c.test);
  }
  const int64_t n = static_cast<int64_t>(d.clips.size());
  npz.set("clip_source", NpyArray::strings(source, {n}));
  npz.set("clip_path", NpyArray::strings(cpath, {n}));
  npz.set("clip_subject", NpyArray::strings(subject, {n}));
  npz.set("clip_action", NpyArray::strings(action, {n}));
  npz.set("clip_licence", NpyArray::strings(licence, {n}));
  npz.set("clip_frames", NpyArray::int64s(frames, {n}));
  npz.set("clip_windows", NpyArray::int64s(windows, {n}));
  npz.set("clip_test", NpyArray::bools(test, {n}));
  npz.write(path);
}

MotionDataset load_dataset(const std::string& path) {
  const io::NpzArchive npz = io::NpzArchive::read(path);
  MotionDataset d;
  auto ints = [&](const char* k) {
    const auto v = npz.get(k).to_ints();
    return std::vector<int32_t>(v.begin(), v.end());
  };
  d.train = npz.get("train").to_floats();
  d.test = npz.get("test").to_floats();
  d.train_clip = ints("train_clip"), d.test_clip = ints("test_clip");
  d.train_start = ints("train_start"), d.test_start = ints("test_start");
  d.train_action = ints("train_action"), d.test_action = ints("test_action");
  d.mean = npz.get("mean").to_floats();
  d.std = npz.get("std").to_floats();
  d.actions = npz.get("actions").to_strings();
  d.fps = npz.get("fps").to_scalar();
  d.window = static_cast<int>(npz.get("window").to_scalar());
  d.config_text = npz.get("config").to_strings().at(0);
  const auto source = npz.get("clip_source").to_strings(), cpath = npz.get("clip_path").to_strings();
  const auto subject = npz.get("clip_subject").to_strings(), action = npz.get("clip_action").to_strings();
  const auto licence = npz.get("clip_licence").to_strings();
  const auto frames = npz.get("clip_frames").to_ints(), windows = npz.get("clip_windows").to_ints();
  const auto test = npz.get("clip_test").to_ints();
  const size_t n = source.size();
  if (cpath.size() != n || subject.size() != n || action.size() != n || licence.size() != n || frames.size() != n ||
      windows.size() != n || test.size() != n)
    throw Error(ErrorCode::kInput, "'" + path + "': the clip_* arrays differ in length; rebuild the dataset");
  for (size_t i = 0; i < n; ++i)
    d.clips.push_back({source[i], cpath[i], subject[i], action[i], licence[i], frames[i], test[i] != 0, windows[i]});
  const size_t per_window = static_cast<size_t>(d.window) * h36m::kCount * 3;
  if (d.train.size() != d.train_clip.size() * per_window || d.test.size() != d.test_clip.size() * per_window)
    throw Error(ErrorCode::kInput, "'" + path + "': window arrays do not match their index arrays");
  for (const auto* ids : {&d.train_clip, &d.test_clip})
    for (int32_t c : *ids)
      if (c < 0 || c >= static_cast<int32_t>(n)) throw Error(ErrorCode::kInput, "'" + path + "': a window names clip " + std::to_string(c) + " of " + std::to_string(n));
  return d;
}

std::string summary_table(const MotionDataset& d) {
  struct Row {
    int clips = 0, train_clips = 0;
    int64_t frames = 0, train_windows = 0, test_windows = 0;
    std::set<std::string> actions, subjects;
    std::string licence;
  };
  std::map<std::string, Row> rows;
  Row total;
  for (const auto& c : d.clips)
    for (Row* r : {&rows[c.source], &total}) {
      r->clips++;
      r->train_clips += !c.test;
      r->frames += c.frames;
      (c.test ? r->test_windows : r->train_windows) += c.windows;
      r->actions.insert(c.action);
      r->subjects.insert(c.subject);
      r->licence = c.licence;
    }
  std::string out = fmt::format("| source | licence | clips (train/test) | subjects | frames @{:g} Hz | hours | actions | "
                                "windows train | windows test |\n|---|---|---|---|---|---|---|---|---|\n", d.fps);
  auto line = [&](const std::string& name, const Row& r, const std::string& licence) {
    return fmt::format("| {} | {} | {} ({}/{}) | {} | {} | {:.2f} | {} | {} | {} |\n", name, licence, r.clips,
                       r.train_clips, r.clips - r.train_clips, r.subjects.size(), r.frames,
                       static_cast<double>(r.frames) / d.fps / 3600.0, r.actions.size(), r.train_windows, r.test_windows);
  };
  for (const auto& [name, r] : rows) out += line(name, r, r.licence);
  out += line("**total**", total, "");
  std::string acts;
  for (const auto& a : d.actions) acts += (acts.empty() ? "" : ", ") + a;
  out += "\nactions: " + acts + "\n";
  return out;
}

}  // namespace reenact::io
