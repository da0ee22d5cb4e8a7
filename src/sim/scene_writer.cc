#include "sim/scene_writer.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "core/atomic_file.h"

namespace crackscan::sim {
namespace {

/// Shortest decimal that reads back as exactly this double (C++17 to_chars).
std::string num(double x) {
  if (!std::isfinite(x)) throw std::invalid_argument("sceneSpecToYaml: non-finite number");
  if (x == 0) return "0";  // also -0: the loader cannot tell them apart anyway
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), x);
  return std::string(buf, r.ptr);
}

std::string vec(const Vec3& v) { return "[" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + "]"; }

std::string list(const std::vector<double>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + num(v[i]);
  return s + "]";
}

std::string points(const std::vector<Vec3>& p) {
  std::string s = "[";
  for (std::size_t i = 0; i < p.size(); ++i) s += (i ? ", " : "") + vec(p[i]);
  return s + "]";
}

std::string boolean(bool b) { return b ? "true" : "false"; }

/// A YAML scalar string: plain when it cannot be mistaken for anything else, else double-quoted.
std::string str(const std::string& s) {
  bool plain = !s.empty();
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' || c == '/')) plain = false;
  if (plain) {
    static const char* kReserved[] = {"true", "false", "yes", "no", "on", "off", "null", "y", "n", "~"};
    std::string lower;
    for (char c : s) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    for (const char* r : kReserved)
      if (lower == r) plain = false;
    if (std::isdigit(static_cast<unsigned char>(s[0])) || s[0] == '-' || s[0] == '.') plain = false;
  }
  if (plain) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out + "\"";
}

bool samePose(const Pose& a, const Pose& b) { return a.matrix() == b.matrix(); }

bool isReferenceCalibration(const Calibration& c) {
  const Calibration r = referenceRigCalibration();
  return c.camera.width == r.camera.width && c.camera.height == r.camera.height && c.camera.fx == r.camera.fx &&
         c.camera.fy == r.camera.fy && c.camera.cx == r.camera.cx && c.camera.cy == r.camera.cy &&
         c.camera.model == r.camera.model && c.camera.dist == r.camera.dist &&
         samePose(c.T_lidar_camera, r.T_lidar_camera) && samePose(c.T_imu_lidar, r.T_imu_lidar) &&
         c.camera_time_offset == r.camera_time_offset && c.imu_acc_in_g == r.imu_acc_in_g;
}

/// Angles with few decimals when they give back R bit for bit (the readable form of a rotation
/// built from round angles), else the full-precision angles.
Vec3 roundTripRpy(const Mat3& R) {
  const Vec3 rpy = rpyDegFromRotation(R);
  for (double scale : {1.0, 10.0, 100.0, 1e3, 1e4, 1e5, 1e6}) {
    const Vec3 q = (rpy * scale).array().round() / scale;
    if (rotationFromRpyDeg(q) == R) return q;
  }
  return rpy;
}

const char* materialType(MaterialType t) {
  return t == MaterialType::kConcrete ? "concrete" : t == MaterialType::kImage ? "image" : "plain";
}
const char* primitiveType(PrimitiveType t) {
  return t == PrimitiveType::kBox ? "box" : t == PrimitiveType::kPlane ? "plane" : "cylinder";
}
const char* distractorType(DistractorType t) {
  return t == DistractorType::kJoint ? "joint" : t == DistractorType::kPen ? "pen"
                                               : t == DistractorType::kShadow ? "shadow" : "marker";
}

}  // namespace

Mat3 rotationFromRpyDeg(const Vec3& rpy) {
  // Same expression as the loader's (scene_spec.cc), so equal angles give equal bits.
  const double d = M_PI / 180.0;
  return (Eigen::AngleAxisd(rpy.z() * d, Vec3::UnitZ()) * Eigen::AngleAxisd(rpy.y() * d, Vec3::UnitY()) *
          Eigen::AngleAxisd(rpy.x() * d, Vec3::UnitX()))
      .toRotationMatrix();
}

Vec3 rpyDegFromRotation(const Mat3& R) {
  const double r2d = 180.0 / M_PI;
  const double pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  double roll, yaw;
  if (std::abs(R(2, 0)) < 1.0 - 1e-12) {
    roll = std::atan2(R(2, 1), R(2, 2));
    yaw = std::atan2(R(1, 0), R(0, 0));
  } else {  // gimbal lock: only yaw -/+ roll is defined
    roll = 0.0;
    yaw = std::atan2(-R(0, 1), R(1, 1));
  }
  return Vec3(roll, pitch, yaw) * r2d;
}

std::string sceneSpecToYaml(const SceneSpec& s) {
  if (!isReferenceCalibration(s.rig.calibration))
    throw std::invalid_argument(
        "rig.calibration: only the reference calibration can be written into a scene file (save the "
        "calibration with saveCalibration and refer to it)");
  if (s.geometry_seed > 2147483647ULL)
    throw std::invalid_argument("geometry_seed: " + std::to_string(s.geometry_seed) +
                                " is above 2147483647, which the loader cannot read");
  std::ostringstream o;
  o << "# crackscan scene (docs/scene-format.md)\n";
  o << "name: " << str(s.name) << "\n";
  o << "geometry_seed: " << s.geometry_seed << "\n";

  const RigSpec& r = s.rig;
  o << "\nrig:\n"
    << "  calibration: reference\n"
    << "  camera_rate_hz: " << num(r.camera_rate_hz) << "\n"
    << "  exposure_time_s: " << num(r.exposure_time_s) << "\n"
    << "  exposure_noise_sigma: " << num(r.exposure_noise_sigma) << "\n"
    << "  defocus_sigma_px: " << num(r.defocus_sigma_px) << "\n"
    << "  motion_blur: " << num(r.motion_blur) << "\n"
    << "  supersampling: " << r.supersampling << "\n"
    << "  adaptive_supersampling: " << boolean(r.adaptive_supersampling) << "\n"
    << "  image_scale: " << num(r.image_scale) << "\n"
    << "  lidar_channels: " << r.lidar_channels << "\n"
    << "  lidar_vertical_fov_deg: " << num(r.lidar_vertical_fov_deg) << "\n"
    << "  lidar_vertical_step_deg: " << num(r.lidar_vertical_step_deg) << "\n"
    << "  lidar_horizontal_step_deg: " << num(r.lidar_horizontal_step_deg) << "\n"
    << "  lidar_rate_hz: " << num(r.lidar_rate_hz) << "\n"
    << "  lidar_range_noise_m: " << num(r.lidar_range_noise_m) << "\n"
    << "  lidar_min_range_m: " << num(r.lidar_min_range_m) << "\n"
    << "  lidar_max_range_m: " << num(r.lidar_max_range_m) << "\n"
    << "  imu_rate_hz: " << num(r.imu_rate_hz) << "\n"
    << "  gyro_noise_density: " << num(r.gyro_noise_density) << "\n"
    << "  acc_noise_density: " << num(r.acc_noise_density) << "\n"
    << "  gyro_bias_random_walk: " << num(r.gyro_bias_random_walk) << "\n"
    << "  acc_bias_random_walk: " << num(r.acc_bias_random_walk) << "\n"
    << "  noise_free: " << boolean(r.noise_free) << "\n";

  const TrajectorySpec& t = s.trajectory;
  o << "\ntrajectory:\n"
    << "  center: " << vec(t.center) << "\n"
    << "  radius_x: " << num(t.radius_x) << "\n"
    << "  radius_y: " << num(t.radius_y) << "\n"
    << "  height: " << num(t.height) << "\n"
    << "  height_amplitude: " << num(t.height_amplitude) << "\n"
    << "  duration_s: " << num(t.duration_s) << "\n"
    << "  static_start_s: " << num(t.static_start_s) << "\n"
    << "  loops: " << num(t.loops) << "\n"
    << "  tremor_amplitude_m: " << num(t.tremor_amplitude_m) << "\n"
    << "  tremor_amplitude_deg: " << num(t.tremor_amplitude_deg) << "\n"
    << "  look_at: " << vec(t.look_at) << "\n";
  if (!t.waypoints.empty()) {
    o << "  waypoints:\n";
    for (const auto& w : t.waypoints)
      o << "    - {time_s: " << num(w.time_s) << ", position: " << vec(w.position) << ", look_at: " << vec(w.look_at)
        << "}\n";
  }

  const LightSpec& l = s.light;
  o << "\nlight:\n"
    << "  direction: " << vec(l.direction) << "\n"
    << "  intensity: " << num(l.intensity) << "\n"
    << "  ambient: " << num(l.ambient) << "\n"
    << "  headlight: " << num(l.headlight) << "\n"
    << "  exposure: " << num(l.exposure) << "\n";

  o << "\nmaterials:\n";
  for (const auto& m : s.materials) {
    o << "  - {name: " << str(m.name) << ", type: " << materialType(m.type) << ", albedo: " << vec(m.albedo_rgb)
      << ", grain: " << num(m.grain) << ", grain_mm: " << num(m.grain_mm) << ", stains: " << num(m.stains)
      << ", stain_mm: " << num(m.stain_mm) << ",\n     pores: " << num(m.pores) << ", pore_mm: " << num(m.pore_mm);
    if (m.type == MaterialType::kImage)
      o << ", image: " << str(m.image_path) << ", mm_per_px: " << num(m.image_mm_per_px);
    o << ", lidar_reflectivity: " << num(m.lidar_reflectivity) << ", lidar_albedo: " << num(m.lidar_albedo)
      << ", concrete: " << boolean(m.is_concrete) << "}\n";
  }

  auto nameOf = [&](int i, const char* field) -> std::string {
    if (i < 0 || i >= static_cast<int>(s.primitives.size()))
      throw std::invalid_argument(std::string(field) + ": primitive index out of range");
    return str(s.primitives[i].name);
  };
  o << "\nprimitives:\n";
  for (std::size_t i = 0; i < s.primitives.size(); ++i) {
    const auto& p = s.primitives[i];
    if (p.material < 0 || p.material >= static_cast<int>(s.materials.size()))
      throw std::invalid_argument("primitives[" + std::to_string(i) + "].material: index out of range");
    o << "  - {name: " << str(p.name) << ", type: " << primitiveType(p.type)
      << ", center: " << vec(p.T_world_local.translation());
    const Vec3 rpy = roundTripRpy(p.T_world_local.linear());
    if (!(rpy.array() == 0).all()) o << ", rotation_deg: " << vec(rpy);
    if (p.type == PrimitiveType::kBox) o << ", size: " << vec(p.size);
    if (p.type == PrimitiveType::kPlane) o << ", size: [" << num(p.size.x()) << ", " << num(p.size.y()) << "]";
    if (p.type == PrimitiveType::kCylinder) o << ", radius: " << num(p.radius) << ", height: " << num(p.height);
    o << ", material: " << str(s.materials[p.material].name);
    if (p.is_object) o << ", object: true";
    if (p.inside) o << ", inside: true";
    o << "}\n";
  }

  // `pad` indents the block (epochs nest the same lists two levels deeper).
  auto writeCrack = [&](const CrackSpec& k, const std::string& w, const std::string& pad) {
    o << pad << "- name: " << str(k.name) << "\n"
      << pad << "  host: " << nameOf(k.host, (w + ".host").c_str()) << "\n"
      << pad << "  points: " << points(k.points) << "\n"
      << pad << "  width_mm: " << list(k.width_mm) << "\n"
      << pad << "  depth_mm: " << list(k.depth_mm) << "\n"
      << pad << "  meander_mm: " << num(k.meander_mm) << "\n"
      << pad << "  meander_wavelength_mm: " << num(k.meander_wavelength_mm) << "\n";
    // Written only when set, so scenes without growth keep their text.
    if (k.extend_start_mm != 0) o << pad << "  extend_start_mm: " << num(k.extend_start_mm) << "\n";
    if (k.extend_end_mm != 0) o << pad << "  extend_end_mm: " << num(k.extend_end_mm) << "\n";
  };
  auto writeDistractor = [&](const DistractorSpec& d, const std::string& w, const std::string& pad) {
    o << pad << "- {name: " << str(d.name) << ", type: " << distractorType(d.type)
      << ", host: " << nameOf(d.host, (w + ".host").c_str());
    if (d.type == DistractorType::kMarker) {
      if (d.points.empty()) throw std::invalid_argument(w + ".points: a marker needs its centre");
      o << ", center: " << vec(d.points[0]) << ", diameter_mm: " << num(d.width_mm);
    } else {
      o << ",\n" << pad << "   points: " << points(d.points) << ",\n" << pad << "   width_mm: " << num(d.width_mm);
    }
    o << ", depth_mm: " << num(d.depth_mm) << ", color: " << vec(d.color_rgb) << ", darkening: " << num(d.darkening);
    // Lines keep -1 = "the host material's reflectivity" by leaving the key out (the loader's default).
    if (!(d.type != DistractorType::kMarker && d.lidar_reflectivity == -1))
      o << ", lidar_reflectivity: " << num(d.lidar_reflectivity);
    o << "}\n";
  };
  auto names = [&](const std::vector<std::string>& v) {
    std::string t = "[";
    for (std::size_t i = 0; i < v.size(); ++i) t += (i ? ", " : "") + str(v[i]);
    return t + "]";
  };

  if (!s.cracks.empty()) o << "\ncracks:\n";
  for (std::size_t i = 0; i < s.cracks.size(); ++i) writeCrack(s.cracks[i], "cracks[" + std::to_string(i) + "]", "  ");

  if (!s.distractors.empty()) o << "\ndistractors:\n";
  for (std::size_t i = 0; i < s.distractors.size(); ++i)
    writeDistractor(s.distractors[i], "distractors[" + std::to_string(i) + "]", "  ");

  if (!s.epochs.empty()) o << "\nepochs:\n";
  for (std::size_t i = 0; i < s.epochs.size(); ++i) {
    const EpochSpec& e = s.epochs[i];
    const std::string w = "epochs[" + std::to_string(i) + "]";
    o << "  - epoch: " << e.epoch << "\n";
    if (!e.cracks.empty()) o << "    cracks:\n";
    for (const auto& c : e.cracks)
      o << "      - {crack: " << str(c.crack) << ", width_scale: " << num(c.width_scale)
        << ", width_add_mm: " << num(c.width_add_mm) << ", extend_start_mm: " << num(c.extend_start_mm)
        << ", extend_end_mm: " << num(c.extend_end_mm) << "}\n";
    if (!e.removed_cracks.empty()) o << "    removed_cracks: " << names(e.removed_cracks) << "\n";
    if (!e.new_cracks.empty()) o << "    new_cracks:\n";
    for (std::size_t j = 0; j < e.new_cracks.size(); ++j)
      writeCrack(e.new_cracks[j], w + ".new_cracks[" + std::to_string(j) + "]", "      ");
    if (!e.removed_distractors.empty()) o << "    removed_distractors: " << names(e.removed_distractors) << "\n";
    if (!e.new_distractors.empty()) o << "    new_distractors:\n";
    for (std::size_t j = 0; j < e.new_distractors.size(); ++j)
      writeDistractor(e.new_distractors[j], w + ".new_distractors[" + std::to_string(j) + "]", "      ");
  }
  return o.str();
}

void saveSceneSpec(const SceneSpec& spec, const std::string& path) {
  std::string text;
  try {
    text = sceneSpecToYaml(spec);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  writeFileAtomically(path, text);
}

}  // namespace crackscan::sim
