// TUM RGB-D benchmark trajectory format (cvg.cit.tum.de/data/datasets/rgbd-dataset/file_formats).
#include "io/tum.h"

#include <charconv>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "core/atomic_file.h"
#include "io/detail.h"

namespace crackscan::io {

Trajectory readTum(const std::string& path, TumOrder order) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open trajectory");
  std::vector<StampedPose> poses;
  std::string line;
  int line_no = 0;
  while (std::getline(f, line)) {
    ++line_no;
    const auto tok = detail::splitWs(line);
    if (tok.empty() || tok[0][0] == '#') continue;
    auto bad = [&](const std::string& why) {
      return std::runtime_error(path + ":" + std::to_string(line_no) + ": " + why);
    };
    if (tok.size() != 8) throw bad("expected 8 values, got " + std::to_string(tok.size()));
    StampedPose sp;
    if (!detail::parseStampSeconds(tok[0], &sp.t)) throw bad("bad time '" + tok[0] + "'");
    double v[7];
    for (int i = 0; i < 7; ++i) {
      const auto& s = tok[i + 1];
      const auto r = std::from_chars(s.data(), s.data() + s.size(), v[i]);
      if (r.ec != std::errc() || r.ptr != s.data() + s.size() || !std::isfinite(v[i]))
        throw bad("bad number '" + s + "'");
    }
    Quat q = order == TumOrder::kXyzw ? Quat(v[6], v[3], v[4], v[5]) : Quat(v[3], v[4], v[5], v[6]);
    const double norm = q.norm();
    if (norm < 1e-9) throw bad("zero quaternion");
    q.coeffs() /= norm;
    sp.T = makePose(q, Vec3(v[0], v[1], v[2]));
    if (!poses.empty() && sp.t <= poses.back().t)
      throw bad("time " + tok[0] + " is not after the previous line's time");
    poses.push_back(sp);
  }
  return Trajectory(std::move(poses));
}

void writeTum(const std::string& path, const Trajectory& trajectory, TumOrder order) {
  std::string text = order == TumOrder::kXyzw ? "# timestamp tx ty tz qx qy qz qw\n"
                                              : "# timestamp tx ty tz qw qx qy qz\n";
  auto num = [](double d) { return detail::formatValue(d, ScalarType::kFloat64); };
  for (const auto& p : trajectory.poses()) {
    const Quat q(p.T.rotation());
    const Vec3 t = p.T.translation();
    text += detail::formatStampSeconds9(p.t);
    for (int i = 0; i < 3; ++i) text += " " + num(t[i]);
    if (order == TumOrder::kXyzw)
      text += " " + num(q.x()) + " " + num(q.y()) + " " + num(q.z()) + " " + num(q.w()) + "\n";
    else
      text += " " + num(q.w()) + " " + num(q.x()) + " " + num(q.y()) + " " + num(q.z()) + "\n";
  }
  writeFileAtomically(path, text);
}

}  // namespace crackscan::io
