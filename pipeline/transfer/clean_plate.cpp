#include "pipeline/transfer/clean_plate.h"

#include <algorithm>

#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>
#include <opencv2/xphoto/inpainting.hpp>

#include "io/core/error.h"
#include "pipeline/transfer/patch_fill.h"

namespace reenact::pipeline {

void CleanPlateOptions::validate() const {
  if (mask_dilation_px < 0 || mask_dilation_px > 200)
    throw Error(ErrorCode::kConfig, "clean plate mask_dilation_px = " + std::to_string(mask_dilation_px) + ": must be in [0, 200]");
  if (min_samples < 1) throw Error(ErrorCode::kConfig, "clean plate min_samples must be >= 1");
  if (!(inpaint_radius_px > 0)) throw Error(ErrorCode::kConfig, "clean plate inpaint_radius_px must be > 0");
  if (reliable_samples < 1) throw Error(ErrorCode::kConfig, "clean plate reliable_samples must be >= 1");
  if (!(fsr_min_ring_gradient >= 0)) throw Error(ErrorCode::kConfig, "clean plate fsr_min_ring_gradient must be >= 0");
  if (!(shadow_close_fraction >= 0 && shadow_close_fraction <= 2))
    throw Error(ErrorCode::kConfig, "clean plate shadow_close_fraction must be in [0, 2]");
  if (!(plain_edge_share >= 0 && plain_edge_share <= 1))
    throw Error(ErrorCode::kConfig, "clean plate plain_edge_share must be in [0, 1]");
}

namespace {
void continue_edges(cv::Mat& bgr, const cv::Mat& unknown, const CleanPlateOptions& options);
double lift_shadows(cv::Mat& bgr, const cv::Mat& covered, double person_px, const CleanPlateOptions& options);
}

CleanPlate build_clean_plate(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& masks,
                             const CleanPlateOptions& options, const std::vector<cv::Mat>& seen) {
  options.validate();
  if (frames.empty()) throw Error(ErrorCode::kInput, "clean plate: no frames");
  if (masks.size() != frames.size()) throw Error(ErrorCode::kInput, "clean plate: one mask per frame expected");
  if (!seen.empty() && seen.size() != frames.size())
    throw Error(ErrorCode::kInput, "clean plate: one coverage mask per frame expected");
  const cv::Size size = frames[0].size();
  // Free = not person, after dilating the person.
  std::vector<cv::Mat> free(frames.size());
  const cv::Mat disk = cv::getStructuringElement(
      cv::MORPH_ELLIPSE, cv::Size(2 * options.mask_dilation_px + 1, 2 * options.mask_dilation_px + 1));
  for (size_t i = 0; i < frames.size(); ++i) {
    if (frames[i].size() != size || frames[i].type() != CV_8UC3)
      throw Error(ErrorCode::kInput, "clean plate: frame " + std::to_string(i) + " differs in size or type");
    if (masks[i].empty()) {
      free[i] = cv::Mat(size, CV_8U, cv::Scalar(255));
    } else {
      if (masks[i].size() != size || masks[i].type() != CV_8U)
        throw Error(ErrorCode::kInput, "clean plate: mask " + std::to_string(i) + " does not match its frame");
      cv::Mat person;
      cv::dilate(masks[i] > 127, person, disk);
      free[i] = person == 0;
    }
    if (!seen.empty()) {
      if (seen[i].size() != size || seen[i].type() != CV_8U)
        throw Error(ErrorCode::kInput, "clean plate: coverage mask " + std::to_string(i) + " does not match its frame");
      free[i] &= seen[i];
    }
  }
  CleanPlate plate;
  plate.bgr = cv::Mat(size, CV_8UC3, cv::Scalar::all(0));
  plate.holes = cv::Mat(size, CV_8U, cv::Scalar(0));
  cv::Mat trust(size, CV_32F, cv::Scalar(0));
  std::vector<uint8_t> v[3];
  for (auto& c : v) c.reserve(frames.size());
  for (int y = 0; y < size.height; ++y) {
    cv::Vec3b* out = plate.bgr.ptr<cv::Vec3b>(y);
    uint8_t* hole = plate.holes.ptr<uint8_t>(y);
    for (int x = 0; x < size.width; ++x) {
      for (auto& c : v) c.clear();
      for (size_t i = 0; i < frames.size(); ++i) {
        if (!free[i].ptr<uint8_t>(y)[x]) continue;
        const cv::Vec3b& p = frames[i].ptr<cv::Vec3b>(y)[x];
        for (int c = 0; c < 3; ++c) v[c].push_back(p[c]);
      }
      if (static_cast<int>(v[0].size()) < options.min_samples) {
        hole[x] = 255;
        continue;
      }
      trust.ptr<float>(y)[x] = std::min(1.0f, static_cast<float>(v[0].size()) / options.reliable_samples);
      for (int c = 0; c < 3; ++c) {  // per-channel median: robust to the person's leftovers
        auto mid = v[c].begin() + v[c].size() / 2;
        std::nth_element(v[c].begin(), mid, v[c].end());
        out[x][c] = *mid;
      }
    }
  }
  const int holes = cv::countNonZero(plate.holes);
  plate.hole_fraction = static_cast<double>(holes) / size.area();
  if (holes < size.area()) {
    plate.bgr = push_pull_fill(plate.bgr, trust);
    if (options.fill != PlateFill::kPushPull && holes > 0) continue_edges(plate.bgr, trust < 1.0f, options);
  }
  if (options.shadow_close_fraction > 0 && holes < size.area() && edge_share(plate.bgr) < options.plain_edge_share) {
    // Where the person ever was (their dilated mask on any sample), and their height in px.
    cv::Mat covered(size, CV_8U, cv::Scalar(0));
    std::vector<int> heights;
    for (size_t i = 0; i < frames.size(); ++i) {
      covered |= free[i] == 0;
      if (!masks[i].empty() && cv::countNonZero(masks[i] > 127) > 0) heights.push_back(cv::boundingRect(masks[i] > 127).height);
    }
    if (!heights.empty()) {
      std::nth_element(heights.begin(), heights.begin() + heights.size() / 2, heights.end());
      plate.shadow_lift = lift_shadows(plate.bgr, covered, heights[heights.size() / 2], options);
    }
  }
  plate.hole_contrast = region_contrast(plate.bgr, plate.holes);
  plate.hole_texture_ratio = region_texture_ratio(plate.bgr, plate.holes);
  return plate;
}

namespace {

// The patch (or frequency-selective) fill over the push-pull, of `unknown` (every pixel not trusted
// in full). Per region (fragments within 8 px are one): only where edges run up to it — the
// mean Sobel gradient of its 10-px ring; around a plain surface the smooth fill is the right
// answer, and FSR would carry the faint leftovers of the person's outline in the ring inwards (a
// grey band on a studio wall). The regions kept smooth count as known to FSR, which then has
// only the others to fill; the patch fill takes no source from any of them (they are guesses).
void continue_edges(cv::Mat& bgr, const cv::Mat& unknown, const CleanPlateOptions& options) {
  cv::Mat grey, gx, gy, gradient, grouped, labels, stats, centroids;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  cv::Sobel(grey, gx, CV_32F, 1, 0);
  cv::Sobel(grey, gy, CV_32F, 0, 1);
  cv::magnitude(gx, gy, gradient);
  cv::dilate(unknown, grouped, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(17, 17)));
  const int n = cv::connectedComponentsWithStats(grouped, labels, stats, centroids, 8, CV_32S);
  const cv::Mat ring_kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(21, 21));
  const cv::Rect frame(0, 0, bgr.cols, bgr.rows);
  cv::Mat selected(bgr.size(), CV_8U, cv::Scalar(0));
  for (int k = 1; k < n; ++k) {
    const cv::Rect box = cv::Rect(stats.at<int>(k, cv::CC_STAT_LEFT) - 12, stats.at<int>(k, cv::CC_STAT_TOP) - 12,
                                  stats.at<int>(k, cv::CC_STAT_WIDTH) + 24, stats.at<int>(k, cv::CC_STAT_HEIGHT) + 24) &
                         frame;
    const cv::Mat region = unknown(box) & (labels(box) == k);
    cv::Mat ring;
    cv::dilate(region, ring, ring_kernel);
    ring &= ~unknown(box);
    const double edges = cv::countNonZero(ring) > 0 ? cv::mean(gradient(box), ring)[0] : 0;
    if (edges >= options.fsr_min_ring_gradient) selected(box) |= region;
  }
  if (cv::countNonZero(selected) == 0) return;
  if (options.fill == PlateFill::kPatch) {  // every untrusted pixel is a guess: none is a source
    bgr = patch_fill(bgr, selected, unknown, {});
    return;
  }
  // FSR's cost grows faster than the region's area (a 1080×1920 plate: 44 s): a frame is filled at
  // most 1280 px on its longer side (2.5 s there) and the fill upsampled into the region.
  const double scale = std::min(1.0, 1280.0 / std::max(bgr.cols, bgr.rows));
  cv::Mat fsr;
  if (scale < 1) {
    cv::Mat small, small_selected, small_fsr;
    cv::resize(bgr, small, cv::Size(), scale, scale, cv::INTER_AREA);
    cv::resize(selected, small_selected, small.size(), 0, 0, cv::INTER_AREA);
    cv::xphoto::inpaint(small, small_selected == 0, small_fsr, cv::xphoto::INPAINT_FSR_FAST);
    cv::resize(small_fsr, fsr, bgr.size(), 0, 0, cv::INTER_LINEAR);
  } else {
    cv::xphoto::inpaint(bgr, ~selected, fsr, cv::xphoto::INPAINT_FSR_FAST);
  }
  fsr.copyTo(bgr, selected);
}

// The plain backdrop's brightness inside `covered` lifted to its grey closing (an ellipse of
// shadow_close_fraction × person_px: dark features narrower than that go, a step such as the
// wall's foot stays), as a smoothed ratio applied to B, G and R alike (a shadow dims, it does not
// tint), faded in at the region's edge. Returns the mean grey levels added inside `covered`.
double lift_shadows(cv::Mat& bgr, const cv::Mat& covered, double person_px, const CleanPlateOptions& options) {
  const double k = std::max(3.0, options.shadow_close_fraction * person_px);
  // A shadow is smooth: the lift is found on the plate brought down so the kernel is ~31 px (an
  // ellipse closing costs O(kernel) per pixel: 17 s at full size for a 1080p person) and scaled up.
  const double scale = std::min(1.0, 31.0 / k);
  const int ks = std::max(3, static_cast<int>(std::lround(k * scale)) | 1);
  cv::Mat grey, small, small_covered;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  cv::Mat g32;
  grey.convertTo(g32, CV_32F);
  cv::resize(g32, small, cv::Size(), scale, scale, cv::INTER_AREA);
  cv::resize(covered, small_covered, small.size(), 0, 0, cv::INTER_AREA);
  // A closing follows the noise's peaks: on the noise-free grey, and a lift below kNoiseGrey is none.
  constexpr double kNoiseGrey = 2;
  cv::Mat smooth, closed;
  cv::GaussianBlur(small, smooth, cv::Size(), std::max(0.5, 2.0 * scale));
  cv::morphologyEx(smooth, closed, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(ks, ks)));
  cv::Mat target = cv::max(closed - kNoiseGrey, smooth);
  cv::Mat ratio = cv::min(target / cv::max(smooth, 1.0), 1.5);
  cv::GaussianBlur(ratio, ratio, cv::Size(), ks / 6.0);
  cv::Mat weight;
  cv::dilate(small_covered > 0, weight, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(ks / 2 * 2 + 1, ks / 2 * 2 + 1)));
  weight.convertTo(weight, CV_32F, 1.0 / 255);
  cv::GaussianBlur(weight, weight, cv::Size(), ks / 6.0);
  ratio = 1 + (ratio - 1).mul(weight);
  cv::resize(ratio, ratio, bgr.size(), 0, 0, cv::INTER_LINEAR);
  cv::Mat lifted, ratio3;
  bgr.convertTo(lifted, CV_32FC3);
  cv::merge(std::vector<cv::Mat>{ratio, ratio, ratio}, ratio3);
  lifted = lifted.mul(ratio3);
  lifted.convertTo(bgr, CV_8UC3);
  if (cv::countNonZero(covered) == 0) return 0;
  cv::Mat after_grey, raise;
  cv::cvtColor(bgr, after_grey, cv::COLOR_BGR2GRAY);
  cv::subtract(after_grey, grey, raise, cv::noArray(), CV_32F);
  return cv::mean(raise, covered)[0];
}

}  // namespace

double edge_share(const cv::Mat& plate) {
  if (plate.empty()) return 1;
  cv::Mat grey, gx, gy, magnitude;
  if (plate.channels() == 3) cv::cvtColor(plate, grey, cv::COLOR_BGR2GRAY);
  else grey = plate;
  cv::Sobel(grey, gx, CV_32F, 1, 0, 3);
  cv::Sobel(grey, gy, CV_32F, 0, 1, 3);
  cv::magnitude(gx, gy, magnitude);
  return static_cast<double>(cv::countNonZero(magnitude > 40)) / static_cast<double>(grey.total());
}

cv::Mat push_pull_fill(const cv::Mat& bgr, const cv::Mat& weight) {
  // Level 0: the weighted image and its weights; each coarser level their area averages.
  std::vector<cv::Mat> values{cv::Mat()}, weights{weight.clone()};
  cv::Mat w3;
  cv::merge(std::vector<cv::Mat>{weight, weight, weight}, w3);
  bgr.convertTo(values[0], CV_32FC3);
  values[0] = values[0].mul(w3);
  while (values.back().cols > 1 || values.back().rows > 1) {
    const cv::Size next((values.back().cols + 1) / 2, (values.back().rows + 1) / 2);
    cv::Mat v, w;
    cv::resize(values.back(), v, next, 0, 0, cv::INTER_AREA);
    cv::resize(weights.back(), w, next, 0, 0, cv::INTER_AREA);
    values.push_back(v), weights.push_back(w);
  }
  // The coarsest level: its mean where it has weight (a weightless image stays black).
  const double top = weights.back().at<float>(0, 0);
  cv::Mat estimate = top > 1e-6 ? cv::Mat(values.back() / top) : cv::Mat(values.back().size(), CV_32FC3, cv::Scalar::all(0));
  for (int k = static_cast<int>(values.size()) - 2; k >= 0; --k) {
    cv::Mat up;
    cv::resize(estimate, up, values[k].size(), 0, 0, cv::INTER_LINEAR);
    // value = a · (V / W) + (1 − a) · up with a = min(W, 1): where W is a fraction, V / W is the mean
    // of the trusted part, V = W · mean.
    cv::Mat w = cv::min(weights[k], 1.0), w_3, mean, safe;
    cv::merge(std::vector<cv::Mat>{w, w, w}, w_3);
    cv::merge(std::vector<cv::Mat>{weights[k], weights[k], weights[k]}, safe);
    mean = values[k] / cv::max(safe, 1e-6);
    estimate = mean.mul(w_3) + up.mul(cv::Scalar::all(1.0) - w_3);
  }
  // The weightless pixels relaxed towards a harmonic fill (each the mean of its 4 neighbours,
  // Gauss-Seidel from the pyramid's estimate): it meets the pixels around them without a step,
  // where the pyramid's coarse levels would bring in colours from further away.
  std::vector<cv::Point> unknown;
  for (int y = 0; y < weight.rows; ++y)
    for (int x = 0; x < weight.cols; ++x)
      if (weight.at<float>(y, x) <= 0) unknown.emplace_back(x, y);
  if (unknown.size() < static_cast<size_t>(weight.total())) {
    for (int iteration = 0; iteration < 200; ++iteration)
      for (const cv::Point& p : unknown) {
        cv::Vec3f sum(0, 0, 0);
        int n = 0;
        for (const cv::Point d : {cv::Point(1, 0), cv::Point(-1, 0), cv::Point(0, 1), cv::Point(0, -1)}) {
          const cv::Point q = p + d;
          if (q.x < 0 || q.y < 0 || q.x >= estimate.cols || q.y >= estimate.rows) continue;
          sum += estimate.at<cv::Vec3f>(q), ++n;
        }
        estimate.at<cv::Vec3f>(p) = sum / n;
      }
  }
  cv::Mat out;
  estimate.convertTo(out, CV_8UC3);
  return out;
}

namespace {
// The pixels within ring_px of `region` and outside it.
cv::Mat ring_around(const cv::Mat& region, int ring_px) {
  cv::Mat grown;
  cv::dilate(region, grown, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * ring_px + 1, 2 * ring_px + 1)));
  return grown & ~region;
}
}  // namespace

double region_contrast(const cv::Mat& bgr, const cv::Mat& region, int ring_px, const cv::Mat& allowed) {
  if (cv::countNonZero(region) == 0) return 0;
  cv::Mat ring = ring_around(region, ring_px);
  if (!allowed.empty()) ring &= allowed;
  if (cv::countNonZero(ring) == 0) return 0;
  const cv::Scalar a = cv::mean(bgr, region), b = cv::mean(bgr, ring);
  return (std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2])) / 3;
}

double region_error(const cv::Mat& a, const cv::Mat& b, const cv::Mat& region) {
  cv::Mat d;
  cv::absdiff(a, b, d);
  const cv::Scalar m = cv::mean(d, region);
  return (m[0] + m[1] + m[2]) / 3;
}

double region_texture_ratio(const cv::Mat& bgr, const cv::Mat& region, int ring_px) {
  if (cv::countNonZero(region) == 0) return 0;
  const cv::Mat ring = ring_around(region, ring_px);
  if (cv::countNonZero(ring) == 0) return 0;
  cv::Mat grey, lap;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  cv::Laplacian(grey, lap, CV_32F);
  cv::Scalar m_in, s_in, m_ring, s_ring;
  cv::meanStdDev(lap, m_in, s_in, region);
  cv::meanStdDev(lap, m_ring, s_ring, ring);
  return s_ring[0] > 1e-9 ? (s_in[0] * s_in[0]) / (s_ring[0] * s_ring[0]) : 0;
}

CleanPlate build_aligned_clean_plate(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& masks,
                                     const std::vector<FrameAlignment>& alignments, const CleanPlateOptions& options) {
  if (alignments.size() != frames.size() || masks.size() != frames.size())
    throw Error(ErrorCode::kInput, "aligned clean plate: one mask and one alignment per frame expected");
  std::vector<cv::Mat> warped, warped_masks, seen;
  for (size_t i = 0; i < frames.size(); ++i) {
    const FrameAlignment& a = alignments[i];
    if (!a.ok) continue;
    const cv::Size size = frames[i].size();
    cv::Mat f, m, s;
    frames[i].convertTo(f, CV_32FC3);
    cv::subtract(f, cv::Scalar(a.offset[0], a.offset[1], a.offset[2]), f);
    cv::multiply(f, cv::Scalar(1 / a.gain[0], 1 / a.gain[1], 1 / a.gain[2]), f);
    f.convertTo(f, CV_8UC3);
    // Shrunk by a pixel: the border rows of a warp are interpolated against black.
    cv::Mat inside(size, CV_8U, cv::Scalar(0));
    cv::rectangle(inside, cv::Rect(1, 1, size.width - 2, size.height - 2), cv::Scalar(255), cv::FILLED);
    cv::warpPerspective(f, f, a.to_reference, size, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    cv::warpPerspective(inside, s, a.to_reference, size, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
    if (!masks[i].empty()) cv::warpPerspective(masks[i], m, a.to_reference, size, cv::INTER_NEAREST, cv::BORDER_CONSTANT);
    warped.push_back(f), warped_masks.push_back(m), seen.push_back(s);
  }
  if (warped.empty()) throw Error(ErrorCode::kInput, "aligned clean plate: no frame could be aligned");
  return build_clean_plate(warped, warped_masks, options, seen);
}

namespace {

cv::Mat gain_table(const cv::Vec3d& gain, const cv::Vec3d& offset) {
  // Each of the 256 values through the float arithmetic a whole frame took before (0.7 of 1.5 CPU
  // seconds of a hand-held target's backdrop): a table of the very same results.
  cv::Mat values(1, 256, CV_8UC3), f, table;
  for (int v = 0; v < 256; ++v) values.at<cv::Vec3b>(v) = cv::Vec3b::all(static_cast<uchar>(v));
  values.convertTo(f, CV_32FC3);
  cv::multiply(f, cv::Scalar(gain[0], gain[1], gain[2]), f);
  cv::add(f, cv::Scalar(offset[0], offset[1], offset[2]), f);
  f.convertTo(table, CV_8UC3);
  return table;
}

}  // namespace

cv::Mat plate_in_frame(const cv::Mat& plate, const FrameAlignment& alignment) {
  cv::Mat out;
  // dst(x) = plate(to_reference · x): the frame's pixel x shows the reference's point.
  cv::warpPerspective(plate, out, alignment.to_reference, plate.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                      cv::BORDER_REPLICATE);
  const cv::Vec3d &g = alignment.gain, &b = alignment.offset;
  if (g != cv::Vec3d(1, 1, 1) || b != cv::Vec3d(0, 0, 0)) cv::LUT(out, gain_table(g, b), out);
  return out;
}

}  // namespace reenact::pipeline
