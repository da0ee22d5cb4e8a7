#include "core/pose_json.h"

#include <stdexcept>

namespace crackscan {
namespace {

double number(const nlohmann::json& a, std::size_t i, std::size_t n, const char* key, const std::string& what) {
  if (!a.is_array() || a.size() != n)
    throw std::runtime_error(what + ": '" + key + "' must be an array of " + std::to_string(n) + " numbers");
  if (!a[i].is_number()) throw std::runtime_error(what + ": '" + key + "'[" + std::to_string(i) + "] is not a number");
  return a[i].get<double>();
}

}  // namespace

nlohmann::json poseToJson(const Pose& T) {
  const Quat q(T.linear());
  const Vec3 t = T.translation();
  return {{"t", {t.x(), t.y(), t.z()}}, {"q_xyzw", {q.x(), q.y(), q.z(), q.w()}}};
}

Pose poseFromJson(const nlohmann::json& j, const std::string& what) {
  if (!j.is_object()) throw std::runtime_error(what + ": pose must be an object with 't' and 'q_xyzw'");
  if (!j.contains("t")) throw std::runtime_error(what + ": pose has no 't'");
  if (!j.contains("q_xyzw")) throw std::runtime_error(what + ": pose has no 'q_xyzw'");
  const auto& t = j["t"];
  const auto& q = j["q_xyzw"];
  auto tk = [&](std::size_t i) { return number(t, i, 3, "t", what); };
  auto qk = [&](std::size_t i) { return number(q, i, 4, "q_xyzw", what); };
  const Quat quat(qk(3), qk(0), qk(1), qk(2));
  if (!(quat.norm() > 0)) throw std::runtime_error(what + ": 'q_xyzw' is a zero quaternion");
  return makePose(quat, Vec3(tk(0), tk(1), tk(2)));
}

}  // namespace crackscan
