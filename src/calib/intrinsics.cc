#include "calib/intrinsics.h"

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

namespace crackscan::calib {
namespace {

cv::Ptr<cv::aruco::Dictionary> dictionaryFor(const std::string& name) {
  static const std::map<std::string, cv::aruco::PREDEFINED_DICTIONARY_NAME> names = {
      {"DICT_4X4_50", cv::aruco::DICT_4X4_50},     {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
      {"DICT_4X4_250", cv::aruco::DICT_4X4_250},   {"DICT_5X5_50", cv::aruco::DICT_5X5_50},
      {"DICT_5X5_100", cv::aruco::DICT_5X5_100},   {"DICT_5X5_250", cv::aruco::DICT_5X5_250},
      {"DICT_6X6_50", cv::aruco::DICT_6X6_50},     {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
      {"DICT_6X6_250", cv::aruco::DICT_6X6_250},   {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
      {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL}};
  const auto it = names.find(name);
  if (it == names.end()) throw std::invalid_argument("BoardSpec.dictionary: unknown '" + name + "' (e.g. DICT_5X5_100)");
  return cv::aruco::getPredefinedDictionary(it->second);
}

cv::Ptr<cv::aruco::CharucoBoard> charucoBoard(const BoardSpec& b) {
  const double marker = b.marker_m > 0 ? b.marker_m : 0.75 * b.square_m;
  return cv::aruco::CharucoBoard::create(b.cols, b.rows, static_cast<float>(b.square_m), static_cast<float>(marker),
                                         dictionaryFor(b.dictionary));
}

cv::Mat grey8(const cv::Mat& image) {
  cv::Mat g;
  if (image.channels() == 3) cv::cvtColor(image, g, cv::COLOR_BGR2GRAY);
  else if (image.channels() == 4) cv::cvtColor(image, g, cv::COLOR_BGRA2GRAY);
  else g = image;
  if (g.depth() == CV_16U) g.convertTo(g, CV_8U, 1.0 / 257.0);
  return g;
}

double viewRms(const std::vector<cv::Point2f>& measured, const std::vector<cv::Point2f>& projected) {
  double s = 0;
  for (std::size_t i = 0; i < measured.size(); ++i) {
    const cv::Point2f d = measured[i] - projected[i];
    s += d.dot(d);
  }
  return measured.empty() ? 0.0 : std::sqrt(s / measured.size());
}

}  // namespace

void BoardSpec::check() const {
  if (rows < 2 || cols < 2) throw std::invalid_argument("BoardSpec.rows/cols: need >= 2, got " + std::to_string(rows) + "x" + std::to_string(cols));
  if (!(square_m > 0)) throw std::invalid_argument("BoardSpec.square_m: must be > 0");
  if (type == Type::kCharuco) {
    if (marker_m < 0 || marker_m >= square_m) throw std::invalid_argument("BoardSpec.marker_m: must be in [0, square_m)");
    dictionaryFor(dictionary);
  }
}

std::vector<cv::Point3f> BoardSpec::objectPoints() const {
  std::vector<cv::Point3f> p;
  if (type == Type::kCharuco) return charucoBoard(*this)->chessboardCorners;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      p.emplace_back(static_cast<float>(c * square_m), static_cast<float>(r * square_m), 0.f);
  return p;
}

bool detectBoard(const cv::Mat& image, const BoardSpec& board, BoardView& view) {
  board.check();
  if (image.empty()) return false;
  const cv::Mat g = grey8(image);
  view.image_points.clear();
  view.object_points.clear();
  if (board.type == BoardSpec::Type::kChessboard) {
    const cv::Size pattern(board.cols, board.rows);
    std::vector<cv::Point2f> corners;
    bool ok = cv::findChessboardCornersSB(g, pattern, corners, cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_ACCURACY);
    if (!ok) {
      ok = cv::findChessboardCorners(g, pattern, corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
      if (ok)
        cv::cornerSubPix(g, corners, cv::Size(5, 5), cv::Size(-1, -1),
                         cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
    }
    if (!ok) return false;
    view.image_points = corners;
    view.object_points = board.objectPoints();
    return true;
  }
  const auto cb = charucoBoard(board);
  std::vector<int> ids;
  std::vector<std::vector<cv::Point2f>> markers;
  cv::aruco::detectMarkers(g, cb->dictionary, markers, ids);
  if (ids.empty()) return false;
  std::vector<cv::Point2f> corners;
  std::vector<int> corner_ids;
  cv::aruco::interpolateCornersCharuco(markers, ids, g, cb, corners, corner_ids);
  if (corner_ids.size() < 6) return false;
  for (std::size_t i = 0; i < corner_ids.size(); ++i) {
    view.image_points.push_back(corners[i]);
    view.object_points.push_back(cb->chessboardCorners[corner_ids[i]]);
  }
  return true;
}

void IntrinsicsOptions::check() const {
  if (!(reject_factor > 1)) throw std::invalid_argument("IntrinsicsOptions.reject_factor: must be > 1");
  if (!(reject_min_px >= 0)) throw std::invalid_argument("IntrinsicsOptions.reject_min_px: must be >= 0");
  if (min_views < 3) throw std::invalid_argument("IntrinsicsOptions.min_views: must be >= 3");
}

IntrinsicsResult calibrateIntrinsics(const std::vector<BoardView>& views, cv::Size size, const BoardSpec& board,
                                     const IntrinsicsOptions& o) {
  o.check();
  board.check();
  IntrinsicsResult r;
  const std::size_t n = views.size();
  r.view_used.assign(n, true);
  r.view_rms_px.assign(n, 0.0);
  for (const auto& v : views) r.view_names.push_back(v.name);
  for (int round = 0; round < 4; ++round) {
    std::vector<std::size_t> idx;
    for (std::size_t i = 0; i < n; ++i)
      if (r.view_used[i]) idx.push_back(i);
    if (static_cast<int>(idx.size()) < o.min_views)
      throw std::runtime_error("intrinsics: only " + std::to_string(idx.size()) + " usable views of " + std::to_string(n) +
                               " (need >= " + std::to_string(o.min_views) + "); record more board images");
    cv::Mat K, D;
    std::vector<cv::Mat> rvecs, tvecs;
    std::vector<double> rms(idx.size());
    if (o.model == DistortionModel::kRadTan) {
      std::vector<std::vector<cv::Point3f>> obj;
      std::vector<std::vector<cv::Point2f>> img;
      for (auto i : idx) obj.push_back(views[i].object_points), img.push_back(views[i].image_points);
      const int flags = o.fix_k3 ? cv::CALIB_FIX_K3 : 0;
      cv::calibrateCamera(obj, img, size, K, D, rvecs, tvecs, flags,
                          cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12));
      for (std::size_t k = 0; k < idx.size(); ++k) {
        std::vector<cv::Point2f> proj;
        cv::projectPoints(obj[k], rvecs[k], tvecs[k], K, D, proj);
        rms[k] = viewRms(img[k], proj);
      }
    } else {
      std::vector<std::vector<cv::Point3d>> obj;
      std::vector<std::vector<cv::Point2d>> img;
      for (auto i : idx) {
        obj.emplace_back(views[i].object_points.begin(), views[i].object_points.end());
        img.emplace_back(views[i].image_points.begin(), views[i].image_points.end());
      }
      const int flags = cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC | cv::fisheye::CALIB_FIX_SKEW;
      cv::fisheye::calibrate(obj, img, size, K, D, rvecs, tvecs, flags,
                             cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-12));
      for (std::size_t k = 0; k < idx.size(); ++k) {
        std::vector<cv::Point2d> proj;
        cv::fisheye::projectPoints(obj[k], proj, rvecs[k], tvecs[k], K, D);
        double s = 0;
        for (std::size_t j = 0; j < proj.size(); ++j) {
          const cv::Point2d d = img[k][j] - proj[j];
          s += d.dot(d);
        }
        rms[k] = std::sqrt(s / std::max<std::size_t>(1, proj.size()));
      }
    }
    // Camera and total RMS of this round.
    CameraModel& c = r.camera;
    c.width = size.width, c.height = size.height, c.model = o.model;
    c.fx = K.at<double>(0, 0), c.fy = K.at<double>(1, 1), c.cx = K.at<double>(0, 2), c.cy = K.at<double>(1, 2);
    c.dist = {0, 0, 0, 0, 0};
    for (int i = 0; i < std::min<int>(static_cast<int>(D.total()), 5); ++i) c.dist[i] = D.at<double>(i);
    double s2 = 0;
    std::size_t np = 0;
    for (std::size_t k = 0; k < idx.size(); ++k) {
      r.view_rms_px[idx[k]] = rms[k];
      s2 += rms[k] * rms[k] * views[idx[k]].image_points.size();
      np += views[idx[k]].image_points.size();
    }
    r.rms_px = std::sqrt(s2 / std::max<std::size_t>(1, np));
    // Reject views far above the median and recalibrate.
    std::vector<double> sorted = rms;
    std::sort(sorted.begin(), sorted.end());
    const double median = sorted[sorted.size() / 2];
    const double limit = std::max(o.reject_factor * median, o.reject_min_px);
    bool changed = false;
    for (std::size_t k = 0; k < idx.size(); ++k)
      if (rms[k] > limit) r.view_used[idx[k]] = false, changed = true;
    if (!changed) break;
  }
  r.views_used = static_cast<int>(std::count(r.view_used.begin(), r.view_used.end(), true));
  r.views_rejected = static_cast<int>(n) - r.views_used;
  // Coverage on a 10 x 10 grid.
  std::vector<bool> cell(100, false);
  for (std::size_t i = 0; i < n; ++i) {
    if (!r.view_used[i]) continue;
    for (const auto& p : views[i].image_points) {
      const int cx = std::clamp(static_cast<int>(p.x * 10 / size.width), 0, 9);
      const int cy = std::clamp(static_cast<int>(p.y * 10 / size.height), 0, 9);
      cell[cy * 10 + cx] = true;
    }
  }
  r.coverage = std::count(cell.begin(), cell.end(), true) / 100.0;
  return r;
}

cv::Mat drawCoverage(const std::vector<BoardView>& views, const IntrinsicsResult& r, cv::Size size) {
  const double s = std::min(1.0, 800.0 / std::max(size.width, size.height));
  cv::Mat img(cvRound(size.height * s), cvRound(size.width * s), CV_8UC3, cv::Scalar(255, 255, 255));
  for (int k = 1; k < 10; ++k) {
    cv::line(img, {img.cols * k / 10, 0}, {img.cols * k / 10, img.rows}, cv::Scalar(220, 220, 220));
    cv::line(img, {0, img.rows * k / 10}, {img.cols, img.rows * k / 10}, cv::Scalar(220, 220, 220));
  }
  cv::Mat hue(1, 1, CV_8UC3);
  for (std::size_t i = 0; i < views.size(); ++i) {
    const bool used = i < r.view_used.size() && r.view_used[i];
    hue.at<cv::Vec3b>(0, 0) = cv::Vec3b(static_cast<std::uint8_t>((i * 37) % 180), 220, 200);
    cv::Mat bgr;
    cv::cvtColor(hue, bgr, cv::COLOR_HSV2BGR);
    const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
    for (const auto& p : views[i].image_points) {
      const cv::Point q(cvRound(p.x * s), cvRound(p.y * s));
      if (used)
        cv::circle(img, q, 2, cv::Scalar(c[0], c[1], c[2]), cv::FILLED);
      else
        cv::drawMarker(img, q, cv::Scalar(0, 0, 255), cv::MARKER_CROSS, 6);
    }
  }
  char buf[160];
  std::snprintf(buf, sizeof(buf), "views %d used, %d rejected; RMS %.3f px; coverage %.0f %%", r.views_used,
                r.views_rejected, r.rms_px, 100 * r.coverage);
  cv::putText(img, buf, {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return img;
}

std::vector<cv::Mat> renderChessboardViews(const CameraModel& camera, const std::vector<Pose>& T_camera_board, int rows,
                                           int cols, double square_m, int supersampling) {
  camera.check();
  const int S = std::max(1, supersampling), W = camera.width, H = camera.height;
  struct View {
    Mat3 R_board_camera;
    Vec3 o_board;
  };
  std::vector<View> vs;
  for (const Pose& T : T_camera_board) {
    const Pose Tb = T.inverse();
    vs.push_back({Tb.rotation(), Tb.translation()});
  }
  std::vector<cv::Mat> acc(vs.size());
  for (auto& a : acc) a = cv::Mat(H, W, CV_32F, cv::Scalar(0));
  const double x_lo = -2 * square_m, x_hi = (cols + 1) * square_m, y_lo = -2 * square_m, y_hi = (rows + 1) * square_m;
  const float kBlack = 0.08f, kWhite = 0.92f, kBackground = 0.45f;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int sy = 0; sy < S; ++sy)
        for (int sx = 0; sx < S; ++sx) {
          // Pixel centres at integer coordinates (OpenCV convention).
          const Vec2 px(x + (sx + 0.5) / S - 0.5, y + (sy + 0.5) / S - 0.5);
          const auto ray = camera.unproject(px);
          for (std::size_t v = 0; v < vs.size(); ++v) {
            float val = kBackground;
            if (ray) {
              const Vec3 d = vs[v].R_board_camera * *ray;
              const Vec3& o = vs[v].o_board;
              if (std::abs(d.z()) > 1e-12) {
                const double t = -o.z() / d.z();
                if (t > 0) {
                  const Vec3 p = o + t * d;
                  if (p.x() >= x_lo && p.x() <= x_hi && p.y() >= y_lo && p.y() <= y_hi) {
                    const int i = static_cast<int>(std::floor(p.x() / square_m));
                    const int j = static_cast<int>(std::floor(p.y() / square_m));
                    val = (i >= -1 && i < cols && j >= -1 && j < rows && ((i + j) & 1) == 0) ? kBlack : kWhite;
                  }
                }
              }
            }
            acc[v].at<float>(y, x) += val;
          }
        }
  std::vector<cv::Mat> out;
  for (auto& a : acc) {
    cv::Mat m;
    a.convertTo(m, CV_8U, 255.0 / (S * S));
    out.push_back(m);
  }
  return out;
}

}  // namespace crackscan::calib
