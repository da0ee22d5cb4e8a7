#include "measure/crack_map.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>

#include "core/atomic_file.h"
#include "core/voxel_key.h"

namespace crackscan::measure {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;

// Class colours: AutoCAD index and a readable SVG colour of the same hue.
struct Look {
  int aci;
  const char* rgb;
  int lineweight;
};
constexpr Look kLooks[] = {{4, "#00a5d4", 13}, {5, "#1f3fff", 18}, {3, "#1a9e1a", 25},
                           {30, "#ff7f00", 35}, {1, "#e00000", 50}, {6, "#b000b0", 70}};

std::string num(double v) { return fmt::format("{:g}", v); }

std::string layerName(std::string name) {
  if (!name.empty() && name[0] == '<') name = "LT" + name.substr(1);
  if (!name.empty() && name[0] == '>') name = "GT" + name.substr(1);
  for (char& c : name) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return "CRACK_" + name;
}

int classOf(double width_mm, const std::vector<double>& edges) {
  if (!std::isfinite(width_mm)) return static_cast<int>(edges.size()) + 1;
  int k = 0;
  while (k < static_cast<int>(edges.size()) && width_mm >= edges[k]) ++k;
  return k;
}

// Width at each vertex: the nearest measured station by arc length (NaN when none is measured).
std::vector<double> vertexWidths(const Crack& c) {
  std::vector<std::pair<double, double>> st;
  for (const Station& s : c.stations)
    if (s.measured() && std::isfinite(s.width_mm)) st.emplace_back(s.s_mm, s.width_mm);
  std::sort(st.begin(), st.end());
  std::vector<double> w(c.polyline.size(), std::numeric_limits<double>::quiet_NaN());
  if (st.empty()) return w;
  double s = 0;
  for (std::size_t i = 0; i < c.polyline.size(); ++i) {
    if (i) s += 1e3 * (c.polyline[i] - c.polyline[i - 1]).norm();
    const auto it = std::lower_bound(st.begin(), st.end(), std::make_pair(s, -1e300));
    double best = 1e300;
    if (it != st.end()) best = it->first - s, w[i] = it->second;
    if (it != st.begin() && s - std::prev(it)->first < best) w[i] = std::prev(it)->second;
  }
  return w;
}

// Standard scales 1:n.
int chooseScale(double width_mm, double height_mm, const CrackMapOptions& o) {
  static const int kScales[] = {1, 2, 5, 10, 20, 25, 50, 100, 200, 250, 500, 1000, 2000, 5000};
  // Paper margins around the face [paper mm]: left 16, right 8, top 14, bottom 30.
  for (int s : kScales)
    if (width_mm / s + 24 <= o.max_paper_width_mm && height_mm / s + 44 <= o.max_paper_height_mm) return s;
  return 5000;
}

// A round length [mm] for the scale bar, about 30 paper mm long.
double scaleBarLength(int scale) {
  static const double kLengths[] = {10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000, 20000, 50000};
  double best = kLengths[0];
  for (double l : kLengths)
    if (l / scale <= 40) best = l;
  return best;
}

// Grid positions k * step within [lo, hi].
std::vector<double> gridLines(double lo, double hi, double step) {
  std::vector<double> v;
  // Integer multiples (no drift of a running sum); + 0.0 turns -0 into 0.
  for (long k = std::lround(std::ceil(lo / step)); k * step <= hi + 1e-9; ++k) v.push_back(static_cast<double>(k) * step + 0.0);
  return v;
}

std::string legendText(const WidthClass& c) { return c.name == "unmeasured" ? c.name : c.name + " mm"; }

std::string xmlEscape(const std::string& s) {
  std::string r;
  for (char c : s) {
    if (c == '<') r += "&lt;";
    else if (c == '>') r += "&gt;";
    else if (c == '&') r += "&amp;";
    else if (c == '"') r += "&quot;";
    else r += c;
  }
  return r;
}

nlohmann::json vec(const Vec3& v) { return {v.x(), v.y(), v.z()}; }
nlohmann::json vec(const Vec2& v) { return {std::round(v.x() * 1e3) / 1e3, std::round(v.y() * 1e3) / 1e3}; }

std::string faceTitle(const FaceMap& m) {
  const Face& f = m.face;
  std::string t = fmt::format("{} ({}): {:.0f} x {:.0f} mm", f.name, f.label, f.u_max_mm - f.u_min_mm,
                              f.v_max_mm - f.v_min_mm);
  if (f.kind != FaceKind::kPlane)
    t += fmt::format(", R {:.0f} mm, unrolled (u = R theta, v along the axis)", 1e3 * f.radius_m);
  return t;
}

}  // namespace

void CrackMapOptions::check() const {
  auto req = [](bool ok, const std::string& field, const std::string& why) {
    if (!ok) throw std::invalid_argument(field + ": " + why);
  };
  try {
    faces.check();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("face_") + e.what());  // the keys of the "crackmap" section
  }
  req(draw == "member" || draw == "cracked" || draw == "all", "draw", "must be member, cracked or all, got '" + draw + "'");
  req(assign_distance_mm > 0, "assign_distance_mm", "must be > 0 [mm]");
  req(outline_margin_mm >= 0, "outline_margin_mm", "must be >= 0 [mm]");
  req(outline_cell_mm > 0, "outline_cell_mm", "must be > 0 [mm]");
  req(edge_gap_mm > 0, "edge_gap_mm", "must be > 0 [mm]");
  req(grid_mm > 0, "grid_mm", "must be > 0 [mm]");
  req(max_paper_width_mm > 50 && max_paper_height_mm > 60, "max_paper_width_mm",
      "need max_paper_width_mm > 50 and max_paper_height_mm > 60 [mm]");
  req(!width_class_edges_mm.empty() && width_class_edges_mm.size() <= 6, "width_class_edges_mm", "needs 1 to 6 edges");
  for (std::size_t i = 0; i < width_class_edges_mm.size(); ++i)
    req(width_class_edges_mm[i] > 0 && (i == 0 || width_class_edges_mm[i] > width_class_edges_mm[i - 1]),
        "width_class_edges_mm", "must be positive and increasing [mm]");
  req(lookalike_clear_mm > 0, "lookalike_clear_mm", "must be > 0 [mm]");
  req(lookalike_cell_mm > 0, "lookalike_cell_mm", "must be > 0 [mm]");
}

std::vector<WidthClass> widthClasses(const std::vector<double>& e) {
  std::vector<WidthClass> out;
  const std::size_t n = e.size() + 1;
  // Spread the six looks over the classes so the widest class is always the heaviest.
  for (std::size_t k = 0; k < n; ++k) {
    WidthClass c;
    c.lo_mm = k == 0 ? 0.0 : e[k - 1];
    c.hi_mm = k < e.size() ? e[k] : std::numeric_limits<double>::infinity();
    c.name = k == 0 ? "<" + num(e[0]) : k == e.size() ? ">" + num(e.back()) : num(e[k - 1]) + "-" + num(e[k]);
    const Look& l = kLooks[n == 1 ? 5 : (k * 5) / (n - 1)];
    c.aci = l.aci;
    c.rgb = l.rgb;
    c.lineweight = l.lineweight;
    c.layer = layerName(c.name);
    out.push_back(c);
  }
  WidthClass u;
  u.name = "unmeasured";
  u.layer = "CRACK_UNMEASURED";
  u.aci = 8;
  u.rgb = "#808080";
  u.lineweight = 18;
  out.push_back(u);
  return out;
}

CrackMaps buildCrackMaps(const io::PointCloud& cloud, const CrackInventory& inv, const CrackMapOptions& o,
                         const Vec3& up_in) {
  o.check();
  const auto t0 = std::chrono::steady_clock::now();
  for (const char* f : {"nx", "ny", "nz"})
    if (!cloud.has(f)) throw std::invalid_argument(std::string("crack maps: the cloud has no '") + f + "' field (normals)");
  const auto &nx = cloud.field("nx"), &ny = cloud.field("ny"), &nz = cloud.field("nz");
  std::vector<Eigen::Vector3f> normals(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i)
    normals[i] = Eigen::Vector3f(static_cast<float>(nx[i]), static_cast<float>(ny[i]), static_cast<float>(nz[i]));
  CrackMaps out;
  out.up = up_in.norm() > 0 ? up_in.normalized() : Vec3::UnitZ();
  out.classes = widthClasses(o.width_class_edges_mm);
  out.assign_distance_mm = o.assign_distance_mm;
  out.outline_margin_mm = o.outline_margin_mm;
  FaceSearch search = findFaces(cloud.xyz, normals, o.faces, out.up, o.outline_cell_mm);
  out.samples = search.samples;
  std::vector<Face>& faces = search.faces;
  const double dmax = o.assign_distance_mm * 1e-3;

  // 1. Every crack vertex on a face.
  std::vector<std::vector<int>> face_of(inv.cracks.size());
  std::vector<std::size_t> crack_vertices(faces.size(), 0);
  for (std::size_t c = 0; c < inv.cracks.size(); ++c) {
    for (const Vec3& p : inv.cracks[c].polyline) {
      face_of[c].push_back(assignFace(faces, p, dmax, o.outline_margin_mm));
      if (face_of[c].back() >= 0) ++crack_vertices[face_of[c].back()];
    }
  }
  // 2. A cylinder seen all round: the seam where no crack crosses (largest gap of their angles).
  for (std::size_t f = 0; f < faces.size(); ++f) {
    Face& F = faces[f];
    if (F.kind == FaceKind::kPlane || F.arc_deg < 330 || crack_vertices[f] == 0) continue;
    std::vector<double> ang;
    for (std::size_t c = 0; c < inv.cracks.size(); ++c)
      for (std::size_t i = 0; i < face_of[c].size(); ++i)
        if (face_of[c][i] == static_cast<int>(f)) ang.push_back(toMap(F, inv.cracks[c].polyline[i]).x() / (1e3 * F.radius_m));
    std::sort(ang.begin(), ang.end());
    double best = ang.front() + 2 * kPi - ang.back(), start = ang.back();
    for (std::size_t i = 1; i < ang.size(); ++i)
      if (ang[i] - ang[i - 1] > best) best = ang[i] - ang[i - 1], start = ang[i - 1];
    moveSeam(F, start + 0.5 * best, o.outline_cell_mm);
  }
  // 3. Which faces are drawn.
  std::vector<char> drawn(faces.size(), o.draw == "all");
  for (std::size_t f = 0; f < faces.size(); ++f)
    if (crack_vertices[f] > 0) drawn[f] = 1;
  if (o.draw == "member") {
    for (bool grew = true; grew;) {
      grew = false;
      for (std::size_t a = 0; a < faces.size(); ++a) {
        if (drawn[a]) continue;
        for (std::size_t b = 0; b < faces.size() && !drawn[a]; ++b)
          if (drawn[b] && convexNeighbours(faces[b], faces[a], o.edge_gap_mm * 1e-3)) drawn[a] = 1, grew = true;
      }
    }
  }
  std::vector<int> map_of(faces.size(), -1);
  for (std::size_t f = 0; f < faces.size(); ++f) {
    if (!drawn[f]) {
      out.other_faces.push_back(faces[f]);
      continue;
    }
    map_of[f] = static_cast<int>(out.maps.size());
    FaceMap m;
    m.face = faces[f];
    m.svg = "crackmap_" + faces[f].name + ".svg";
    m.carries_cracks = crack_vertices[f] > 0;
    m.scale = chooseScale(m.face.u_max_mm - m.face.u_min_mm, m.face.v_max_mm - m.face.v_min_mm, o);
    out.maps.push_back(std::move(m));
  }
  // 4. Pieces: runs of vertices on one face (split where an unrolled crack crosses the seam), cut
  // where the width class changes.
  for (std::size_t c = 0; c < inv.cracks.size(); ++c) {
    const Crack& crack = inv.cracks[c];
    const std::vector<double> w = vertexWidths(crack);
    bool on_any = false;
    std::map<int, std::pair<std::size_t, Vec2>> longest;  // map -> (run length, its middle)
    std::size_t i = 0;
    const std::size_t n = crack.polyline.size();
    while (i < n) {
      const int f = face_of[c][i];
      std::size_t j = i + 1;
      std::vector<Vec2> uv;
      std::vector<int> cls;
      if (f >= 0) {
        const Face& F = faces[f];
        const double wrap = wrapMm(F);
        uv.push_back(toMap(F, crack.polyline[i]));
        cls.push_back(classOf(w[i], o.width_class_edges_mm));
        while (j < n && face_of[c][j] == f) {
          const Vec2 q = toMap(F, crack.polyline[j]);
          if (wrap > 0 && std::abs(q.x() - uv.back().x()) > 0.5 * wrap) break;
          uv.push_back(q);
          cls.push_back(classOf(w[j], o.width_class_edges_mm));
          ++j;
        }
      }
      if (f >= 0 && uv.size() >= 2) {
        on_any = true;
        FaceMap& m = out.maps[map_of[f]];
        if (std::find(m.cracks.begin(), m.cracks.end(), crack.id) == m.cracks.end()) m.cracks.push_back(crack.id);
        std::size_t a = 0;
        while (a + 1 < uv.size()) {
          std::size_t b = a + 1;
          while (b + 1 < uv.size() && cls[b] == cls[a]) ++b;
          CrackPiece p;
          p.crack_id = crack.id;
          p.width_class = cls[a];
          p.uv_mm.assign(uv.begin() + static_cast<long>(a), uv.begin() + static_cast<long>(b) + 1);
          m.pieces.push_back(std::move(p));
          a = b;
        }
        auto& L = longest[map_of[f]];
        if (uv.size() > L.first) L = {uv.size(), uv[uv.size() / 2]};
      }
      i = std::max(j, i + 1);
    }
    if (!on_any) out.cracks_not_drawn.push_back(crack.id);
    for (const auto& [mi, L] : longest) {
      CrackLabel l;
      l.crack_id = crack.id;
      l.at_mm = L.second;
      l.text = crack.stations_measured > 0 ? fmt::format("C{} {:.2f} mm", crack.id, crack.max_width_mm)
                                           : fmt::format("C{}", crack.id);
      out.maps[mi].labels.push_back(l);
    }
  }
  // 5. Look-alikes: crack-labelled points away from every kept crack, on a drawn face.
  const bool has_label = cloud.has("crack_label"), has_prob = cloud.has("crack_prob");
  out.has_labels = has_label || has_prob;
  if (out.has_labels && !out.maps.empty()) {
    const std::vector<double>& lab = cloud.field(has_label ? "crack_label" : "crack_prob");
    const double clear = o.lookalike_clear_mm * 1e-3;
    std::unordered_map<std::uint64_t, std::vector<Vec3>> near;
    for (const Crack& c : inv.cracks)
      for (std::size_t i = 0; i < c.polyline.size(); ++i) {
        const Vec3 a = c.polyline[i], b = i + 1 < c.polyline.size() ? c.polyline[i + 1] : a;
        const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm() / (0.25 * clear))));
        for (int k = 0; k < steps; ++k) {
          const Vec3 q = a + (b - a) * (static_cast<double>(k) / steps);
          near[voxelKeyOf(q, clear)].push_back(q);
        }
      }
    std::vector<Face> drawn_faces;
    for (const auto& m : out.maps) drawn_faces.push_back(m.face);
    std::vector<std::unordered_set<std::uint64_t>> taken(out.maps.size());
    const double cell = o.lookalike_cell_mm;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      if (!(lab[i] >= 0.5)) continue;
      const Vec3 p = cloud.xyz[i].cast<double>();
      bool close = false;
      for (int dx = -1; dx <= 1 && !close; ++dx)
        for (int dy = -1; dy <= 1 && !close; ++dy)
          for (int dz = -1; dz <= 1 && !close; ++dz) {
            const auto it = near.find(voxelKeyOf(p, clear, dx, dy, dz));
            if (it == near.end()) continue;
            for (const Vec3& q : it->second)
              if ((q - p).norm() <= clear) {
                close = true;
                break;
              }
          }
      if (close) continue;
      ++out.lookalike_points;
      const int f = assignFace(drawn_faces, p, dmax, o.outline_margin_mm);
      if (f < 0) continue;
      ++out.lookalike_drawn;
      const Vec2 uv = toMap(drawn_faces[f], p);
      const std::uint64_t key = packVoxelKey(voxelIndex(uv.x(), cell), voxelIndex(uv.y(), cell), 0);
      if (taken[f].insert(key).second) out.maps[f].lookalikes.push_back(uv);
    }
  }
  if (inv.cracks.empty()) out.warnings.push_back("crack maps: no crack in the inventory");
  if (!out.cracks_not_drawn.empty())
    out.warnings.push_back(fmt::format("crack maps: {} crack(s) lie on no face found", out.cracks_not_drawn.size()));
  if (faces.empty()) out.warnings.push_back("crack maps: no face found in the cloud");
  // DXF layout: faces side by side along x, a gap between them.
  double x = 0;
  for (auto& m : out.maps) {
    const double w = m.face.u_max_mm - m.face.u_min_mm;
    m.dxf_offset_mm = Vec2(x - m.face.u_min_mm, -m.face.v_min_mm);
    x += w + std::max(200.0, 0.15 * w);
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

std::string crackMapSvg(const FaceMap& m, const std::vector<WidthClass>& classes, const CrackMapOptions& o) {
  const Face& f = m.face;
  const double s = m.scale;  // map mm per paper mm
  const double u0 = f.u_min_mm, u1 = f.u_max_mm, v0 = f.v_min_mm, v1 = f.v_max_mm;
  const double L = 16 * s, R = 8 * s, T = 14 * s, B = 30 * s;
  // The legend (a row under the scale bar) may be wider than a narrow face.
  double legend_w = 11.0;
  for (const auto& c : classes) legend_w += 9.0 + 1.5 * static_cast<double>(legendText(c).size());
  const double vx = u0 - L, vy = -v1 - T, vh = (v1 - v0) + T + B;
  const double vw = std::max((u1 - u0) + L + R, (legend_w + 4.0) * s + L);
  std::ostringstream os;
  auto P = [](double v) { return fmt::format("{:.2f}", v); };
  os << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  os << fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" xmlns:inkscape=\"http://www.inkscape.org/namespaces/inkscape\" "
      "width=\"{}mm\" height=\"{}mm\" viewBox=\"{} {} {} {}\" data-units=\"mm\" data-scale=\"1:{}\" data-face=\"{}\">\n",
      P(vw / s), P(vh / s), P(vx), P(vy), P(vw), P(vh), m.scale, xmlEscape(f.name));
  os << "<title>" << xmlEscape(faceTitle(m)) << "</title>\n";
  os << "<desc>Crack map in mm on the face's map (u right, v up, seen from outside the surface"
     << (f.kind == FaceKind::kTunnel ? ", i.e. from the tunnel's inside" : "") << "); frame of the run's world; 1:"
     << m.scale << ".</desc>\n";
  os << fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#ffffff\"/>\n", P(vx), P(vy), P(vw), P(vh));
  auto layer = [&](const std::string& id, const std::string& label, const std::string& attrs) {
    os << fmt::format("<g id=\"{}\" inkscape:groupmode=\"layer\" inkscape:label=\"{}\" {}>\n", id, label, attrs);
  };
  std::string poly;
  for (const Vec2& q : f.outline_mm) poly += P(q.x()) + "," + P(-q.y()) + " ";
  layer("face", "face", "fill=\"#f3f2ee\" stroke=\"none\"");
  os << "<polygon points=\"" << poly << "\"/>\n</g>\n";
  // Grid (lines over the face's box, labels every k-th line so they are >= 10 paper mm apart).
  layer("grid", "grid 100 mm", fmt::format("stroke=\"#b4b4b4\" stroke-width=\"{}\" fill=\"none\"", P(0.12 * s)));
  const auto gu = gridLines(u0, u1, o.grid_mm), gv = gridLines(v0, v1, o.grid_mm);
  for (double u : gu) os << fmt::format("<line x1=\"{0}\" y1=\"{1}\" x2=\"{0}\" y2=\"{2}\"/>\n", P(u), P(-v0), P(-v1));
  for (double v : gv) os << fmt::format("<line x1=\"{1}\" y1=\"{0}\" x2=\"{2}\" y2=\"{0}\"/>\n", P(-v), P(u0), P(u1));
  os << "</g>\n";
  const int every = std::max(1, static_cast<int>(std::ceil(10.0 * s / o.grid_mm)));
  layer("grid-labels", "grid labels", fmt::format("font-family=\"sans-serif\" font-size=\"{}\" fill=\"#606060\"", P(2.0 * s)));
  for (std::size_t k = 0; k < gu.size(); ++k) {
    const long idx = std::lround(gu[k] / o.grid_mm);
    if (idx % every) continue;
    os << fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{:.0f}</text>\n", P(gu[k]), P(-v0 + 4.0 * s), gu[k]);
  }
  for (std::size_t k = 0; k < gv.size(); ++k) {
    const long idx = std::lround(gv[k] / o.grid_mm);
    if (idx % every) continue;
    os << fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{:.0f}</text>\n", P(u0 - 1.5 * s), P(-gv[k] + 0.7 * s), gv[k]);
  }
  os << "</g>\n";
  layer("outline", "outline", fmt::format("fill=\"none\" stroke=\"#000000\" stroke-width=\"{}\"", P(0.35 * s)));
  os << "<polygon points=\"" << poly << "\"/>\n</g>\n";
  // Look-alikes (hidden).
  layer("lookalikes", "look-alikes (rejected)", "style=\"display:none\" fill=\"#7a5c3c\"");
  for (const Vec2& q : m.lookalikes) os << fmt::format("<circle cx=\"{}\" cy=\"{}\" r=\"{}\"/>\n", P(q.x()), P(-q.y()), P(0.3 * s));
  os << "</g>\n";
  // Cracks by class.
  for (std::size_t k = 0; k < classes.size(); ++k) {
    const WidthClass& c = classes[k];
    bool any = false;
    for (const auto& p : m.pieces) any = any || p.width_class == static_cast<int>(k);
    if (!any) continue;
    // id from the DXF layer name (no '<' or '>'), e.g. "crack_lt0.1".
    std::string id = c.layer;
    for (char& ch : id) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    layer(id, "cracks " + xmlEscape(c.name) + (c.name == "unmeasured" ? "" : " mm"),
          fmt::format("fill=\"none\" stroke=\"{}\" stroke-width=\"{}\" stroke-linecap=\"round\" stroke-linejoin=\"round\"",
                      c.rgb, P(0.01 * c.lineweight * s * 1.6)));
    for (const auto& p : m.pieces) {
      if (p.width_class != static_cast<int>(k)) continue;
      os << "<polyline data-crack=\"" << p.crack_id << "\" points=\"";
      for (const Vec2& q : p.uv_mm) os << P(q.x()) << "," << P(-q.y()) << " ";
      os << "\"/>\n";
    }
    os << "</g>\n";
  }
  layer("labels", "labels", fmt::format("font-family=\"sans-serif\" font-size=\"{}\" fill=\"#000000\"", P(2.5 * s)));
  for (const auto& l : m.labels)
    os << fmt::format("<text x=\"{}\" y=\"{}\" data-crack=\"{}\">{}</text>\n", P(l.at_mm.x() + 1.0 * s),
                      P(-l.at_mm.y() - 1.0 * s), l.crack_id, xmlEscape(l.text));
  os << "</g>\n";
  // Title, scale bar, legend.
  layer("title", "title", fmt::format("font-family=\"sans-serif\" fill=\"#000000\" font-size=\"{}\"", P(3.0 * s)));
  os << fmt::format("<text x=\"{}\" y=\"{}\">{}</text>\n", P(u0), P(-v1 - 6.0 * s), xmlEscape(faceTitle(m)));
  os << fmt::format("<text x=\"{}\" y=\"{}\" font-size=\"{}\">mm on the face; grid {} mm; 1:{}</text>\n", P(u0),
                    P(-v1 - 2.0 * s), P(2.2 * s), num(o.grid_mm), m.scale);
  os << "</g>\n";
  const double bar = scaleBarLength(m.scale), by = -v0 + 10.0 * s, bh = 1.2 * s;
  layer("scale", "scale bar", fmt::format("font-family=\"sans-serif\" font-size=\"{}\"", P(2.2 * s)));
  for (int k = 0; k < 4; ++k)
    os << fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{}\" stroke=\"#000000\" stroke-width=\"{}\"/>\n",
                      P(u0 + k * bar / 4), P(by), P(bar / 4), P(bh), k % 2 ? "#ffffff" : "#000000", P(0.1 * s));
  os << fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">0</text>\n", P(u0), P(by + bh + 3.0 * s));
  os << fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{} mm</text>\n", P(u0 + bar), P(by + bh + 3.0 * s), num(bar));
  os << "</g>\n";
  layer("legend", "legend", fmt::format("font-family=\"sans-serif\" font-size=\"{}\"", P(2.2 * s)));
  double lx = u0;
  const double ly = by + bh + 8.0 * s;
  os << fmt::format("<text x=\"{}\" y=\"{}\">width:</text>\n", P(lx), P(ly + 0.8 * s));
  lx += 11.0 * s;
  for (const auto& c : classes) {
    os << fmt::format("<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{}\" stroke-width=\"{}\" stroke-linecap=\"round\"/>\n",
                      P(lx), P(ly), P(lx + 5.0 * s), P(ly), c.rgb, P(0.01 * c.lineweight * s * 1.6));
    const std::string text = legendText(c);
    os << fmt::format("<text x=\"{}\" y=\"{}\">{}</text>\n", P(lx + 6.0 * s), P(ly + 0.8 * s), xmlEscape(text));
    lx += (9.0 + 1.5 * static_cast<double>(text.size())) * s;
  }
  os << "</g>\n</svg>\n";
  return os.str();
}

DxfDrawing crackMapsDxf(const CrackMaps& maps, const CrackMapOptions& o) {
  DxfDrawing d;
  d.layers = {{"OUTLINE", 7, 35, false}, {"GRID", 8, 13, false}, {"SCALE", 7, 25, false},
              {"LABELS", 7, 18, false},  {"TITLE", 7, 25, false}};
  for (const auto& c : maps.classes) d.layers.push_back({c.layer, c.aci, c.lineweight, false});
  d.layers.push_back({"LOOKALIKE", 33, 13, true});
  for (const auto& m : maps.maps) {
    const Face& f = m.face;
    const Vec2 off = m.dxf_offset_mm;
    const double s = m.scale, u0 = f.u_min_mm, u1 = f.u_max_mm, v0 = f.v_min_mm, v1 = f.v_max_mm;
    DxfPolyline outline{"OUTLINE", {}, true};
    for (const Vec2& q : f.outline_mm) outline.points.push_back(q + off);
    d.polylines.push_back(outline);
    for (double u : gridLines(u0, u1, o.grid_mm)) d.polylines.push_back({"GRID", {Vec2(u, v0) + off, Vec2(u, v1) + off}, false});
    for (double v : gridLines(v0, v1, o.grid_mm)) d.polylines.push_back({"GRID", {Vec2(u0, v) + off, Vec2(u1, v) + off}, false});
    for (const auto& p : m.pieces) {
      DxfPolyline pl{maps.classes[p.width_class].layer, {}, false};
      for (const Vec2& q : p.uv_mm) pl.points.push_back(q + off);
      d.polylines.push_back(std::move(pl));
    }
    for (const auto& l : m.labels) d.texts.push_back({"LABELS", l.at_mm + off + Vec2(s, s), 2.5 * s, l.text});
    for (const Vec2& q : m.lookalikes) d.points.push_back({"LOOKALIKE", q + off});
    d.texts.push_back({"TITLE", Vec2(u0, v1 + 5.0 * s) + off, 3.0 * s, faceTitle(m)});
    const double bar = scaleBarLength(m.scale), by = v0 - 12.0 * s;
    d.polylines.push_back({"SCALE", {Vec2(u0, by) + off, Vec2(u0 + bar, by) + off}, false});
    for (int k = 0; k <= 4; ++k)
      d.polylines.push_back({"SCALE", {Vec2(u0 + k * bar / 4, by) + off, Vec2(u0 + k * bar / 4, by + 1.2 * s) + off}, false});
    d.texts.push_back({"SCALE", Vec2(u0 + bar + 2.0 * s, by) + off, 2.2 * s, num(bar) + " mm"});
  }
  return d;
}

nlohmann::json crackMapsJson(const CrackMaps& maps, const std::string& dxf_name) {
  nlohmann::json j;
  j["units"] = "mm";
  j["frame"] = {{"name", maps.frame},
                {"note", "map coordinates [mm] on each face; origin [m] and axes in the run's world frame "
                         "(odometry: the first IMU frame; docs/frames.md)"},
                {"up", vec(maps.up)}};
  j["dxf"] = dxf_name;
  j["assign"] = {{"distance_mm", maps.assign_distance_mm}, {"margin_mm", maps.outline_margin_mm}};
  j["width_classes"] = nlohmann::json::array();
  for (const auto& c : maps.classes)
    j["width_classes"].push_back({{"name", c.name}, {"layer", c.layer}, {"lo_mm", c.lo_mm},
                                  {"hi_mm", std::isfinite(c.hi_mm) ? nlohmann::json(c.hi_mm) : nlohmann::json(nullptr)},
                                  {"color", c.rgb}, {"aci", c.aci}, {"lineweight_mm", 0.01 * c.lineweight}});
  auto faceJson = [](const Face& f) {
    nlohmann::json o{{"name", f.name},
                     {"kind", toString(f.kind)},
                     {"label", f.label},
                     {"origin", vec(f.origin)},
                     {"axes", {{"u", vec(f.e_u)}, {"v", vec(f.e_v)}, {"n", vec(f.e_n)}}},
                     {"size_mm", vec(Vec2(f.u_max_mm - f.u_min_mm, f.v_max_mm - f.v_min_mm))},
                     {"bbox_mm", {f.u_min_mm, f.v_min_mm, f.u_max_mm, f.v_max_mm}},
                     {"area_m2", f.area_m2},
                     {"samples", f.samples},
                     {"rms_mm", f.rms_mm}};
    if (f.kind != FaceKind::kPlane) {
      o["radius_m"] = f.radius_m;
      o["arc_deg"] = f.arc_deg;
      o["circumference_mm"] = wrapMm(f);
    }
    o["outline_mm"] = nlohmann::json::array();
    for (const Vec2& q : f.outline_mm) o["outline_mm"].push_back(vec(q));
    return o;
  };
  j["faces"] = nlohmann::json::array();
  for (const auto& m : maps.maps) {
    nlohmann::json o = faceJson(m.face);
    o["svg"] = m.svg;
    o["scale"] = "1:" + std::to_string(m.scale);
    o["carries_cracks"] = m.carries_cracks;
    o["cracks"] = m.cracks;
    o["dxf_offset_mm"] = vec(m.dxf_offset_mm);
    o["lookalike_points"] = m.lookalikes.size();
    o["pieces"] = nlohmann::json::array();
    for (const auto& p : m.pieces) {
      nlohmann::json pts = nlohmann::json::array();
      for (const Vec2& q : p.uv_mm) pts.push_back(vec(q));
      o["pieces"].push_back({{"crack", p.crack_id}, {"class", maps.classes[p.width_class].name}, {"points_mm", pts}});
    }
    o["labels"] = nlohmann::json::array();
    for (const auto& l : m.labels) o["labels"].push_back({{"crack", l.crack_id}, {"at_mm", vec(l.at_mm)}, {"text", l.text}});
    j["faces"].push_back(std::move(o));
  }
  j["faces_not_drawn"] = nlohmann::json::array();
  for (const auto& f : maps.other_faces)
    j["faces_not_drawn"].push_back({{"name", f.name}, {"kind", toString(f.kind)}, {"label", f.label}, {"area_m2", f.area_m2},
                                    {"origin", vec(f.origin)}, {"normal_or_axis", vec(f.kind == FaceKind::kPlane ? f.e_n : f.e_v)}});
  j["faces_found"] = maps.maps.size() + maps.other_faces.size();
  j["face_samples"] = maps.samples;
  j["cracks_not_drawn"] = maps.cracks_not_drawn;
  j["lookalikes"] = {{"source", maps.has_labels ? "crack-labelled cloud points farther than lookalike_clear_mm from every kept crack"
                                                : "none (the cloud has no crack_label or crack_prob)"},
                     {"points", maps.lookalike_points},
                     {"on_drawn_faces", maps.lookalike_drawn}};
  j["warnings"] = maps.warnings;
  return j;
}

CrackMaps readCrackMapsJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the crack-map index");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": not valid JSON (" + e.what() + ")");
  }
  auto v3 = [&](const nlohmann::json& a, const std::string& what) {
    if (!a.is_array() || a.size() != 3) throw std::runtime_error(path + ": " + what + ": expected [x, y, z]");
    return Vec3(a[0].get<double>(), a[1].get<double>(), a[2].get<double>());
  };
  auto v2 = [&](const nlohmann::json& a, const std::string& what) {
    if (!a.is_array() || a.size() != 2) throw std::runtime_error(path + ": " + what + ": expected [u, v]");
    return Vec2(a[0].get<double>(), a[1].get<double>());
  };
  CrackMaps maps;
  try {
    if (j.value("units", std::string()) != "mm") throw std::runtime_error(path + ": units: expected \"mm\"");
    maps.up = v3(j.at("frame").at("up"), "frame.up");
    maps.frame = j.at("frame").value("name", std::string("world"));
    maps.assign_distance_mm = j.at("assign").at("distance_mm").get<double>();
    maps.outline_margin_mm = j.at("assign").at("margin_mm").get<double>();
    std::map<std::string, int> cls;
    for (const auto& c : j.at("width_classes")) {
      WidthClass w;
      w.name = c.at("name").get<std::string>();
      w.layer = c.value("layer", std::string());
      w.lo_mm = c.value("lo_mm", 0.0);
      w.hi_mm = c.at("hi_mm").is_null() ? std::numeric_limits<double>::infinity() : c.at("hi_mm").get<double>();
      w.rgb = c.value("color", std::string("#000000"));
      w.aci = c.value("aci", 7);
      w.lineweight = static_cast<int>(std::lround(100 * c.value("lineweight_mm", 0.25)));
      cls[w.name] = static_cast<int>(maps.classes.size());
      maps.classes.push_back(w);
    }
    const auto& faces = j.at("faces");
    for (std::size_t k = 0; k < faces.size(); ++k) {
      const auto& o = faces[k];
      const std::string at = "faces[" + std::to_string(k) + "]";
      FaceMap m;
      Face& f = m.face;
      f.id = static_cast<int>(k);
      f.name = o.at("name").get<std::string>();
      f.kind = faceKindFromString(o.at("kind").get<std::string>());
      f.label = o.value("label", std::string());
      f.origin = v3(o.at("origin"), at + ".origin");
      f.e_u = v3(o.at("axes").at("u"), at + ".axes.u");
      f.e_v = v3(o.at("axes").at("v"), at + ".axes.v");
      f.e_n = v3(o.at("axes").at("n"), at + ".axes.n");
      if (f.kind != FaceKind::kPlane) {
        f.radius_m = o.at("radius_m").get<double>();
        f.arc_deg = o.value("arc_deg", 0.0);
        if (!(f.radius_m > 0)) throw std::runtime_error(path + ": " + at + ".radius_m must be > 0");
      }
      const auto& bb = o.at("bbox_mm");
      f.u_min_mm = bb.at(0).get<double>();
      f.v_min_mm = bb.at(1).get<double>();
      f.u_max_mm = bb.at(2).get<double>();
      f.v_max_mm = bb.at(3).get<double>();
      f.area_m2 = o.value("area_m2", 0.0);
      for (const auto& q : o.at("outline_mm")) f.outline_mm.push_back(v2(q, at + ".outline_mm"));
      m.svg = o.at("svg").get<std::string>();
      m.carries_cracks = o.value("carries_cracks", false);
      m.cracks = o.value("cracks", std::vector<int>());
      const std::string sc = o.value("scale", std::string("1:10"));
      m.scale = sc.size() > 2 ? std::stoi(sc.substr(2)) : 10;
      m.dxf_offset_mm = v2(o.at("dxf_offset_mm"), at + ".dxf_offset_mm");
      for (const auto& p : o.at("pieces")) {
        CrackPiece cp;
        cp.crack_id = p.at("crack").get<int>();
        const std::string cname = p.at("class").get<std::string>();
        if (!cls.count(cname)) throw std::runtime_error(path + ": " + at + ".pieces: unknown width class '" + cname + "'");
        cp.width_class = cls[cname];
        for (const auto& q : p.at("points_mm")) cp.uv_mm.push_back(v2(q, at + ".pieces.points_mm"));
        m.pieces.push_back(std::move(cp));
      }
      for (const auto& l : o.value("labels", nlohmann::json::array()))
        m.labels.push_back({l.at("crack").get<int>(), v2(l.at("at_mm"), at + ".labels"), l.at("text").get<std::string>()});
      maps.maps.push_back(std::move(m));
    }
    maps.cracks_not_drawn = j.value("cracks_not_drawn", std::vector<int>());
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  return maps;
}

std::vector<std::string> writeCrackMaps(const CrackMaps& maps, const CrackMapOptions& o, const std::string& dir) {
  std::vector<std::string> files;
  for (const auto& m : maps.maps) {
    writeFileAtomically((fs::path(dir) / m.svg).string(), crackMapSvg(m, maps.classes, o));
    files.push_back(m.svg);
  }
  writeDxf(crackMapsDxf(maps, o), (fs::path(dir) / "crackmaps.dxf").string());
  files.push_back("crackmaps.dxf");
  writeFileAtomically((fs::path(dir) / "crackmaps.json").string(), crackMapsJson(maps, "crackmaps.dxf").dump(1) + "\n");
  files.push_back("crackmaps.json");
  return files;
}

}  // namespace crackscan::measure
