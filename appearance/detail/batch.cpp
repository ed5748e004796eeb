#include "appearance/detail/batch.h"

#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "appearance/appearance_model.h"
#include "appearance/part_warp.h"
#include "appearance/stickman.h"
#include "io/core/error.h"

namespace reenact::appearance::detail {
namespace {

// Scaled about the centre by (sx, sy); what comes in from outside the crop is black (no person),
// as the crop itself pads beyond the video.
cv::Mat stretched(const cv::Mat& image, const Eigen::Vector2f& s, int interpolation) {
  const double c = image.cols / 2.0;
  const cv::Matx23d m(s.x(), 0, c * (1 - s.x()), 0, s.y(), c * (1 - s.y()));
  cv::Mat out;
  cv::warpAffine(image, out, m, image.size(), interpolation, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  return out;
}

BodyKeypoints stretched(BodyKeypoints k, const Eigen::Vector2f& s, int size) {
  const Eigen::Vector2f c(size / 2.0f, size / 2.0f);
  for (Eigen::Vector2f& p : k.px) p = c + (p - c).cwiseProduct(s);
  return k;
}

// Hue turned by `degrees` (OpenCV's 8-bit hue: 0..179 for 0..358°); saturation and value kept.
cv::Mat hue_turned(const cv::Mat& bgr, float degrees) {
  cv::Mat hsv;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  const int shift = static_cast<int>(std::lround(degrees / 2)) % 180;
  const int add = shift < 0 ? shift + 180 : shift;
  for (int y = 0; y < hsv.rows; ++y) {
    cv::Vec3b* row = hsv.ptr<cv::Vec3b>(y);
    for (int x = 0; x < hsv.cols; ++x) row[x][0] = static_cast<uchar>((row[x][0] + add) % 180);
  }
  cv::Mat out;
  cv::cvtColor(hsv, out, cv::COLOR_HSV2BGR);
  return out;
}

}  // namespace

PairSampler::PairSampler(const PersonDataset& data, double min_apart_s) : data_(data) {
  train_ = data.indices(false);
  for (int t : train_) {
    std::vector<int> far, any;
    for (int a : data.indices(false, data.frames[t].person)) {
      if (a == t) continue;
      any.push_back(a);
      if (std::abs(data.frames[a].pts_s - data.frames[t].pts_s) >= min_apart_s) far.push_back(a);
    }
    partners_.push_back(far.empty() ? any : far);
  }
  for (size_t i = 0; i < train_.size(); ++i)
    if (partners_[i].empty())
      throw Error(ErrorCode::kInput, "person '" + data.videos[data.frames[train_[i]].person].path +
                                         "' has a single training frame: no appearance/target pairs");
  if (train_.empty()) throw Error(ErrorCode::kInput, "the person dataset has no training frames");
}

std::vector<std::pair<int, int>> PairSampler::draw(int batch, std::mt19937_64& rng) const {
  std::vector<std::pair<int, int>> out;
  for (int b = 0; b < batch; ++b) {
    const size_t i = std::uniform_int_distribution<size_t>(0, train_.size() - 1)(rng);
    const std::vector<int>& p = partners_[i];
    out.emplace_back(train_[i], p[std::uniform_int_distribution<size_t>(0, p.size() - 1)(rng)]);
  }
  return out;
}

torch::Tensor joints_tensor(const std::vector<BodyKeypoints>& joints, int size) {
  torch::Tensor t = torch::empty({static_cast<int64_t>(joints.size()), 34});
  auto a = t.accessor<float, 2>();
  for (size_t b = 0; b < joints.size(); ++b)
    for (int j = 0; j < 17; ++j) {
      a[b][2 * j] = joints[b].px[j].x() / size * 2 - 1;
      a[b][2 * j + 1] = joints[b].px[j].y() / size * 2 - 1;
    }
  return t;
}

PairBatch make_pair_batch(const PersonDataset& data, const std::vector<std::pair<int, int>>& pairs,
                          const std::vector<Augment>& augment, const AppearanceOptions& options) {
  const StickmanOptions& stickman = options.stickman;
  const int S = data.crop_size;
  std::vector<cv::Mat> target, mask, target_stick, appearance, appearance_stick, appearance_mask;
  std::vector<BodyKeypoints> target_joints, appearance_joints;
  for (size_t b = 0; b < pairs.size(); ++b) {
    const PersonFrame& t = data.frames[pairs[b].first];
    const PersonFrame& a = data.frames[pairs[b].second];
    const Augment& g = augment[b];
    // New buffers for every change: the dataset's frames are shared and must stay as they are.
    cv::Mat ti = t.image, tm = t.mask, ai = a.image, am = a.mask;
    BodyKeypoints tj = t.joints, aj = a.joints;
    if (g.flip) {
      cv::Mat fi, fm, fa, fam;
      cv::flip(ti, fi, 1), cv::flip(tm, fm, 1), cv::flip(ai, fa, 1), cv::flip(am, fam, 1);
      ti = fi, tm = fm, ai = fa, am = fam;
      tj = tj.mirrored(S), aj = aj.mirrored(S);
    }
    if (g.target_stretch != Eigen::Vector2f(1, 1)) {
      ti = stretched(ti, g.target_stretch, cv::INTER_LINEAR), tm = stretched(tm, g.target_stretch, cv::INTER_LINEAR);
      tj = stretched(tj, g.target_stretch, S);
    }
    if (g.appearance_stretch != Eigen::Vector2f(1, 1)) {
      ai = stretched(ai, g.appearance_stretch, cv::INTER_LINEAR), am = stretched(am, g.appearance_stretch, cv::INTER_LINEAR);
      aj = stretched(aj, g.appearance_stretch, S);
    }
    if (g.hue_deg != 0) ti = hue_turned(ti, g.hue_deg), ai = hue_turned(ai, g.hue_deg);
    if (g.gain != 1 || g.offset != 0) {
      cv::Mat ci, ca;
      ti.convertTo(ci, CV_8UC3, g.gain, g.offset * 255);
      ai.convertTo(ca, CV_8UC3, g.gain, g.offset * 255);
      ti = ci, ai = ca;
    }
    target.push_back(ti), mask.push_back(tm), appearance.push_back(ai), appearance_mask.push_back(am);
    target_stick.push_back(draw_stickman(tj, S, stickman));
    appearance_stick.push_back(draw_stickman(aj, S, stickman));
    target_joints.push_back(tj);
    appearance_joints.push_back(aj);
  }
  PairBatch out;
  out.target = image_tensor(target), out.target_mask = mask_tensor(mask);
  out.target_stickman = stickman_tensor(target_stick), out.target_joints = joints_tensor(target_joints, S);
  out.target_shape = out.target_stickman;
  if (options.network.warp_appearance) {
    std::vector<cv::Mat> warps;
    for (size_t b = 0; b < pairs.size(); ++b) warps.push_back(warp_parts(appearance[b], appearance_joints[b], target_joints[b], S));
    out.target_shape = torch::cat({out.target_stickman, part_warp_tensor(warps)}, 1);
  }
  out.appearance = image_tensor(appearance), out.appearance_stickman = stickman_tensor(appearance_stick);
  out.appearance_joints = joints_tensor(appearance_joints, S), out.appearance_mask = mask_tensor(appearance_mask);
  out.appearance_crops = std::move(appearance);
  out.appearance_keypoints = std::move(appearance_joints), out.target_keypoints = std::move(target_joints);
  return out;
}

}  // namespace reenact::appearance::detail
