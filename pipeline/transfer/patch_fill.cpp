#include "pipeline/transfer/patch_fill.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "io/core/error.h"

namespace reenact::pipeline {

void PatchFillOptions::validate() const {
  if (patch < 3 || patch > 31 || patch % 2 == 0)
    throw Error(ErrorCode::kConfig, "patch fill: patch = " + std::to_string(patch) + ": must be odd, 3 .. 31");
  if (search_margin < 0) throw Error(ErrorCode::kConfig, "patch fill: search_margin must be >= 0");
  if (coarse_px < 1 || peel_px < 1 || peel_sources < 1)
    throw Error(ErrorCode::kConfig, "patch fill: coarse_px, peel_px and peel_sources must be >= 1");
  if (iterations < 1 || em_steps_fine < 1) throw Error(ErrorCode::kConfig, "patch fill: iterations and em_steps_fine must be >= 1");
}

namespace {

struct Level {
  cv::Mat img;                  // CV_32FC3, the current estimate
  cv::Mat hole;                 // CV_8U, 1 = rebuilt here
  cv::Mat source;               // CV_8U, 1 = the patch centred here is wholly known
  std::vector<cv::Point> sources, targets;  // targets: centres whose patch touches the hole
};

cv::Mat half(const cv::Mat& m) {
  cv::Mat out;
  cv::resize(m, out, cv::Size((m.cols + 1) / 2, (m.rows + 1) / 2), 0, 0, cv::INTER_AREA);
  return out;
}

// hole and bad (hole or excluded) -> the level's sources and targets.
void index_level(Level& l, const cv::Mat& bad, int r, const cv::Scalar& lo, const cv::Scalar& hi) {
  cv::Mat known = bad == 0, eroded;
  // Only patches of the colours that surround the region: a kettlebell or a window's glass nearby
  // is a good match for a patch's known half, and would be pasted whole into a wall.
  cv::Mat mean, in_range;
  cv::blur(l.img, mean, cv::Size(2 * r + 1, 2 * r + 1));
  cv::inRange(mean, lo, hi, in_range);
  known &= in_range;
  cv::erode(known, eroded, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * r + 1, 2 * r + 1)), cv::Point(-1, -1), 1,
            cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::Mat touched;
  cv::dilate(l.hole, touched, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * r + 1, 2 * r + 1)));
  l.source = cv::Mat::zeros(l.hole.size(), CV_8U);
  l.sources.clear(), l.targets.clear();
  for (int y = r; y < l.hole.rows - r; ++y)
    for (int x = r; x < l.hole.cols - r; ++x) {
      if (eroded.at<uint8_t>(y, x)) l.source.at<uint8_t>(y, x) = 1, l.sources.emplace_back(x, y);
      if (touched.at<uint8_t>(y, x)) l.targets.emplace_back(x, y);
    }
}

// Sum of squared differences of the patches at p and q, stopping once it passes `cutoff`.
float patch_distance(const cv::Mat& img, cv::Point p, cv::Point q, int r, float cutoff) {
  float d = 0;
  const int n = 2 * r + 1;
  for (int dy = -r; dy <= r; ++dy) {
    const float* a = img.ptr<float>(p.y + dy) + 3 * (p.x - r);
    const float* b = img.ptr<float>(q.y + dy) + 3 * (q.x - r);
    for (int i = 0; i < 3 * n; ++i) {
      const float e = a[i] - b[i];
      d += e * e;
    }
    if (d >= cutoff) return d;
  }
  return d;
}

class Matcher {
 public:
  Matcher(Level& level, int r, std::mt19937& rng) : l_(level), r_(r), rng_(rng) {}

  // match[i]: the source of targets[i]. Distances are recomputed (the estimate has changed), then
  // PatchMatch: propagation from the scan's previous neighbours and a random search around the best.
  void improve(std::vector<cv::Point>& match, std::vector<float>& dist, int iterations) {
    const int w = l_.img.cols, h = l_.img.rows;
    cv::Mat index(l_.img.size(), CV_32S, cv::Scalar(-1));
    for (size_t i = 0; i < l_.targets.size(); ++i) index.at<int>(l_.targets[i]) = static_cast<int>(i);
    for (size_t i = 0; i < l_.targets.size(); ++i)
      dist[i] = patch_distance(l_.img, l_.targets[i], match[i], r_, std::numeric_limits<float>::max());
    const int n = static_cast<int>(l_.targets.size());
    for (int it = 0; it < iterations; ++it) {
      const int step = it % 2 == 0 ? 1 : -1;
      for (int k = 0; k < n; ++k) {
        const int i = step > 0 ? k : n - 1 - k;
        const cv::Point p = l_.targets[i];
        auto consider = [&](cv::Point q) {
          if (q.x < r_ || q.y < r_ || q.x >= w - r_ || q.y >= h - r_ || !l_.source.at<uint8_t>(q)) return;
          const float d = patch_distance(l_.img, p, q, r_, dist[i]);
          if (d < dist[i]) dist[i] = d, match[i] = q;
        };
        for (const cv::Point off : {cv::Point(step, 0), cv::Point(0, step)}) {
          const cv::Point nb = p - off;
          if (nb.x < 0 || nb.y < 0 || nb.x >= w || nb.y >= h) continue;
          const int j = index.at<int>(nb);
          if (j >= 0) consider(match[j] + off);
        }
        for (int radius = std::max(w, h); radius >= 1; radius /= 2) {
          std::uniform_int_distribution<int> u(-radius, radius);
          const cv::Point best = match[i];
          consider(cv::Point(std::clamp(best.x + u(rng_), r_, w - 1 - r_), std::clamp(best.y + u(rng_), r_, h - 1 - r_)));
        }
      }
    }
  }

  cv::Point random_source() {
    std::uniform_int_distribution<size_t> u(0, l_.sources.size() - 1);
    return l_.sources[u(rng_)];
  }

 private:
  Level& l_;
  int r_;
  std::mt19937& rng_;
};

// Each hole pixel = the mean of what the patches over it say, each patch weighted by its
// similarity (Wexler et al.: exp(-d / 2σ²), σ² the 75th percentile of the patches' distances).
void vote(Level& l, const std::vector<cv::Point>& match, const std::vector<float>& dist, int r) {
  std::vector<float> sorted(dist);
  const size_t q75 = sorted.size() * 3 / 4;
  std::nth_element(sorted.begin(), sorted.begin() + q75, sorted.end());
  const float sigma2 = std::max(1e-3f, sorted[q75]);
  cv::Mat sum(l.img.size(), CV_32FC3, cv::Scalar::all(0)), weight(l.img.size(), CV_32F, cv::Scalar(0));
  for (size_t i = 0; i < l.targets.size(); ++i) {
    const float wgt = std::exp(-dist[i] / (2 * sigma2));
    const cv::Point p = l.targets[i], q = match[i];
    for (int dy = -r; dy <= r; ++dy)
      for (int dx = -r; dx <= r; ++dx) {
        const cv::Point t(p.x + dx, p.y + dy);
        if (!l.hole.at<uint8_t>(t)) continue;
        sum.at<cv::Vec3f>(t) += wgt * l.img.at<cv::Vec3f>(q.y + dy, q.x + dx);
        weight.at<float>(t) += wgt;
      }
  }
  for (int y = 0; y < l.img.rows; ++y)
    for (int x = 0; x < l.img.cols; ++x) {
      const float wgt = weight.at<float>(y, x);
      if (l.hole.at<uint8_t>(y, x) && wgt > 0) l.img.at<cv::Vec3f>(y, x) = sum.at<cv::Vec3f>(y, x) / wgt;
    }
}

// The coarsest level's first estimate, peeled from the region's edge inwards (Newson et al.,
// "Video Inpainting of Complex Scenes", 2014): each pixel of the outermost unfilled layer takes the
// centre of the source patch nearest to what is known around it (known and already filled pixels
// only), found by brute force (the level is small). Starting the EM from a smooth guess instead
// matches the guess: smooth pale patches, a pale figure.
void onion_peel(Level& l, int r, int max_sources) {
  // At most max_sources candidates, on a regular grid (the EM that follows refines the matches).
  const int stride = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(l.sources.size()) / max_sources)));
  std::vector<cv::Point> sources;
  for (const cv::Point q : l.sources)
    if (q.x % stride == 0 && q.y % stride == 0) sources.push_back(q);
  if (sources.empty()) sources = l.sources;
  cv::Mat known = l.hole == 0;
  const cv::Mat cross = cv::getStructuringElement(cv::MORPH_CROSS, cv::Size(3, 3));
  const int w = l.img.cols, h = l.img.rows;
  while (true) {
    cv::Mat grown, layer;
    cv::dilate(known, grown, cross);
    layer = grown & ~known;
    std::vector<cv::Point> todo;
    cv::findNonZero(layer, todo);
    if (todo.empty()) break;
    std::vector<cv::Vec3f> values(todo.size());
    for (size_t t = 0; t < todo.size(); ++t) {
      const cv::Point p = todo[t];
      float best = std::numeric_limits<float>::max();
      cv::Point best_q = sources.front();
      for (const cv::Point q : sources) {
        if (q.x < r || q.y < r || q.x >= w - r || q.y >= h - r) continue;
        float d = 0;
        int n = 0;
        for (int dy = -r; dy <= r && d < best * 1.0f; ++dy) {
          const int py = p.y + dy;
          if (py < 0 || py >= h) continue;
          for (int dx = -r; dx <= r; ++dx) {
            const int px = p.x + dx;
            if (px < 0 || px >= w || !known.at<uint8_t>(py, px)) continue;
            const cv::Vec3f e = l.img.at<cv::Vec3f>(py, px) - l.img.at<cv::Vec3f>(q.y + dy, q.x + dx);
            d += e.dot(e), ++n;
          }
        }
        if (n > 0 && d < best) best = d, best_q = q;
      }
      values[t] = l.img.at<cv::Vec3f>(best_q);
    }
    for (size_t t = 0; t < todo.size(); ++t) l.img.at<cv::Vec3f>(todo[t]) = values[t];
    known |= layer;
  }
}

}  // namespace

cv::Mat patch_fill(const cv::Mat& bgr, const cv::Mat& region, const cv::Mat& exclude, const PatchFillOptions& options) {
  options.validate();
  if (bgr.type() != CV_8UC3 || region.type() != CV_8U || region.size() != bgr.size() ||
      (!exclude.empty() && (exclude.type() != CV_8U || exclude.size() != bgr.size())))
    throw Error(ErrorCode::kInput, "patch fill: a CV_8UC3 image with CV_8U region and exclusion masks of its size expected");
  cv::Mat out = bgr.clone();
  if (cv::countNonZero(region) == 0) return out;
  const int r = options.patch / 2;
  // The work box: the region's box and its search margin.
  const cv::Rect hole_box = cv::boundingRect(region);
  const int margin = std::max(options.search_margin > 0 ? options.search_margin : std::max(hole_box.width, hole_box.height),
                              4 * options.patch);
  const cv::Rect box = cv::Rect(hole_box.x - margin, hole_box.y - margin, hole_box.width + 2 * margin,
                                hole_box.height + 2 * margin) & cv::Rect(0, 0, bgr.cols, bgr.rows);
  // Levels: until the region is ~coarse_px from its edge at most, the coarsest still some patches wide.
  cv::Mat hole0 = region(box) != 0, dist;
  cv::distanceTransform(hole0, dist, cv::DIST_L2, 3);
  double deepest = 0;
  cv::minMaxLoc(dist, nullptr, &deepest);
  // The peel searches every source for every pixel, so its level also holds at most peel_px of the region.
  const double area = cv::countNonZero(hole0);
  int levels = 1;
  while ((deepest / (1 << (levels - 1)) > options.coarse_px || area / (1 << (2 * (levels - 1))) > options.peel_px) &&
         std::min(box.width, box.height) / (1 << levels) >= 4 * options.patch)
    ++levels;
  std::vector<Level> pyramid(levels);
  cv::Mat bad = hole0.clone();
  if (!exclude.empty()) bad |= exclude(box) != 0;
  bgr(box).convertTo(pyramid[0].img, CV_32FC3);
  pyramid[0].hole = hole0 / 255;
  std::vector<cv::Mat> bads{bad};
  for (int k = 1; k < levels; ++k) {
    pyramid[k].img = half(pyramid[k - 1].img);
    pyramid[k].hole = half(pyramid[k - 1].hole * 255) > 0;
    pyramid[k].hole /= 255;
    bads.push_back(half(bads[k - 1]) > 0);
  }
  // The colours around the region: per channel, the 2nd to 98th percentile of a ring of 2 patches, widened.
  cv::Scalar lo(0, 0, 0), hi(255, 255, 255);
  {
    cv::Mat ring;
    cv::dilate(hole0, ring, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(4 * options.patch + 1, 4 * options.patch + 1)));
    ring &= ~bad;
    std::vector<cv::Point> at;
    cv::findNonZero(ring, at);
    if (at.size() > 50 && options.colour_margin >= 0) {
      const double widen = options.colour_margin;
      const cv::Mat crop = bgr(box);
      for (int c = 0; c < 3; ++c) {
        std::vector<uint8_t> v(at.size());
        for (size_t i = 0; i < at.size(); ++i) v[i] = crop.at<cv::Vec3b>(at[i])[c];
        std::sort(v.begin(), v.end());
        lo[c] = v[v.size() * 2 / 100] - widen, hi[c] = v[v.size() * 98 / 100] + widen;
      }
    }
  }
  for (int k = 0; k < levels; ++k) index_level(pyramid[k], bads[k], r, lo, hi);
  if (pyramid[0].sources.empty()) return out;

  std::mt19937 rng(options.seed);
  std::vector<cv::Point> match;
  std::vector<float> distance;
  int matched_level = -1;  // the level `match` belongs to
  for (int k = levels - 1; k >= 0; --k) {
    Level& l = pyramid[k];
    if (l.sources.empty() || l.targets.empty()) continue;
    Matcher matcher(l, r, rng);
    // Seed: the coarser level's matches, scaled (or random sources at the coarsest level).
    std::vector<cv::Point> seed(l.targets.size());
    const Level* coarse = k + 1 < levels ? &pyramid[k + 1] : nullptr;
    cv::Mat coarse_index;
    if (!coarse && options.peel) onion_peel(l, r, options.peel_sources);
    if (coarse && matched_level == k + 1) {
      coarse_index = cv::Mat(coarse->img.size(), CV_32S, cv::Scalar(-1));
      for (size_t i = 0; i < coarse->targets.size(); ++i) coarse_index.at<int>(coarse->targets[i]) = static_cast<int>(i);
      // The coarser solution, scaled up, is this level's estimate inside the hole.
      cv::Mat up;
      cv::resize(coarse->img, up, cv::Size(coarse->img.cols * 2, coarse->img.rows * 2), 0, 0, cv::INTER_LINEAR);
      up(cv::Rect(0, 0, l.img.cols, l.img.rows)).copyTo(l.img, l.hole);
    }
    for (size_t i = 0; i < l.targets.size(); ++i) {
      const cv::Point p = l.targets[i];
      cv::Point q(-1, -1);
      if (!coarse_index.empty()) {
        const cv::Point pc(std::min(p.x / 2, coarse->img.cols - 1), std::min(p.y / 2, coarse->img.rows - 1));
        const int j = coarse_index.at<int>(pc);
        if (j >= 0) q = match[j] * 2 + (p - pc * 2);
      }
      if (q.x < r || q.y < r || q.x >= l.img.cols - r || q.y >= l.img.rows - r || !l.source.at<uint8_t>(q))
        q = matcher.random_source();
      seed[i] = q;
    }
    distance.assign(l.targets.size(), 0);
    // The coarser level's matches rebuild this level's estimate from its own sources first: an
    // estimate scaled up from the coarser solution is smooth, and smooth patches would match it.
    if (!coarse_index.empty()) vote(l, seed, distance, r);
    const int em_steps = options.em_steps_fine + k;
    for (int e = 0; e < em_steps; ++e) {
      matcher.improve(seed, distance, options.iterations);
      vote(l, seed, distance, r);
    }
    if (k == 0 && options.final_copy) {
      // The finest level's last word: each pixel the centre of its own patch's match (no average: sharp).
      matcher.improve(seed, distance, options.iterations);
      cv::Mat copy = l.img.clone();
      for (size_t i = 0; i < l.targets.size(); ++i)
        if (l.hole.at<uint8_t>(l.targets[i])) copy.at<cv::Vec3f>(l.targets[i]) = l.img.at<cv::Vec3f>(seed[i]);
      l.img = copy;
    }
    match = std::move(seed);
    matched_level = k;
  }
  cv::Mat filled;
  pyramid[0].img.convertTo(filled, CV_8UC3);
  filled.copyTo(out(box), hole0);
  return out;
}

}  // namespace reenact::pipeline
