#pragma once
// Crack maps: each face of the member drawn as an elevation in mm (planes as seen from outside,
// cylinders and tunnel linings unrolled about their axis) with its outline, a grid, a scale bar,
// and every crack as its polyline in the colour and line weight of its width class, labelled
// with its ID and maximum width; crack-labelled cloud points that belong to no kept crack (the
// look-alikes the inventory did not keep) on their own layer, hidden by default. Written as one
// SVG per face, one DXF of all faces side by side, and a JSON index (docs/crack-maps.md).
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "core/field_visitor.h"
#include "io/point_cloud.h"
#include "measure/dxf.h"
#include "measure/faces.h"
#include "measure/inventory.h"

namespace crackscan::measure {

struct CrackMapOptions {
  bool enabled = true;                 ///< write the crack maps in the measurement stage
  FaceOptions faces;                   ///< face search (keys "face_...")
  /// Which faces are drawn: member (faces carrying a crack and the faces meeting them along
  /// convex edges, repeatedly: the member's other faces, not a support under it or the ground at
  /// its foot) | cracked (faces carrying a crack) | all (every face found).
  std::string draw = "member";
  double assign_distance_mm = 15.0;    ///< [mm] a crack point lies on a face at most this far from its surface
  double outline_margin_mm = 20.0;     ///< [mm] and at most this far outside its outline
  double outline_cell_mm = 10.0;       ///< [mm] raster of the face outline (a concave hull)
  double edge_gap_mm = 40.0;           ///< [mm] faces closer than this meet (member faces)
  double grid_mm = 100.0;              ///< [mm] grid spacing on the map
  /// [mm] the SVG scale is the smallest of 1:1, 1:2, 1:5, 1:10, 1:20, 1:25, 1:50, ... at which the
  /// drawing is at most this wide and max_paper_height_mm high.
  double max_paper_width_mm = 380.0;
  double max_paper_height_mm = 260.0;  ///< [mm]
  /// [mm] upper edges of the width classes (< 0.1, 0.1-0.2, 0.2-0.3, 0.3-0.5, 0.5-1, > 1 mm).
  std::vector<double> width_class_edges_mm = {0.1, 0.2, 0.3, 0.5, 1.0};
  double lookalike_clear_mm = 10.0;    ///< [mm] crack-labelled points farther than this from every kept crack are look-alikes
  double lookalike_cell_mm = 2.0;      ///< [mm] look-alike points are thinned to one per cell of the map
  void check() const;
};

/// The "crackmap" section of the pipeline YAML.
template <class V>
void visitFields(CrackMapOptions& o, V& v) {
  v("enabled", o.enabled, "write crackmap_<face>.svg, crackmaps.dxf, crackmaps.json");
  v("draw", o.draw, "member | cracked | all: which faces are drawn");
  v("assign_distance_mm", o.assign_distance_mm, "[mm] crack points on a face at most this far from its surface");
  v("outline_margin_mm", o.outline_margin_mm, "[mm] and at most this far outside its outline");
  v("outline_cell_mm", o.outline_cell_mm, "[mm] raster of the face outline");
  v("edge_gap_mm", o.edge_gap_mm, "[mm] faces this close meet (member faces)");
  v("grid_mm", o.grid_mm, "[mm] grid spacing");
  v("max_paper_width_mm", o.max_paper_width_mm, "[mm] SVG: smallest standard scale that fits this width");
  v("max_paper_height_mm", o.max_paper_height_mm, "[mm] and this height");
  v("width_class_edges_mm", o.width_class_edges_mm, "[mm] upper edges of the width classes");
  v("lookalike_clear_mm", o.lookalike_clear_mm, "[mm] crack points this far from every kept crack are look-alikes");
  v("lookalike_cell_mm", o.lookalike_cell_mm, "[mm] look-alike points thinned to one per map cell");
  auto faces = prefixKeys(v, "face_");
  visitFields(o.faces, faces);
}

/// A width class and how it is drawn.
struct WidthClass {
  double lo_mm = 0, hi_mm = 0;  ///< [lo, hi); the last class is open; the unmeasured class has lo = hi = 0
  std::string name;             ///< "<0.1", "0.1-0.2", ..., ">1", "unmeasured"
  std::string layer;            ///< DXF layer: CRACK_<name>
  int aci = 7;                  ///< AutoCAD colour index
  std::string rgb;              ///< "#rrggbb" (SVG)
  int lineweight = 25;          ///< [1/100 mm] on paper
};
/// The classes of the edges, then "unmeasured" (cracks without a measured station).
std::vector<WidthClass> widthClasses(const std::vector<double>& edges_mm);

/// A run of one crack on one face in one width class (vertices shared with the next run).
struct CrackPiece {
  int crack_id = 0;
  int width_class = 0;          ///< index into widthClasses()
  std::vector<Vec2> uv_mm;
};

struct CrackLabel {
  int crack_id = 0;
  Vec2 at_mm = Vec2::Zero();    ///< on the crack (the middle of its longest run on the face)
  std::string text;             ///< "C3 0.42 mm"
};

struct FaceMap {
  Face face;
  std::string svg;              ///< file name: crackmap_<face name>.svg
  bool carries_cracks = false;
  std::vector<int> cracks;      ///< ids drawn on it
  std::vector<CrackPiece> pieces;
  std::vector<CrackLabel> labels;
  std::vector<Vec2> lookalikes; ///< [mm]
  int scale = 10;               ///< SVG scale 1:scale
  Vec2 dxf_offset_mm = Vec2::Zero();  ///< DXF position = map position + this
};

struct CrackMaps {
  std::vector<FaceMap> maps;            ///< the drawn faces
  std::vector<Face> other_faces;        ///< found, not drawn
  std::vector<WidthClass> classes;
  Vec3 up = Vec3::UnitZ();              ///< world up used for the map frames
  std::string frame = "world";
  double assign_distance_mm = 15.0, outline_margin_mm = 20.0;  ///< how points were put on faces
  std::size_t samples = 0;              ///< face search samples
  std::vector<int> cracks_not_drawn;    ///< no point on any face
  std::size_t lookalike_points = 0;     ///< crack-labelled cloud points off every kept crack
  std::size_t lookalike_drawn = 0;      ///< of them on a drawn face (before thinning)
  bool has_labels = false;              ///< the cloud had crack_label / crack_prob
  double seconds = 0;
  std::vector<std::string> warnings;
};

/// Finds the faces of `cloud` (needs nx ny nz; crack_label or crack_prob for the look-alikes) and
/// draws the cracks of `inventory` on them. `up` is the world's up direction (unit).
/// Throws std::invalid_argument for bad options or a cloud without normals.
CrackMaps buildCrackMaps(const io::PointCloud& cloud, const CrackInventory& inventory, const CrackMapOptions& options,
                         const Vec3& up = Vec3::UnitZ());

/// The SVG of one face (mm, 1:scale; layers as groups, look-alikes hidden).
std::string crackMapSvg(const FaceMap& map, const std::vector<WidthClass>& classes, const CrackMapOptions& options);
/// All drawn faces side by side in one drawing (mm): layers OUTLINE, GRID, SCALE, LABELS, TITLE,
/// one CRACK_<class> per width class, LOOKALIKE (off).
DxfDrawing crackMapsDxf(const CrackMaps& maps, const CrackMapOptions& options);
/// The index: units, frame, width classes, per face its file, kind, frame (origin, axes),
/// outline, cracks, the drawn pieces, DXF offset; faces not drawn; look-alike counts.
nlohmann::json crackMapsJson(const CrackMaps& maps, const std::string& dxf_name);
/// Reads the index back (faces, frames, outlines, pieces); throws std::runtime_error naming the
/// file and field.
CrackMaps readCrackMapsJson(const std::string& path);

/// Writes crackmap_<face>.svg per drawn face, crackmaps.dxf and crackmaps.json into `dir`
/// (atomically); returns the file names written.
std::vector<std::string> writeCrackMaps(const CrackMaps& maps, const CrackMapOptions& options, const std::string& dir);

}  // namespace crackscan::measure
