// Ground-truth handheld trajectory: closed-form in t, differentiated exactly by second-order
// forward-mode jets (value, d/dt, d^2/dt^2), so IMU samples match the poses to rounding.
#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include "sim/motion.h"

namespace crackscan::sim {
namespace {

/// Truncated Taylor jet in time: f, f', f''.
struct Jet {
  double v = 0, d = 0, dd = 0;
};
Jet constant(double c) { return {c, 0, 0}; }
Jet operator+(const Jet& a, const Jet& b) { return {a.v + b.v, a.d + b.d, a.dd + b.dd}; }
Jet operator-(const Jet& a, const Jet& b) { return {a.v - b.v, a.d - b.d, a.dd - b.dd}; }
Jet operator-(const Jet& a) { return {-a.v, -a.d, -a.dd}; }
Jet operator*(double s, const Jet& a) { return {s * a.v, s * a.d, s * a.dd}; }
Jet operator*(const Jet& a, const Jet& b) {
  return {a.v * b.v, a.d * b.v + a.v * b.d, a.dd * b.v + 2.0 * a.d * b.d + a.v * b.dd};
}
Jet inverse(const Jet& a) {  // 1/a: (1/a)' = -a'/a^2, (1/a)'' = 2a'^2/a^3 - a''/a^2
  const double i = 1.0 / a.v;
  return {i, -a.d * i * i, (2.0 * a.d * a.d * i - a.dd) * i * i};
}
Jet sqrt(const Jet& a) {  // s' = a'/(2s), s'' = a''/(2s) - a'^2/(4 s^3)
  const double s = std::sqrt(a.v);
  return {s, a.d / (2.0 * s), a.dd / (2.0 * s) - a.d * a.d / (4.0 * s * s * s)};
}
Jet sin(const Jet& a) {
  const double s = std::sin(a.v), c = std::cos(a.v);
  return {s, c * a.d, -s * a.d * a.d + c * a.dd};
}
Jet cos(const Jet& a) {
  const double s = std::sin(a.v), c = std::cos(a.v);
  return {c, -s * a.d, -c * a.d * a.d - s * a.dd};
}

using JVec = std::array<Jet, 3>;
using JMat = std::array<JVec, 3>;  // columns

Jet dot(const JVec& a, const JVec& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
JVec cross(const JVec& a, const JVec& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
JVec scale(const Jet& s, const JVec& a) { return {s * a[0], s * a[1], s * a[2]}; }
JVec add(const JVec& a, const JVec& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
JVec normalized(const JVec& a) { return scale(inverse(sqrt(dot(a, a))), a); }
JVec constantVec(const Vec3& c) { return {constant(c.x()), constant(c.y()), constant(c.z())}; }
JVec times(const JMat& M, const JVec& x) {  // M x, M by columns
  return add(add(scale(x[0], M[0]), scale(x[1], M[1])), scale(x[2], M[2]));
}
JMat times(const JMat& A, const JMat& B) { return {times(A, B[0]), times(A, B[1]), times(A, B[2])}; }
JMat constantMat(const Mat3& C) {
  return {constantVec(C.col(0)), constantVec(C.col(1)), constantVec(C.col(2))};
}
Vec3 part(const JVec& a, int k) {
  auto pick = [k](const Jet& j) { return k == 0 ? j.v : (k == 1 ? j.d : j.dd); };
  return Vec3(pick(a[0]), pick(a[1]), pick(a[2]));
}
Mat3 part(const JMat& M, int k) {
  Mat3 R;
  for (int c = 0; c < 3; ++c) R.col(c) = part(M[c], k);
  return R;
}
// Elementary rotations with jet angles (tremor is small, so Euler angles are well conditioned).
JMat rotX(const Jet& a) {
  const Jet c = cos(a), s = sin(a), o = constant(0), l = constant(1);
  return {JVec{l, o, o}, JVec{o, c, s}, JVec{o, -s, c}};
}
JMat rotY(const Jet& a) {
  const Jet c = cos(a), s = sin(a), o = constant(0), l = constant(1);
  return {JVec{c, o, -s}, JVec{o, l, o}, JVec{s, o, c}};
}
JMat rotZ(const Jet& a) {
  const Jet c = cos(a), s = sin(a), o = constant(0), l = constant(1);
  return {JVec{c, s, o}, JVec{-s, c, o}, JVec{o, o, l}};
}

// Quintic smoothstep S(x) = 6x^5 - 15x^4 + 10x^3 and its derivatives / integral: S(0) = 0,
// S(1) = 1, S' = S'' = 0 at both ends, so blending with it is C2.
double smooth(double x) { return x * x * x * (x * (6.0 * x - 15.0) + 10.0); }
double smoothD1(double x) { return 30.0 * x * x * (1.0 - x) * (1.0 - x); }
double smoothD2(double x) { return 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x); }
double smoothIntegral(double x) { return x * x * x * x * (x * (x - 3.0) + 2.5); }  // int_0^x S

[[noreturn]] void bad(const std::string& field, const std::string& why) {
  throw std::invalid_argument("BodyTrajectory: " + field + " " + why);
}

/// S(u / ramp) as a jet in t where du/dt = du_dt: 0 for u <= 0, 1 from u >= ramp on (C2 both sides).
Jet fade(double u, double ramp, double du_dt) {
  if (u <= 0) return {};
  const double x = u / ramp;
  if (x >= 1) return constant(1.0);
  return {smooth(x), du_dt * smoothD1(x) / ramp, smoothD2(x) / (ramp * ramp)};
}

/// Knot velocities and accelerations of the C2 cubic spline through (s_i, y_i) with zero end
/// velocities (clamped). Moments M_i = y''(s_i) solve the tridiagonal system
///   h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (d_i - d_{i-1}),  d_i = (y_{i+1} - y_i) / h_i,
/// closed by 2 h_0 M_0 + h_0 M_1 = 6 d_0 and h_{n-1} M_{n-1} + 2 h_{n-1} M_n = -6 d_{n-1} (y' = 0 at
/// both ends); it is strictly diagonally dominant, so the Thomas algorithm is stable. Then
/// y'_i = d_i - h_i (2 M_i + M_{i+1}) / 6.
void clampedCubicKnots(const std::vector<double>& s, const std::vector<Vec3>& y, std::vector<Vec3>& v,
                       std::vector<Vec3>& a) {
  const std::size_t n = s.size() - 1;  // segments
  std::vector<double> h(n), c(n + 1, 0.0);
  std::vector<Vec3> d(n), r(n + 1);
  for (std::size_t i = 0; i < n; ++i) {
    h[i] = s[i + 1] - s[i];
    d[i] = (y[i + 1] - y[i]) / h[i];
  }
  // Forward sweep: row i is lower * M_{i-1} + diag * M_i + upper * M_{i+1} = rhs.
  for (std::size_t i = 0; i <= n; ++i) {
    const double lower = i > 0 ? h[i - 1] : 0.0;
    const double upper = i < n ? h[i] : 0.0;
    const double diag = 2.0 * (lower + upper);
    const Vec3 rhs = 6.0 * ((i < n ? d[i] : Vec3::Zero()) - (i > 0 ? d[i - 1] : Vec3::Zero()));
    const double m = diag - (i > 0 ? lower * c[i - 1] : 0.0);
    c[i] = upper / m;
    r[i] = (rhs - (i > 0 ? Vec3(lower * r[i - 1]) : Vec3::Zero())) / m;
  }
  std::vector<Vec3> M(n + 1);
  M[n] = r[n];
  for (std::size_t i = n; i-- > 0;) M[i] = r[i] - c[i] * M[i + 1];
  v.assign(n + 1, Vec3::Zero());
  a = M;
  for (std::size_t i = 1; i < n; ++i) v[i] = d[i] - h[i] * (2.0 * M[i] + M[i + 1]) / 6.0;
}

/// Quintic Hermite segment on x in [0, 1] with value, slope and curvature given at both ends
/// (slopes and curvatures already scaled to x: V = h y', A = h^2 y''):
/// p(x) = P0 + V0 x + A0/2 x^2 + c3 x^3 + c4 x^4 + c5 x^5, c3..c5 from p, p', p'' at x = 1.
std::array<Vec3, 6> quinticHermite(const Vec3& P0, const Vec3& V0, const Vec3& A0, const Vec3& P1, const Vec3& V1,
                                   const Vec3& A1) {
  const Vec3 D = P1 - P0;
  return {P0,
          V0,
          0.5 * A0,
          10.0 * D - 6.0 * V0 - 4.0 * V1 - 1.5 * A0 + 0.5 * A1,
          -15.0 * D + 8.0 * V0 + 7.0 * V1 + 1.5 * A0 - A1,
          6.0 * D - 3.0 * V0 - 3.0 * V1 - 0.5 * A0 + 0.5 * A1};
}

/// C2 curve through the waypoints' values y_i at times s_i, from rest at s_0 to rest at s_n.
/// The clamped cubic spline is C2 but starts and stops with a jolt (y'' != 0 at the ends); taking
/// its knot slopes and curvatures and zeroing the end curvatures, each segment becomes the quintic
/// Hermite interpolant of (y, y', y'') at its two knots, so the joined curve is still C2 (shared
/// y, y', y'' at every knot) and starts and stops with zero velocity and acceleration. With two
/// waypoints it is the minimum-jerk move y0 + (y1 - y0) S(x).
std::vector<std::array<Vec3, 6>> waypointCurve(const std::vector<double>& s, const std::vector<Vec3>& y) {
  std::vector<Vec3> v, a;
  clampedCubicKnots(s, y, v, a);
  a.front() = a.back() = Vec3::Zero();
  std::vector<std::array<Vec3, 6>> out;
  for (std::size_t i = 0; i + 1 < s.size(); ++i) {
    const double h = s[i + 1] - s[i];
    out.push_back(quinticHermite(y[i], h * v[i], h * h * a[i], y[i + 1], h * v[i + 1], h * h * a[i + 1]));
  }
  return out;
}

/// The curve at tau (time since the end of the static start) as a jet: Horner in x = (tau - s_i)/h
/// with dx/dt = 1/h; outside [s_0, s_n] the first value or `last` (the last waypoint exactly, which
/// the polynomial meets only to rounding) with zero derivatives.
JVec evalCurve(const std::vector<std::array<Vec3, 6>>& poly, const std::vector<double>& s, const Vec3& last,
               double tau) {
  if (tau <= s.front()) return constantVec(poly.front()[0]);
  if (tau >= s.back()) return constantVec(last);
  const std::size_t i =
      std::min<std::size_t>(std::upper_bound(s.begin(), s.end(), tau) - s.begin() - 1, poly.size() - 1);
  const double h = s[i + 1] - s[i];
  const Jet x{(tau - s[i]) / h, 1.0 / h, 0.0};
  JVec out = constantVec(poly[i][5]);
  for (int k = 4; k >= 0; --k) out = add(scale(x, out), constantVec(poly[i][k]));
  return out;
}

}  // namespace

void BodyTrajectoryOptions::check() const {
  if (!(ramp_s > 0)) bad("options.ramp_s", "must be > 0, got " + std::to_string(ramp_s));
  if (!std::isfinite(start_angle_deg)) bad("options.start_angle_deg", "must be finite");
  if (!std::isfinite(vertical_cycles_per_loop)) bad("options.vertical_cycles_per_loop", "must be finite");
  if (tremor_terms < 0) bad("options.tremor_terms", "must be >= 0");
  if (!(tremor_min_hz > 0) || !(tremor_max_hz >= tremor_min_hz))
    bad("options.tremor_min_hz/tremor_max_hz", "need 0 < min <= max");
}

BodyTrajectory::BodyTrajectory(const TrajectorySpec& spec, std::uint64_t seed, const Pose& T_imu_camera,
                               const BodyTrajectoryOptions& options)
    : spec_(spec), options_(options), T_imu_camera_(T_imu_camera) {
  options_.check();
  const bool waypoint_path = !spec.waypoints.empty();
  if (!waypoint_path && (!(spec.radius_x > 0) || !(spec.radius_y > 0)))
    bad("trajectory.radius_x/radius_y", "must be > 0");
  if (!(spec.static_start_s >= 0)) bad("trajectory.static_start_s", "must be >= 0");
  if (!(spec.duration_s > spec.static_start_s))
    bad("trajectory.duration_s", "must exceed static_start_s (" + std::to_string(spec.static_start_s) +
                                     " s), got " + std::to_string(spec.duration_s));
  if (waypoint_path) {
    const auto& w = spec.waypoints;
    if (w.size() < 2) bad("trajectory.waypoints", "needs at least 2 waypoints, got " + std::to_string(w.size()));
    for (std::size_t i = 0; i < w.size(); ++i) {
      const std::string f = "trajectory.waypoints[" + std::to_string(i) + "].";
      if (!std::isfinite(w[i].time_s)) bad(f + "time_s", "must be finite");
      if (i == 0 && w[i].time_s != 0.0)
        bad(f + "time_s", "must be 0 (time since the end of the static start), got " + std::to_string(w[i].time_s));
      if (i > 0 && !(w[i].time_s > w[i - 1].time_s))
        bad(f + "time_s", "must be greater than the previous (" + std::to_string(w[i - 1].time_s) + ")");
      if (!w[i].position.allFinite()) bad(f + "position", "must be finite");
      if (!w[i].look_at.allFinite()) bad(f + "look_at", "must be finite");
      if (!((w[i].look_at - w[i].position).norm() > 0)) bad(f + "look_at", "must differ from position");
    }
    if (!(spec.duration_s >= spec.static_start_s + w.back().time_s))
      bad("trajectory.duration_s", "must cover static_start_s + the last waypoint's time_s (" +
                                       std::to_string(spec.static_start_s + w.back().time_s) + " s), got " +
                                       std::to_string(spec.duration_s));
    // The tremor fades in after the start and out before the stop, each within half the move.
    options_.ramp_s = std::min(options_.ramp_s, 0.5 * w.back().time_s);
  } else {
    // Short recordings: the ramp takes at most half of the moving time.
    options_.ramp_s = std::min(options_.ramp_s, 0.5 * (spec.duration_s - spec.static_start_s));
    if (!(spec.loops >= 0)) bad("trajectory.loops", "must be >= 0");
    if (!(spec.height_amplitude >= 0)) bad("trajectory.height_amplitude", "must be >= 0");
  }
  if (!(spec.tremor_amplitude_m >= 0) || !(spec.tremor_amplitude_deg >= 0))
    bad("trajectory.tremor_amplitude_m/deg", "must be >= 0");
  if (!waypoint_path && (!spec.center.allFinite() || !spec.look_at.allFinite() || !std::isfinite(spec.height)))
    bad("trajectory.center/look_at/height", "must be finite");

  phi0_ = options_.start_angle_deg * M_PI / 180.0;
  // Polar angle phi = phi0 + rate * int_0^tau S(min(s/ramp, 1)) ds; that integral reaches
  // T_move - ramp/2 at the end, where phi must have turned by 2 pi loops.
  const double t_move = spec.duration_s - spec.static_start_s;
  loop_rate_ = 2.0 * M_PI * spec.loops / (t_move - 0.5 * options_.ramp_s);

  if (waypoint_path) {
    std::vector<Vec3> centres, targets;
    for (const auto& w : spec.waypoints) {
      knot_s_.push_back(w.time_s);
      centres.push_back(w.position);
      targets.push_back(w.look_at);
    }
    centre_poly_ = waypointCurve(knot_s_, centres);
    target_poly_ = waypointCurve(knot_s_, targets);
  }

  // Tremor: per axis a few sinusoids with random frequency, phase and weight; weights sum to the
  // amplitude so that the peak never exceeds it.
  SplitMix64 rng(SplitMix64::mix(seed, 0x7472656d6f72ULL));
  for (int axis = 0; axis < 6; ++axis) {
    const double amplitude =
        axis < 3 ? spec.tremor_amplitude_m : spec.tremor_amplitude_deg * M_PI / 180.0;
    std::vector<Sinusoid> terms(options_.tremor_terms);
    double weight_sum = 0;
    for (auto& s : terms) {
      s.amplitude = 0.5 + 0.5 * rng.uniform();
      s.omega = 2.0 * M_PI *
                (options_.tremor_min_hz + (options_.tremor_max_hz - options_.tremor_min_hz) * rng.uniform());
      s.phase = 2.0 * M_PI * rng.uniform();
      weight_sum += s.amplitude;
    }
    for (auto& s : terms) s.amplitude *= weight_sum > 0 ? amplitude / weight_sum : 0.0;
    tremor_[axis] = std::move(terms);
  }

  // The look-at frame is undefined when the camera looks straight up or down (or, on a waypoint
  // path, when the camera centre runs into its look-at point). Waypoint paths are probed on every
  // segment too, however short.
  std::vector<double> probes;
  for (int i = 0; i <= 720; ++i) probes.push_back(spec.duration_s * i / 720.0);
  for (std::size_t k = 0; k + 1 < knot_s_.size(); ++k)
    for (int j = 0; j < 32; ++j)
      probes.push_back(spec.static_start_s + knot_s_[k] + (knot_s_[k + 1] - knot_s_[k]) * j / 32.0);
  const std::string aim = waypoint_path ? "trajectory.waypoints" : "trajectory.look_at";
  for (const double t : probes) {
    if (waypoint_path) {
      const double tau = t - spec.static_start_s;
      const Vec3 gap = part(evalCurve(target_poly_, knot_s_, spec.waypoints.back().look_at, tau), 0) -
                       part(evalCurve(centre_poly_, knot_s_, spec.waypoints.back().position, tau), 0);
      if (!(gap.norm() >= 0.01))
        bad(aim, "bring the camera centre within 1 cm of its look-at point (t=" + std::to_string(t) + " s)");
    }
    const Vec3 z_camera = T_world_camera(t).linear().col(2);
    if (!z_camera.allFinite() || std::abs(z_camera.z()) > std::cos(5.0 * M_PI / 180.0))
      bad(aim, "is within 5 deg of straight above/below the path (t=" + std::to_string(t) + " s)");
  }
}

double BodyTrajectory::duration() const { return spec_.duration_s; }

BodyState BodyTrajectory::state(double t) const {
  const double tau = t - spec_.static_start_s;
  const double ramp = options_.ramp_s;
  Jet weight;     // fades the tremor in (and out at the end of a waypoint path)
  JVec p_path;    // camera centre without tremor
  JVec target;    // look-at point
  if (knot_s_.empty()) {
    // Ramp jets: progress P(tau) = int S (drives the polar angle) and weight W(tau) = S (fades the
    // tremor in). Both vanish with their first two derivatives at tau = 0: exact rest before it.
    Jet progress;
    if (tau > 0) {
      const double x = tau / ramp;
      if (x < 1) {
        progress = {ramp * smoothIntegral(x), smooth(x), smoothD1(x) / ramp};
        weight = {smooth(x), smoothD1(x) / ramp, smoothD2(x) / (ramp * ramp)};
      } else {
        progress = {tau - 0.5 * ramp, 1.0, 0.0};
        weight = constant(1.0);
      }
    }
    const Jet turned = loop_rate_ * progress;  // phi - phi0
    const Jet phi = constant(phi0_) + turned;
    const Jet height =
        constant(spec_.height) + spec_.height_amplitude * sin(options_.vertical_cycles_per_loop * turned);
    // CCW ellipse (phi increasing).
    p_path = {constant(spec_.center.x()) + spec_.radius_x * cos(phi),
              constant(spec_.center.y()) + spec_.radius_y * sin(phi), height};
    target = constantVec(spec_.look_at);
  } else {
    // Waypoint curves start and stop with zero velocity and acceleration (waypointCurve); the
    // tremor weight S(tau / ramp) S((T - tau) / ramp) does the same, so the rig is exactly at rest
    // before the first waypoint and from the last one on.
    const double t_end = knot_s_.back();
    weight = fade(tau, ramp, 1.0) * fade(t_end - tau, ramp, -1.0);
    p_path = evalCurve(centre_poly_, knot_s_, spec_.waypoints.back().position, tau);
    target = evalCurve(target_poly_, knot_s_, spec_.waypoints.back().look_at, tau);
  }

  const Jet time{t, 1.0, 0.0};
  Jet tremor[6];
  for (int axis = 0; axis < 6; ++axis) {
    Jet sum;
    for (const auto& s : tremor_[axis]) sum = sum + s.amplitude * sin(s.omega * time + constant(s.phase));
    tremor[axis] = weight * sum;
  }

  // Camera centre: path + positional tremor.
  const JVec p_camera{p_path[0] + tremor[0], p_path[1] + tremor[1], p_path[2] + tremor[2]};
  // Look-at frame (x right, y down, z forward): z to the target, x = z x up, y = z x x keeps the
  // image up on the world-up side.
  const JVec z = normalized(add(target, scale(constant(-1.0), p_camera)));
  const JVec x = normalized(cross(z, constantVec(Vec3::UnitZ())));
  const JVec y = cross(z, x);
  const JMat R_world_camera =
      times(JMat{x, y, z}, times(rotX(tremor[3]), times(rotY(tremor[4]), rotZ(tremor[5]))));

  // Body = IMU: T_world_imu = T_world_camera * T_camera_imu.
  const Pose T_camera_imu = T_imu_camera_.inverse();
  const JMat R_world_imu = times(R_world_camera, constantMat(T_camera_imu.linear()));
  const JVec p_imu = add(p_camera, times(R_world_camera, constantVec(T_camera_imu.translation())));

  BodyState out;
  const Mat3 R = part(R_world_imu, 0);
  out.T_world_imu = makePose(R, part(p_imu, 0));
  out.v_world = part(p_imu, 1);
  out.a_world = part(p_imu, 2);
  // Body angular velocity: [w]x = R^T dR/dt (take the skew part against rounding).
  const Mat3 W = R.transpose() * part(R_world_imu, 1);
  out.omega_body = 0.5 * Vec3(W(2, 1) - W(1, 2), W(0, 2) - W(2, 0), W(1, 0) - W(0, 1));
  return out;
}

Pose BodyTrajectory::T_world_imu(double t) const { return state(t).T_world_imu; }
Vec3 BodyTrajectory::velocity_world(double t) const { return state(t).v_world; }
Vec3 BodyTrajectory::acceleration_world(double t) const { return state(t).a_world; }
Vec3 BodyTrajectory::angular_velocity_body(double t) const { return state(t).omega_body; }
Pose BodyTrajectory::T_world_camera(double t) const { return state(t).T_world_imu * T_imu_camera_; }

}  // namespace crackscan::sim
