#include "appearance/trainer.h"

#include <spdlog/spdlog.h>
#include <torch/serialize.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <regex>
#include <sstream>
#include <unordered_map>

#include <opencv2/imgproc.hpp>

#include "appearance/detail/batch.h"
#include "appearance/look_loss.h"
#include "appearance/part_warp.h"
#include "appearance/perceptual_loss.h"
#include "io/core/error.h"

namespace reenact::appearance {
namespace {

namespace F = torch::nn::functional;
using Clock = std::chrono::steady_clock;

struct Losses {
  torch::Tensor total, l1, perceptual, alpha, kl, regressor, look;
};

// The renderer's output composited over grey, [0, 1] RGB.
torch::Tensor over_grey(const torch::Tensor& out) {
  const torch::Tensor rgb = (out.narrow(1, 0, 3) + 1) / 2;
  if (out.size(1) == 3) return rgb;
  const torch::Tensor alpha = torch::sigmoid(out.narrow(1, 3, 1));
  return alpha * rgb + (1 - alpha) * 0.5;
}

// The output over grey, and the truth masked the same way: the person's pixels are what is
// judged; the background is the compositor's business.
std::pair<torch::Tensor, torch::Tensor> composites(const torch::Tensor& out, const torch::Tensor& truth,
                                                   const torch::Tensor& mask) {
  return {over_grey(out), mask * (truth + 1) / 2 + (1 - mask) * 0.5};
}

std::string history_csv(const std::vector<StepRecord>& h) {
  std::ostringstream s;
  s << csv_header() << "\n";
  for (const StepRecord& r : h) s << csv_row(r) << "\n";
  return s.str();
}

std::vector<StepRecord> parse_history(const std::string& csv) {
  std::vector<StepRecord> h;
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    StepRecord r;
    char c;
    std::istringstream l(line);
    l >> r.step >> c >> r.lr >> c >> r.loss >> c >> r.l1 >> c >> r.perceptual >> c >> r.alpha >> c >> r.kl >> c >>
        r.regressor >> c >> r.look >> c >> r.gamma_kl >> c >> r.test_l1 >> c >> r.seconds;
    if (l) h.push_back(r);
  }
  return h;
}

// The plateau schedule's state (TrainerSettings::Plateau), in the checkpoint so a resumed fit
// anneals where an uninterrupted one does.
struct Schedule {
  int64_t anneal_from = -1, anneal_steps = 0;
  double best = -1;  // best held-out L1 of the checks so far
  int since_best = 0;
  std::string why;
  std::string text() const {
    std::ostringstream o;
    o.precision(17);
    o << anneal_from << " " << anneal_steps << " " << best << " " << since_best << " " << (why.empty() ? "-" : why);
    return o.str();
  }
  void parse(const std::string& t) {
    std::istringstream in(t);
    in >> anneal_from >> anneal_steps >> best >> since_best;
    std::getline(in >> std::ws, why);
    if (why == "-") why.clear();
  }
};

struct State {
  AppearanceModel* model;
  KeypointRegressor* regressor;
  torch::optim::Adam* optimizer;
  torch::optim::Adam* regressor_optimizer;
  int64_t* step;
  double* seconds;
  std::vector<StepRecord>* history;
  StepRecord* acc;   // sums since the last record, so a resumed run logs what an uninterrupted one does
  int* acc_n;
  Schedule* schedule;
};

void save_checkpoint(const std::string& path, const State& s) {
  torch::serialize::OutputArchive a, model, reg, opt, reg_opt;
  write_appearance_model(*s.model, model);
  (*s.regressor)->save(reg);
  s.optimizer->save(opt);
  s.regressor_optimizer->save(reg_opt);
  a.write("model", model);
  a.write("regressor", reg);
  a.write("optimizer", opt);
  a.write("regressor_optimizer", reg_opt);
  a.write("step", c10::IValue(*s.step));
  a.write("seconds", c10::IValue(*s.seconds));
  a.write("history", c10::IValue(history_csv(*s.history)));
  a.write("accumulated", c10::IValue(csv_row(*s.acc, 17)));
  a.write("accumulated_steps", c10::IValue(static_cast<int64_t>(*s.acc_n)));
  a.write("schedule", c10::IValue(s.schedule->text()));
  save_archive_atomically(a, path);
}

void load_checkpoint(const std::string& path, const State& s) {
  if (!std::filesystem::is_regular_file(path))
    throw Error(ErrorCode::kInput, "--resume: no checkpoint '" + path + "' (start without --resume)");
  torch::serialize::InputArchive a, model, reg, opt, reg_opt;
  try {
    a.load_from(path);
    if (!a.try_read("model", model) || !a.try_read("regressor", reg) || !a.try_read("optimizer", opt) ||
        !a.try_read("regressor_optimizer", reg_opt))
      throw Error(ErrorCode::kModel, "'" + path + "' is not an appearance training checkpoint");
    AppearanceModel stored = read_appearance_model(model, path);
    AppearanceOptions want = s.model->options, got = stored.options;
    want.training.steps = got.training.steps = 0;  // the step count may change between sittings
    if (to_yaml(want) != to_yaml(got))
      throw Error(ErrorCode::kConfig, "'" + path + "' was made with other options; resume with the same config "
                                      "(only training.steps may change) or start afresh");
    // Into the live modules, so the optimisers keep pointing at the parameters they update.
    torch::serialize::InputArchive net;
    model.read("net", net);
    s.model->net->load(net);
    s.model->trained_on = stored.trained_on;
    s.model->gamma_kl = stored.gamma_kl;
    s.model->steps_trained = stored.steps_trained;
    (*s.regressor)->load(reg);
    s.optimizer->load(opt);
    s.regressor_optimizer->load(reg_opt);
    c10::IValue v;
    a.read("step", v), *s.step = v.toInt();
    a.read("seconds", v), *s.seconds = v.toDouble();
    a.read("history", v), *s.history = parse_history(v.toStringRef());
    a.read("accumulated", v);
    const std::vector<StepRecord> acc = parse_history(csv_header() + "\n" + v.toStringRef() + "\n");
    if (acc.size() == 1) *s.acc = acc[0];
    a.read("accumulated_steps", v), *s.acc_n = static_cast<int>(v.toInt());
    if (a.try_read("schedule", v)) s.schedule->parse(v.toStringRef());
  } catch (const c10::Error& e) {
    throw Error(ErrorCode::kModel, "'" + path + "': unreadable checkpoint: " + e.what_without_backtrace());
  }
}

cv::Mat tile(const torch::Tensor& img01) {  // [3, S, S] RGB [0, 1] -> BGR
  return to_bgr(img01 * 2 - 1);
}

// Rows: appearance | stickman | (the part warp, with network.warp_appearance) | output | truth,
// one column per frame.
cv::Mat preview_grid(AppearanceModel& model, const detail::PairBatch& b) {
  torch::NoGradGuard no_grad;
  model.net->eval();
  const Posterior q = model.net->encode(b.appearance, b.appearance_stickman);
  const torch::Tensor out = model.net->decode(b.target_shape, q.sample(false));
  model.net->train();
  const auto [pred, truth] = composites(out, b.target, b.target_mask);
  const int64_t cs = b.target_stickman.size(1);
  const bool warp = b.target_shape.size(1) > cs;
  std::vector<cv::Mat> rows;
  for (int r = 0; r < 5; ++r) {
    if (r == 2 && !warp) continue;
    std::vector<cv::Mat> cols;
    for (int64_t i = 0; i < b.target.size(0); ++i) {
      torch::Tensor t;
      if (r == 0) t = (b.appearance[i] + 1) / 2;
      if (r == 1) t = b.target_stickman[i].narrow(0, 0, 3);
      if (r == 2) t = (b.target_shape[i].narrow(0, cs, 3) + 1) / 2;
      if (r == 3) t = pred[i];
      if (r == 4) t = truth[i];
      cols.push_back(tile(t));
    }
    cv::Mat row;
    cv::hconcat(cols, row);
    rows.push_back(row);
  }
  cv::Mat grid;
  cv::vconcat(rows, grid);
  return grid;
}

// The look term's swaps for one step, drawn over the whole batch (so every process draws the same):
// {k, j} = decode pair k's appearance code with the stickman of pair j's target, a frame of another
// person. At most `count`, each k once; none when the batch holds one person only.
std::vector<std::pair<int, int>> draw_look_swaps(const PersonDataset& data, const std::vector<std::pair<int, int>>& pairs,
                                                 int count, std::mt19937_64& rng) {
  std::vector<std::pair<int, int>> swaps;
  const int n = static_cast<int>(pairs.size());
  for (int k = 0; k < n && static_cast<int>(swaps.size()) < count; ++k) {
    std::vector<int> others;
    for (int j = 0; j < n; ++j)
      if (data.frames[pairs[j].first].person != data.frames[pairs[k].second].person) others.push_back(j);
    if (others.empty()) continue;
    swaps.emplace_back(k, others[std::uniform_int_distribution<size_t>(0, others.size() - 1)(rng)]);
  }
  return swaps;
}

// The appearance encoder's features (VUNet::appearance_features) of each pair's appearance frame,
// computed once per frame: with the encoder frozen and the frames unaugmented they depend on the
// frame alone. Computed without dropout, as rendering sees them. 40 KB a frame at 128².
class FeatureStore {
 public:
  std::vector<torch::Tensor> gather(VUNetImpl& net, const detail::PairBatch& b,
                                    const std::vector<std::pair<int, int>>& pairs) {
    std::vector<int64_t> missing;
    for (size_t i = 0; i < pairs.size(); ++i)
      if (!stored_.count(pairs[i].second) &&
          std::none_of(missing.begin(), missing.end(), [&](int64_t m) { return pairs[m].second == pairs[i].second; }))
        missing.push_back(static_cast<int64_t>(i));
    if (!missing.empty()) {
      torch::NoGradGuard no_grad;
      const bool was_training = net.is_training();
      net.eval();
      const torch::Tensor idx = torch::tensor(missing, torch::kLong);
      const std::vector<torch::Tensor> f =
          net.appearance_features(b.appearance.index_select(0, idx), b.appearance_stickman.index_select(0, idx));
      if (was_training) net.train();
      for (size_t m = 0; m < missing.size(); ++m) {
        std::vector<torch::Tensor>& one = stored_[pairs[missing[m]].second];
        for (const torch::Tensor& fk : f) one.push_back(fk.narrow(0, static_cast<int64_t>(m), 1).clone());
      }
    }
    std::vector<torch::Tensor> out;
    for (size_t k = 0; k < stored_.at(pairs.front().second).size(); ++k) {
      std::vector<torch::Tensor> rows;
      for (const auto& p : pairs) rows.push_back(stored_.at(p.second)[k]);
      out.push_back(torch::cat(rows, 0));
    }
    return out;
  }

 private:
  std::unordered_map<int, std::vector<torch::Tensor>> stored_;  // appearance frame -> per latent scale [1, C, r, r]
};

}  // namespace

std::string csv_header() { return "step,lr,loss,l1,perceptual,alpha_bce,kl,regressor,look,gamma_kl,test_l1,seconds"; }

std::string csv_row(const StepRecord& r, int precision) {
  std::ostringstream s;
  s.precision(precision);
  s << r.step << "," << r.lr << "," << r.loss << "," << r.l1 << "," << r.perceptual << "," << r.alpha << "," << r.kl
    << "," << r.regressor << "," << r.look << "," << r.gamma_kl << "," << r.test_l1 << "," << r.seconds;
  return s.str();
}

double dual_step(double gamma, double kl_nats, double budget_nats, double lr) {
  return std::max(0.0, gamma + lr * (kl_nats - budget_nats));
}

double held_out_l1(AppearanceModel& model, const PersonDataset& data, int max_frames) {
  torch::NoGradGuard no_grad;
  const bool was_training = model.net->is_training();
  model.net->eval();
  const std::vector<int> held = data.indices(true);
  if (held.empty()) return -1;
  std::vector<std::pair<int, int>> pairs;
  const int n = std::min<int>(max_frames, static_cast<int>(held.size()));
  for (int k = 0; k < n; ++k) {
    const int t = held[static_cast<size_t>(k) * held.size() / n];
    const std::vector<int> train = data.indices(false, data.frames[t].person);
    if (train.empty()) continue;
    pairs.emplace_back(t, train[train.size() / 2]);
  }
  double sum = 0;
  int64_t count = 0;
  FeatureStore features;  // the pairs share their appearance frames (one per person): each encoded once
  const bool branch = model.options.network.appearance_branch;
  for (size_t i = 0; i < pairs.size(); i += 8) {
    const std::vector<std::pair<int, int>> chunk(pairs.begin() + i, pairs.begin() + std::min(pairs.size(), i + 8));
    const detail::PairBatch b = make_pair_batch(data, chunk, std::vector<detail::Augment>(chunk.size()), model.options);
    const Posterior q = branch ? model.net->posterior(features.gather(*model.net, b, chunk)) : Posterior{};
    const auto [pred, truth] = composites(model.net->decode(b.target_shape, q.sample(false)), b.target, b.target_mask);
    sum += (pred - truth).abs().mean().item<double>() * chunk.size();
    count += chunk.size();
  }
  if (was_training) model.net->train();
  return count ? sum / count : -1;
}

TrainResult train_appearance(AppearanceModel model, const PersonDataset& data, const TrainerSettings& settings,
                             const TrainerCallbacks& callbacks) {
  require_resolution(model, data.crop_size, "the person dataset", "training");
  const AppearanceOptions& o = model.options;
  const TrainingOptions& t = o.training;
  const ObjectiveOptions& obj = o.objective;
  const bool branch = o.network.appearance_branch;
  const auto frozen = [&](const char* part) {
    return std::find(t.frozen.begin(), t.frozen.end(), part) != t.frozen.end();
  };
  // Frozen parts take no gradient: autograd then skips the backward of whatever lies below the
  // lowest trained layer (the shape encoder, the decoder's coarse scales) entirely.
  int frozen_from_scale = -1;  // "decoder:K": scales K and coarser, with the latent heads
  for (const std::string& f : t.frozen)
    if (f.rfind("decoder:", 0) == 0) frozen_from_scale = std::stoi(f.substr(8));
  static const std::regex scale_module(R"(^(?:dec(\d+)_\d+|up(\d+))\.)"), latent_module(R"(^(?:head|dec_in)\d+\.)");
  int64_t trained = 0, all = 0;
  for (const auto& p : model.net->named_parameters()) {
    const std::string& key = p.key();
    bool off = (frozen("shape") && key.rfind("shape.", 0) == 0) ||
               (frozen("appearance") && key.rfind("appearance.", 0) == 0);
    std::smatch m;
    if (frozen_from_scale >= 0 && std::regex_search(key, m, scale_module))
      off = off || std::stoi(m[1].matched ? m[1].str() : m[2].str()) >= frozen_from_scale;
    if (frozen_from_scale >= 0 && std::regex_search(key, latent_module)) off = true;
    if (off) p.value().set_requires_grad(false);
    all += p.value().numel(), trained += off ? 0 : p.value().numel();
  }
  if (!t.frozen.empty()) spdlog::debug("training.frozen: {} of {} weights trained", trained, all);
  // The adversary trains against the appearance encoder: with it frozen, there is nothing to push.
  const bool adversary = branch && obj.regressor_weight > 0 && !frozen("appearance");
  const std::vector<int> train_frames = data.indices(false);
  const bool several_people = std::any_of(train_frames.begin(), train_frames.end(), [&](int f) {
    return data.frames[f].person != data.frames[train_frames.front()].person;
  });
  const bool look_on = branch && obj.look_weight > 0 && several_people;
  if (branch && obj.look_weight > 0 && !several_people)
    spdlog::warn("objective.look_weight = {}: the data holds one person, so the look term is off", obj.look_weight);
  // A frozen appearance encoder on unaugmented frames: its features are stored per frame (FeatureStore),
  // about 13 % of a step's time saved (docs/results/fit.md).
  const bool cache_features = branch && frozen("appearance") && !t.augment_flip && t.augment_color == 0 &&
                              t.augment_hue == 0 && t.augment_stretch == 0;
  FeatureStore features;
  detail::PairSampler sampler(data);
  const PerceptualLoss perceptual(obj, settings.models_dir);
  model.net->train();
  model.net->set_channels_last(channels_last_for_training(t));
  spdlog::debug("training.memory_format = {}: activations {}", t.memory_format,
                model.net->channels_last() ? "channels-last" : "NCHW");
  torch::manual_seed(t.seed);
  KeypointRegressor regressor(*model.net);
  torch::optim::Adam optimizer(model.net->parameters(), torch::optim::AdamOptions(t.lr).betas({t.beta1, t.beta2}));
  torch::optim::Adam reg_optimizer(regressor->parameters(), torch::optim::AdamOptions(obj.regressor_lr));
  model.steps_trained = 0;
  int64_t step = 0;
  double seconds_before = 0;
  std::vector<StepRecord> history;
  StepRecord acc;
  int acc_n = 0;
  Schedule schedule;
  const TrainerSettings::Plateau& plateau = settings.plateau;
  const State state{&model, &regressor, &optimizer, &reg_optimizer, &step, &seconds_before, &history, &acc, &acc_n, &schedule};
  if (settings.resume) {
    load_checkpoint(settings.checkpoint, state);
    model.net->train();
    spdlog::info("resumed from '{}' at step {}", settings.checkpoint, step);
  }
  // A fixed held-out (else training) batch for the preview grids.
  std::vector<std::pair<int, int>> preview;
  {
    std::vector<int> held = data.indices(true);
    if (held.empty()) held = data.indices(false);
    for (int k = 0; k < std::min<int>(6, static_cast<int>(held.size())); ++k) {
      const int f = held[static_cast<size_t>(k) * held.size() / std::min<size_t>(6, held.size())];
      const std::vector<int> train = data.indices(false, data.frames[f].person);
      preview.emplace_back(f, train[train.size() / 2]);
    }
  }
  const detail::PairBatch preview_batch =
      make_pair_batch(data, preview, std::vector<detail::Augment>(preview.size()), o);

  const auto start = Clock::now();
  auto elapsed_s = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  const training::DataParallel& par = settings.parallel;
  const bool main_process = par.is_main();
  if (t.batch < par.world)
    throw Error(ErrorCode::kConfig, "training.batch = " + std::to_string(t.batch) + " is less than the " +
                                        std::to_string(par.world) + " processes");
  const auto [lo, hi] = par.slice(t.batch);
  const int64_t B = hi - lo;
  const double share = static_cast<double>(B) / t.batch;  // of every batch mean
  // This slice's perceptual normalisers -> the whole batch's.
  PerceptualLoss::Means whole_batch_means;
  if (par.world > 1)
    whole_batch_means = [&](std::vector<double>& m) {
      for (double& v : m) v *= share;
      par.sum(m);
    };
  int64_t sitting_steps = 0;
  // Where a step's time goes (logged at debug level with each record): batch, encode, regressor,
  // forward+losses, backward, optimiser.
  double phase_s[6] = {};
  auto phase_clock = Clock::now();
  auto phase = [&](int k) {
    const auto now = Clock::now();
    phase_s[k] += std::chrono::duration<double>(now - phase_clock).count();
    phase_clock = now;
  };
  bool stopped = false, out_of_time = false;  // out_of_time: decided by all processes at the last step
  // The plateau schedule's end: the anneal's last step.
  auto annealed = [&] { return schedule.anneal_from >= 0 && step >= schedule.anneal_from + schedule.anneal_steps; };
  auto start_anneal = [&](const char* why) {
    const double a = plateau.anneal_fraction;
    schedule.anneal_from = step;
    schedule.anneal_steps = std::max<int64_t>(1, std::llround(a / (1 - a) * static_cast<double>(step)));
    schedule.why = why;
    spdlog::debug("plateau schedule: the anneal starts at step {} ({}), {} steps", step, why, schedule.anneal_steps);
  };
  while (step < t.steps && !annealed()) {
    if (par.world == 1)
      out_of_time = (settings.minutes > 0 && elapsed_s() >= settings.minutes * 60) ||
                    (settings.stop_requested && settings.stop_requested());
    if (out_of_time || (settings.stop_after > 0 && sitting_steps >= settings.stop_after)) {
      stopped = true;
      break;
    }
    // Everything random in this step comes from (seed, step): the batch, its augmentation and ε
    // for the whole batch; dropout from the global generator (and the process's rank).
    const uint64_t step_seed = t.seed * 1000003ULL + static_cast<uint64_t>(step);
    std::mt19937_64 rng(step_seed);
    torch::manual_seed(step_seed + 7919ULL * static_cast<uint64_t>(par.rank));
    auto pairs = sampler.draw(t.batch, rng);
    std::vector<detail::Augment> aug(pairs.size());
    for (detail::Augment& a : aug) {
      a.flip = t.augment_flip && (rng() & 1);
      if (t.augment_color > 0) {
        std::uniform_real_distribution<float> u(-t.augment_color, t.augment_color);
        a.gain = 1 + u(rng), a.offset = u(rng);
      }
      if (t.augment_hue > 0 && std::uniform_real_distribution<double>(0, 1)(rng) < t.augment_hue)
        a.hue_deg = std::uniform_real_distribution<float>(20, 340)(rng);
      if (t.augment_stretch > 0) {
        std::uniform_real_distribution<float> u(1 - t.augment_stretch, 1 + t.augment_stretch);
        a.target_stretch = {u(rng), u(rng)};
        a.appearance_stretch = {u(rng), u(rng)};
      }
    }
    phase_clock = Clock::now();
    const std::vector<std::pair<int, int>> swaps =
        look_on ? draw_look_swaps(data, pairs, std::min(obj.look_pairs, t.batch), rng) : std::vector<std::pair<int, int>>{};
    // This process's swaps: the code of a local pair, the stickman of any pair's target.
    std::vector<int64_t> swap_codes;
    std::vector<std::pair<int, int>> swap_partners;
    std::vector<detail::Augment> swap_aug;
    for (const auto& [k, j] : swaps)
      if (k >= lo && k < hi) swap_codes.push_back(k - lo), swap_partners.push_back(pairs[j]), swap_aug.push_back(aug[j]);
    pairs = std::vector<std::pair<int, int>>(pairs.begin() + lo, pairs.begin() + hi);
    aug = std::vector<detail::Augment>(aug.begin() + lo, aug.begin() + hi);
    const detail::PairBatch b = make_pair_batch(data, pairs, aug, o);
    double lr = t.lr * (1 - (1 - t.lr_end_fraction) * double(step) / t.steps);
    if (plateau.eval_every > 0) {  // held until the anneal, then linear to lr_end_fraction over it
      if (schedule.anneal_from < 0) {
        const double a = plateau.anneal_fraction;
        if (step >= std::llround((1 - a) * t.steps)) start_anneal("step budget");
        else if (settings.minutes > 0 && seconds_before + elapsed_s() >= (1 - a) * settings.minutes * 60)
          start_anneal("time budget");
      }
      lr = t.lr;
      if (schedule.anneal_from >= 0)
        lr = t.lr * (1 - (1 - t.lr_end_fraction) * double(step - schedule.anneal_from) / schedule.anneal_steps);
    }
    for (auto& g : optimizer.param_groups()) static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);
    phase(0);

    Posterior q = cache_features ? model.net->posterior(features.gather(*model.net, b, pairs))
                                 : model.net->encode(b.appearance, b.appearance_stickman);
    std::vector<torch::Tensor> eps;
    if (branch) {
      auto gen = at::detail::createCPUGenerator(step_seed);
      for (const torch::Tensor& m : q.mean) {
        std::vector<int64_t> shape = m.sizes().vec();
        shape[0] = t.batch;
        eps.push_back(at::randn(shape, gen).narrow(0, lo, B));
      }
    }
    phase(1);
    // 2. the adversary's own steps, on the means as they are now
    if (adversary) {
      std::vector<torch::Tensor> means;
      for (const torch::Tensor& m : q.mean) means.push_back(m.detach());
      for (int k = 0; k < obj.regressor_steps; ++k) {
        reg_optimizer.zero_grad();
        const torch::Tensor l = F::mse_loss(regressor(means), b.appearance_joints);
        (l * share).backward();
        par.sync_gradients(regressor->parameters());
        reg_optimizer.step();
      }
    }
    phase(2);
    // 3. the renderer
    optimizer.zero_grad();
    const std::vector<torch::Tensor> z = branch ? q.sample(eps) : q.sample(false);
    const torch::Tensor out = model.net->decode(b.target_shape, z);
    const auto [pred, truth] = composites(out, b.target, b.target_mask);
    Losses L;
    L.l1 = (pred - truth).abs().mean();
    L.perceptual = perceptual(pred, truth, whole_batch_means);
    L.alpha = o.network.alpha ? F::binary_cross_entropy_with_logits(out.narrow(1, 3, 1), b.target_mask)
                              : torch::zeros({});
    L.kl = branch ? q.kl().mean() : torch::zeros({});
    L.regressor = torch::zeros({});
    L.look = torch::zeros({});
    L.total = obj.l1_weight * L.l1 + L.perceptual + obj.alpha_weight * L.alpha;
    if (!swaps.empty()) {
      // Sum over this process's swaps / all swaps / share: after the (· share) below, the processes'
      // gradients add up to the whole batch's mean, as for the other terms.
      torch::Tensor sum = torch::zeros({});
      if (!swap_codes.empty()) {
        const torch::Tensor idx = torch::tensor(swap_codes, torch::kLong);
        std::vector<torch::Tensor> zs;
        for (const torch::Tensor& zk : z) zs.push_back(zk.index_select(0, idx));
        const detail::PairBatch pb = make_pair_batch(data, swap_partners, swap_aug, o);
        const torch::Tensor partner = pb.target_stickman;
        // With the part warp, the swap's shape input warps pair k's appearance (not the partner's).
        std::vector<cv::Mat> looks;
        std::vector<BodyKeypoints> look_joints;
        for (int64_t k : swap_codes) looks.push_back(b.appearance_crops[k]), look_joints.push_back(b.appearance_keypoints[k]);
        const torch::Tensor shape = decoder_shape_input(o, pb.target_keypoints, looks, look_joints);
        const torch::Tensor render = over_grey(model.net->decode(shape, zs));
        const torch::Tensor app = (b.appearance.index_select(0, idx) + 1) / 2;
        const torch::Tensor app_parts = b.appearance_stickman.index_select(0, idx) * b.appearance_mask.index_select(0, idx);
        sum = look_loss(render, partner, app, app_parts).sum();
      }
      L.look = sum / (static_cast<double>(swaps.size()) * share);
      L.total = L.total + obj.look_weight * L.look;
    }
    if (branch && step >= obj.kl_start_step) L.total = L.total + model.gamma_kl * L.kl;
    if (adversary) {
      // The adversary reads the appearance frame's code and is judged against that frame's own
      // pose; ψ's gradients from this term are discarded (zero_grad before its own steps).
      // −w·min(L_reg, clamp), the clamp decided on the whole batch's L_reg: while it is below the
      // clamp the gradient is −w·dL_reg, above it none (the term is then the constant −w·clamp).
      L.regressor = F::mse_loss(regressor(q.mean), b.appearance_joints);
      std::vector<double> whole = {L.regressor.item<double>() * share};
      par.sum(whole);
      const torch::Tensor term = whole[0] < obj.regressor_clamp ? L.regressor : L.regressor.detach() * 0 + obj.regressor_clamp;
      L.total = L.total - obj.regressor_weight * term;
    }
    phase(3);
    (L.total * share).backward();
    par.sync_gradients(model.net->parameters());
    phase(4);
    optimizer.step();
    phase(5);
    // The step's numbers over the whole batch (each process's share summed), and whether any
    // process has run out of time (then all stop before the next step).
    std::vector<double> numbers = {L.total.item<double>(), L.l1.item<double>(), L.perceptual.item<double>(),
                                   L.alpha.item<double>(), L.kl.item<double>(), L.regressor.item<double>(),
                                   L.look.item<double>()};
    if (par.world > 1) {
      for (double& v : numbers) v *= share;
      const bool stop = (settings.minutes > 0 && elapsed_s() >= settings.minutes * 60) ||
                        (settings.stop_requested && settings.stop_requested());
      numbers.push_back(stop ? 1.0 : 0.0);
      par.sum(numbers);
      out_of_time = numbers.back() > 0;
    }
    // 4. the dual step on γ
    const double kl = numbers[4];
    if (branch && step >= obj.kl_start_step)
      model.gamma_kl = dual_step(model.gamma_kl, kl, obj.info_budget_nats, obj.dual_lr);
    ++step, ++sitting_steps;
    model.steps_trained = step;

    acc.loss += numbers[0], acc.l1 += numbers[1], acc.perceptual += numbers[2];
    acc.alpha += numbers[3], acc.kl += kl, acc.regressor += numbers[5], acc.look += numbers[6], ++acc_n;
    if (callbacks.progress && main_process) callbacks.progress(step, t.steps);
    const bool last = step == t.steps || annealed();
    const bool evaluate = t.eval_every > 0 && (step % t.eval_every == 0 || last);
    if (step % settings.record_every == 0 || last || evaluate) {
      StepRecord r;
      r.step = step, r.lr = lr, r.gamma_kl = model.gamma_kl, r.seconds = seconds_before + elapsed_s();
      r.loss = acc.loss / acc_n, r.l1 = acc.l1 / acc_n, r.perceptual = acc.perceptual / acc_n;
      r.alpha = acc.alpha / acc_n, r.kl = acc.kl / acc_n, r.regressor = acc.regressor / acc_n, r.look = acc.look / acc_n;
      if (evaluate && main_process) r.test_l1 = held_out_l1(model, data, 48);
      spdlog::debug("steps to {}: s/step batch {:.2f}, encode {:.2f}, regressor {:.2f}, forward {:.2f}, backward {:.2f}, "
                    "optimiser {:.2f}", step, phase_s[0] / acc_n, phase_s[1] / acc_n, phase_s[2] / acc_n,
                    phase_s[3] / acc_n, phase_s[4] / acc_n, phase_s[5] / acc_n);
      std::fill(std::begin(phase_s), std::end(phase_s), 0.0);
      history.push_back(r);
      acc = StepRecord{}, acc_n = 0;
      if (callbacks.record && main_process) callbacks.record(history);
    }
    // The plateau check (all processes decide alike: the main one's number, shared).
    if (plateau.eval_every > 0 && schedule.anneal_from < 0 && step % plateau.eval_every == 0) {
      std::vector<double> l1 = {main_process ? held_out_l1(model, data, plateau.frames) : 0.0};
      if (par.world > 1) par.sum(l1);
      if (l1[0] >= 0) {  // -1: no held-out frames, nothing to judge by (the budgets end the fit)
        if (schedule.best < 0 || l1[0] < schedule.best * (1 - plateau.min_gain))
          schedule.best = l1[0], schedule.since_best = 0;
        else
          ++schedule.since_best;
        if (callbacks.held_out && main_process) callbacks.held_out(step, l1[0]);
        if (schedule.since_best >= plateau.patience) start_anneal("plateau");
      }
    }
    if (callbacks.grid && main_process && t.grid_every > 0 && (step % t.grid_every == 0 || last))
      callbacks.grid(step, preview_grid(model, preview_batch));
    if (!settings.checkpoint.empty() && main_process && (step % t.checkpoint_every == 0)) {
      double s = seconds_before + elapsed_s();
      const State now{&model, &regressor, &optimizer, &reg_optimizer, &step, &s, &history, &acc, &acc_n, &schedule};
      save_checkpoint(settings.checkpoint, now);
    }
  }
  if (stopped && !settings.checkpoint.empty() && main_process) {
    double s = seconds_before + elapsed_s();
    const State now{&model, &regressor, &optimizer, &reg_optimizer, &step, &s, &history, &acc, &acc_n, &schedule};
    save_checkpoint(settings.checkpoint, now);
  }
  model.eval();
  TrainResult result;
  result.model = std::move(model);
  result.complete = step >= t.steps || annealed();
  result.history = std::move(history);
  result.anneal_from = schedule.anneal_from;
  result.anneal_why = schedule.why;
  return result;
}

}  // namespace reenact::appearance
