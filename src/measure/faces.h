#pragma once
// Faces of a member found in its point cloud: planes, cylinders seen from outside (a pier) and
// from inside (a tunnel lining). Each face has a 2D map frame in mm: a plane is projected onto
// itself, a cylinder is unrolled about its axis (u = R theta, v along the axis), so distances on
// the map are distances on the surface.
#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

#include "core/pose.h"

namespace crackscan::measure {

/// Shape detection on a voxel sample of the cloud: oriented-point RANSAC in the manner of
/// Schnabel et al. 2007 (planes from one oriented point, cylinders from two), the candidate with
/// the most inliers first, each refined by least squares and cut to its largest connected part.
struct FaceOptions {
  double sample_mm = 10.0;        ///< [mm] voxel of the sample the faces are found on
  double distance_mm = 8.0;       ///< [mm] an inlier lies this close to the surface
  double normal_deg = 20.0;       ///< [deg] and its normal this close to the surface normal
  double connect_mm = 30.0;       ///< [mm] inliers this close are one face (largest connected part kept)
  double min_area_m2 = 0.01;      ///< [m^2] smaller faces are not kept
  /// [mm] nor faces narrower than this on average (area / longest side of the bounding box: the
  /// strips along rounded, smoothed edges)
  double min_width_mm = 25.0;
  /// [mm] coplanar faces closer than this are one face (a slab's bottom cut by its supports;
  /// its outline is the convex hull of its parts); 0 = no merging
  double merge_gap_mm = 250.0;
  double min_radius_m = 0.05;     ///< [m] cylinders at least this radius
  double max_radius_m = 8.0;      ///< [m] and at most this (a flatter one is a plane)
  double min_arc_deg = 60.0;      ///< [deg] a cylinder covers at least this arc
  double pair_max_m = 1.0;        ///< [m] the two oriented points of a cylinder candidate at most this apart
  int candidates = 200;           ///< [-] plane and cylinder candidates per round, each
  int max_faces = 40;             ///< [-] at most this many faces
  std::uint64_t seed = 1;         ///< [-] random sampling
  /// The cloud's normals point out of the surface (towards the sensor): a plane's inliers must
  /// face its way. Set by the caller (the measurement stage: when fusion culled back faces), not
  /// a YAML key.
  bool oriented_normals = false;
  void check() const;
};

template <class V>
void visitFields(FaceOptions& o, V& v) {
  v("sample_mm", o.sample_mm, "[mm] voxel of the sample faces are found on");
  v("distance_mm", o.distance_mm, "[mm] inliers lie this close to the surface");
  v("normal_deg", o.normal_deg, "[deg] inlier normals this close to the surface normal");
  v("connect_mm", o.connect_mm, "[mm] inliers this close are one face");
  v("min_area_m2", o.min_area_m2, "[m^2] smaller faces are not kept");
  v("min_width_mm", o.min_width_mm, "[mm] nor faces narrower on average (strips along rounded edges)");
  v("merge_gap_mm", o.merge_gap_mm, "[mm] coplanar faces closer than this are one face (0 = never)");
  v("min_radius_m", o.min_radius_m, "[m] smallest cylinder radius");
  v("max_radius_m", o.max_radius_m, "[m] largest cylinder radius (flatter: a plane)");
  v("min_arc_deg", o.min_arc_deg, "[deg] a cylinder covers at least this arc");
  v("pair_max_m", o.pair_max_m, "[m] cylinder candidates from two points at most this apart");
  v("candidates", o.candidates, "plane and cylinder candidates per round, each");
  v("max_faces", o.max_faces, "at most this many faces");
  v("seed", o.seed, "random sampling");
}

enum class FaceKind { kPlane, kCylinder, kTunnel };
std::string toString(FaceKind k);          ///< "plane" | "cylinder" | "tunnel"
FaceKind faceKindFromString(const std::string& s);  ///< throws std::invalid_argument naming the value

/// One face and its map frame (all map coordinates in mm).
/// Plane: p = origin + 1e-3 (u e_u + v e_v) + w e_n; e_u x e_v = e_n, the outward normal, so the
/// map is the face seen from outside, not mirrored.
/// Cylinder / tunnel: the axis runs through `origin` along e_v; e_n is the radial direction of
/// the seam (u = 0) and e_u the tangent there, the direction u grows: u = 1e3 R theta, theta the
/// angle from e_n towards e_u in [0, 2 pi); v = 1e3 (p - origin) . e_v. e_u = e_v x e_n for a
/// cylinder seen from outside, e_n x e_v for a tunnel seen from inside (outward = towards the axis).
struct Face {
  int id = 0;
  std::string name;                 ///< "face0-plane"
  FaceKind kind = FaceKind::kPlane;
  std::string label;                ///< top | bottom | side (planes, by the up direction), cylinder | tunnel
  Vec3 origin = Vec3::Zero();       ///< [m] world point of map (0, 0) (cylinder: on the axis)
  Vec3 e_u = Vec3::UnitX(), e_v = Vec3::UnitY(), e_n = Vec3::UnitZ();
  double radius_m = 0;              ///< cylinder / tunnel
  std::vector<Vec2> outline_mm;     ///< closed polygon on the map (last point != first)
  double u_min_mm = 0, u_max_mm = 0, v_min_mm = 0, v_max_mm = 0;  ///< bounding box of the outline
  double area_m2 = 0;               ///< sampled surface area
  std::size_t samples = 0;          ///< voxel samples on the face
  double rms_mm = 0;                ///< [mm] RMS distance of its samples to the surface
  double arc_deg = 0;               ///< cylinder / tunnel: arc covered by its samples
  std::vector<Vec3> points;         ///< [m] its samples (not written; for outlines and adjacency)
};

/// Map position [mm] of a world point (cylinder: unrolled; the part off the surface is dropped).
Vec2 toMap(const Face& f, const Vec3& p_world);
/// Signed distance [m] of a world point from the surface, positive outwards.
double offSurface(const Face& f, const Vec3& p_world);
/// The surface point [m] at a map position [mm], `w_m` outwards of the surface (the inverse of toMap).
Vec3 fromMap(const Face& f, const Vec2& uv_mm, double w_m = 0.0);
/// Outward unit normal of the surface at (the foot point of) a world point.
Vec3 normalAt(const Face& f, const Vec3& p_world);
/// Circumference [mm] of a cylinder / tunnel (0 for a plane): u wraps at this value.
double wrapMm(const Face& f);

/// Whether a map point lies inside the face's outline or at most margin_mm outside it.
bool nearOutline(const Face& f, const Vec2& uv_mm, double margin_mm);

/// Recomputes the outline, the bounding box and the area from f.points (raster of cell_mm on the
/// map, closed by one cell, outer boundary; a cylinder that covers the whole circle is a
/// rectangle u in [0, circumference]).
void computeOutline(Face& f, double cell_mm);

/// Puts the seam of a cylinder / tunnel (u = 0) at the angle `theta_rad` of the current map
/// (e_n, e_u turned about e_v) and recomputes the outline; no-op for planes.
void moveSeam(Face& f, double theta_rad, double cell_mm);

struct FaceSearch {
  std::vector<Face> faces;          ///< largest first
  std::size_t samples = 0;          ///< voxel samples with a normal
  std::size_t unassigned = 0;       ///< samples on no face
  double seconds = 0;
};

/// Finds the faces of a cloud with per-point normals (any sign; the majority sign decides the
/// outward side). `up` (world, unit) names planes top / bottom / side and orients their map
/// (vertical faces: v up; others: u along the longest extent). Throws std::invalid_argument for
/// bad options or a normals array of another size.
FaceSearch findFaces(const std::vector<Eigen::Vector3f>& xyz, const std::vector<Eigen::Vector3f>& normals,
                     const FaceOptions& options, const Vec3& up = Vec3::UnitZ(), double outline_cell_mm = 10.0);

/// The face a world point lies on: the nearest surface within max_distance_m among the faces whose
/// outline it lies in (or within margin_mm of); -1 when none.
int assignFace(const std::vector<Face>& faces, const Vec3& p_world, double max_distance_m, double margin_mm);

/// Whether faces a and b meet along a convex edge (as the faces of one solid: each lies behind
/// the other's outward side near where they meet, closer than gap_m, and each lies behind the
/// other's surface: at most 5 % of its points more than gap_m / 4 in front of it). Concave corners (a
/// support under a slab, the ground at a pier's foot) and faces that reach out in front (a
/// support wider than the slab on it) are not convex neighbours.
bool convexNeighbours(const Face& a, const Face& b, double gap_m);

}  // namespace crackscan::measure
