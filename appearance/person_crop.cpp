#include "appearance/person_crop.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "io/core/error.h"

namespace reenact::appearance {

cv::Mat CropBox::crop_from_image(int size) const {
  const double s = size / side_px;
  const double x0 = cx - side_px / 2, y0 = cy - side_px / 2;
  // warpAffine maps pixel centres: crop pixel (u, v) samples image point ((u + .5)/s + x0 - .5, ...)
  return (cv::Mat_<double>(2, 3) << s, 0, (0.5 - x0) * s - 0.5, 0, s, (0.5 - y0) * s - 0.5);
}

cv::Mat CropBox::image_from_crop(int size) const {
  cv::Mat inv;
  cv::invertAffineTransform(crop_from_image(size), inv);
  return inv;
}

CropBox crop_box_for(const BodyKeypoints& kp, const CropOptions& options) {
  float x0 = std::numeric_limits<float>::max(), y0 = x0, x1 = -x0, y1 = -x0;
  for (const Eigen::Vector2f& p : kp.px) {
    x0 = std::min(x0, p.x()), x1 = std::max(x1, p.x());
    y0 = std::min(y0, p.y()), y1 = std::max(y1, p.y());
  }
  CropBox box;
  box.cx = 0.5 * (x0 + x1);
  box.cy = 0.5 * (y0 + y1);
  box.side_px = std::max(1.0, options.margin * std::max(x1 - x0, y1 - y0));
  return box;
}

CropBox enclose(const CropBox& box, const BodyKeypoints& kp, double margin_fraction) {
  double x0 = std::numeric_limits<double>::max(), y0 = x0, x1 = -x0, y1 = -x0;
  for (const Eigen::Vector2f& p : kp.px) {
    x0 = std::min<double>(x0, p.x()), x1 = std::max<double>(x1, p.x());
    y0 = std::min<double>(y0, p.y()), y1 = std::max<double>(y1, p.y());
  }
  const double m = margin_fraction * std::max(x1 - x0, y1 - y0);
  const double left = x0 - m, right = x1 + m, top = y0 - m, bottom = y1 + m;  // what must be inside
  const double h = box.side_px / 2;
  if (left >= box.cx - h && right <= box.cx + h && top >= box.cy - h && bottom <= box.cy + h) return box;
  CropBox out;
  out.side_px = std::max({box.side_px, right - left, bottom - top});
  const double half = out.side_px / 2;
  // Each centre as near the old one as covering its span allows.
  out.cx = std::clamp(box.cx, right - half, left + half);
  out.cy = std::clamp(box.cy, bottom - half, top + half);
  return out;
}

std::vector<CropBox> smooth_boxes(const std::vector<std::optional<CropBox>>& boxes, double fps,
                                  const CropOptions& options) {
  const int n = static_cast<int>(boxes.size());
  std::vector<CropBox> filled(n);
  std::vector<bool> have(n);
  int last = -1;
  for (int i = 0; i < n; ++i) have[i] = boxes[i].has_value();
  if (std::none_of(have.begin(), have.end(), [](bool b) { return b; }))
    throw Error(ErrorCode::kInternal, "smooth_boxes: no frame has a box");
  // Gaps take the nearest frame's box (the earlier one on a tie).
  std::vector<int> nearest(n, -1);
  for (int i = 0; i < n; ++i) {
    if (have[i]) last = i;
    nearest[i] = last;
  }
  last = -1;
  for (int i = n - 1; i >= 0; --i) {
    if (have[i]) last = i;
    if (last >= 0 && (nearest[i] < 0 || last - i < i - nearest[i])) nearest[i] = last;
  }
  for (int i = 0; i < n; ++i) filled[i] = *boxes[nearest[i]];
  const int half = std::max(0, static_cast<int>(std::lround(options.smoothing_s * fps / 2)));
  std::vector<CropBox> out(n);
  for (int i = 0; i < n; ++i) {
    double cx = 0, cy = 0, side = 0;
    int count = 0;
    for (int k = std::max(0, i - half); k <= std::min(n - 1, i + half); ++k) {
      cx += filled[k].cx, cy += filled[k].cy, side += filled[k].side_px, ++count;
    }
    out[i] = {cx / count, cy / count, side / count};
  }
  return out;
}

cv::Mat crop_image(const cv::Mat& image, const CropBox& box, int size, bool mask) {
  cv::Mat out;
  cv::warpAffine(image, out, box.crop_from_image(size), cv::Size(size, size), cv::INTER_LINEAR,
                 mask ? cv::BORDER_CONSTANT : cv::BORDER_REPLICATE, cv::Scalar::all(0));
  return out;
}

namespace {
BodyKeypoints transform(const BodyKeypoints& kp, const cv::Mat& m) {
  BodyKeypoints out = kp;
  for (Eigen::Vector2f& p : out.px) {
    const double x = p.x(), y = p.y();
    p = {static_cast<float>(m.at<double>(0, 0) * x + m.at<double>(0, 1) * y + m.at<double>(0, 2)),
         static_cast<float>(m.at<double>(1, 0) * x + m.at<double>(1, 1) * y + m.at<double>(1, 2))};
  }
  return out;
}
}  // namespace

BodyKeypoints to_crop(const BodyKeypoints& image_px, const CropBox& box, int size) {
  return transform(image_px, box.crop_from_image(size));
}

BodyKeypoints to_image(const BodyKeypoints& crop_px, const CropBox& box, int size) {
  return transform(crop_px, box.image_from_crop(size));
}

void paste_crop(cv::Mat& frame, const cv::Mat& crop_bgr, const cv::Mat& crop_alpha, const CropBox& box) {
  const int size = crop_bgr.cols;
  // Only the box's footprint can change: warp into that rectangle of the frame, not the frame.
  const cv::Rect footprint(static_cast<int>(std::floor(box.cx - box.side_px / 2)) - 1,
                           static_cast<int>(std::floor(box.cy - box.side_px / 2)) - 1,
                           static_cast<int>(std::ceil(box.side_px)) + 3, static_cast<int>(std::ceil(box.side_px)) + 3);
  const cv::Rect area = footprint & cv::Rect(0, 0, frame.cols, frame.rows);
  if (area.empty()) return;
  cv::Mat m = box.image_from_crop(size);
  m.at<double>(0, 2) -= area.x, m.at<double>(1, 2) -= area.y;
  cv::Mat rgb, alpha;
  cv::warpAffine(crop_bgr, rgb, m, area.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  cv::warpAffine(crop_alpha, alpha, m, area.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  const cv::Rect roi = cv::boundingRect(alpha);
  if (roi.empty()) return;
  cv::Mat target = frame(area)(roi);
  for (int y = 0; y < roi.height; ++y) {
    const uchar* a = alpha.ptr<uchar>(roi.y + y) + roi.x;
    const cv::Vec3b* r = rgb.ptr<cv::Vec3b>(roi.y + y) + roi.x;
    cv::Vec3b* f = target.ptr<cv::Vec3b>(y);
    for (int x = 0; x < roi.width; ++x) {
      if (a[x] == 0) continue;
      const float w = a[x] / 255.0f;
      for (int c = 0; c < 3; ++c) f[x][c] = cv::saturate_cast<uchar>(r[x][c] * w + f[x][c] * (1 - w));
    }
  }
}

}  // namespace reenact::appearance
