#include "seg/metrics.h"

#include <stdexcept>

namespace crackscan::seg {

void BinaryConfusion::add(const cv::Mat& pred, const cv::Mat& truth) {
  if (pred.size() != truth.size() || pred.type() != CV_8U || truth.type() != CV_8U)
    throw std::invalid_argument("BinaryConfusion::add: prediction and truth must be CV_8U of one size");
  for (int r = 0; r < pred.rows; ++r) {
    const uchar* p = pred.ptr<uchar>(r);
    const uchar* t = truth.ptr<uchar>(r);
    for (int c = 0; c < pred.cols; ++c) {
      const bool a = p[c] != 0, b = t[c] != 0;
      tp += a && b;
      fp += a && !b;
      fn += !a && b;
      tn += !a && !b;
    }
  }
}

void BinaryConfusion::add(const BinaryConfusion& o) {
  tp += o.tp, fp += o.fp, fn += o.fn, tn += o.tn;
}

double BinaryConfusion::iou() const {
  const auto u = tp + fp + fn;
  return u == 0 ? 1.0 : static_cast<double>(tp) / static_cast<double>(u);
}
double BinaryConfusion::precision() const {
  return tp + fp == 0 ? 1.0 : static_cast<double>(tp) / static_cast<double>(tp + fp);
}
double BinaryConfusion::recall() const {
  return tp + fn == 0 ? 1.0 : static_cast<double>(tp) / static_cast<double>(tp + fn);
}
double BinaryConfusion::f1() const {
  const auto d = 2 * tp + fp + fn;
  return d == 0 ? 1.0 : 2.0 * static_cast<double>(tp) / static_cast<double>(d);
}

double SegMetrics::meanImageIou() const {
  if (image_iou.empty()) return 0.0;
  double s = 0;
  for (double v : image_iou) s += v;
  return s / static_cast<double>(image_iou.size());
}

void SegMetrics::addImage(const cv::Mat& pred, const cv::Mat& truth) {
  BinaryConfusion c;
  c.add(pred, truth);
  total.add(c);
  image_iou.push_back(c.iou());
}

}  // namespace crackscan::seg
