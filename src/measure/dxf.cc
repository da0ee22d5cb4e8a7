#include "measure/dxf.h"

#include <dl_creationadapter.h>
#include <dl_dxf.h>

#include <unistd.h>

#include <filesystem>
#include <memory>
#include <set>
#include <stdexcept>

namespace crackscan::measure {
namespace {

namespace fs = std::filesystem;

// Collects the entities the crack maps use; the rest of a file is ignored.
class Reader : public DL_CreationAdapter {
 public:
  DxfDrawing drawing;
  bool in_polyline = false;

  void addLayer(const DL_LayerData& d) override {
    DxfLayer l;
    l.name = d.name;
    const DL_Attributes a = getAttributes();
    l.color = std::abs(a.getColor());
    l.lineweight = a.getWidth();
    l.off = d.off || a.getColor() < 0;
    drawing.layers.push_back(l);
  }
  void addPolyline(const DL_PolylineData& d) override {
    DxfPolyline p;
    p.layer = getAttributes().getLayer();
    p.closed = (d.flags & 1) != 0;
    drawing.polylines.push_back(p);
    in_polyline = true;
  }
  void addVertex(const DL_VertexData& d) override {
    if (in_polyline && !drawing.polylines.empty()) drawing.polylines.back().points.emplace_back(d.x, d.y);
  }
  void endSequence() override { in_polyline = false; }
  void addText(const DL_TextData& d) override {
    in_polyline = false;
    DxfText t;
    t.layer = getAttributes().getLayer();
    t.at = Vec2(d.ipx, d.ipy);
    t.height_mm = d.height;
    t.text = d.text;
    drawing.texts.push_back(t);
  }
  void addPoint(const DL_PointData& d) override {
    in_polyline = false;
    drawing.points.push_back({getAttributes().getLayer(), Vec2(d.x, d.y)});
  }
  void setVariableInt(const std::string& key, int value, int) override {
    if (key == "$INSUNITS") drawing.insunits = value;
  }
};

DL_Attributes attributes(const std::string& layer) {
  // Colour and line weight BYLAYER (256, -1).
  return DL_Attributes(layer, 256, -1, "BYLAYER", 1.0);
}

}  // namespace

const DxfLayer* DxfDrawing::layer(const std::string& name) const {
  for (const auto& l : layers)
    if (l.name == name) return &l;
  return nullptr;
}

void writeDxf(const DxfDrawing& d, const std::string& path) {
  std::set<std::string> names{"0"};
  for (const auto& l : d.layers) names.insert(l.name);
  auto need = [&](const std::string& layer, const char* what) {
    if (!names.count(layer)) throw std::invalid_argument(path + ": " + what + " on undeclared layer '" + layer + "'");
  };
  for (const auto& p : d.polylines) need(p.layer, "polyline");
  for (const auto& t : d.texts) need(t.layer, "text");
  for (const auto& p : d.points) need(p.layer, "point");

  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    DL_Dxf dxf;
    DL_WriterA dw(tmp.c_str(), DL_Codes::AC1015);
    if (dw.openFailed()) throw std::runtime_error(path + ": cannot write the DXF");
    dxf.writeHeader(dw);
    dw.dxfString(9, "$INSUNITS");
    dw.dxfInt(70, d.insunits);
    dw.dxfString(9, "$MEASUREMENT");
    dw.dxfInt(70, 1);
    dw.sectionEnd();
    dw.sectionTables();
    dxf.writeVPort(dw);
    dw.tableLinetypes(3);
    dxf.writeLinetype(dw, DL_LinetypeData("BYBLOCK", "BYBLOCK", 0, 0, 0.0));
    dxf.writeLinetype(dw, DL_LinetypeData("BYLAYER", "BYLAYER", 0, 0, 0.0));
    dxf.writeLinetype(dw, DL_LinetypeData("CONTINUOUS", "Continuous", 0, 0, 0.0));
    dw.tableEnd();
    std::vector<DxfLayer> layers = d.layers;
    if (!d.layer("0")) layers.insert(layers.begin(), DxfLayer{"0", 7, 25, false});
    dw.tableLayers(static_cast<int>(layers.size()));
    for (const auto& l : layers)
      dxf.writeLayer(dw, DL_LayerData(l.name, 0, l.off), DL_Attributes("", l.color, l.lineweight, "CONTINUOUS", 1.0));
    dw.tableEnd();
    dw.tableStyle(1);
    dxf.writeStyle(dw, DL_StyleData("standard", 0, 0.0, 1.0, 0.0, 0, 2.5, "txt", ""));
    dw.tableEnd();
    dxf.writeView(dw);
    dxf.writeUcs(dw);
    dw.tableAppid(1);
    dxf.writeAppid(dw, "ACAD");
    dw.tableEnd();
    dxf.writeDimStyle(dw, 2.5, 1.25, 0.625, 0.625, 2.5);
    dxf.writeBlockRecord(dw);
    dw.tableEnd();
    dw.sectionEnd();
    dw.sectionBlocks();
    dxf.writeBlock(dw, DL_BlockData("*Model_Space", 0, 0.0, 0.0, 0.0));
    dxf.writeEndBlock(dw, "*Model_Space");
    dxf.writeBlock(dw, DL_BlockData("*Paper_Space", 0, 0.0, 0.0, 0.0));
    dxf.writeEndBlock(dw, "*Paper_Space");
    dxf.writeBlock(dw, DL_BlockData("*Paper_Space0", 0, 0.0, 0.0, 0.0));
    dxf.writeEndBlock(dw, "*Paper_Space0");
    dw.sectionEnd();
    dw.sectionEntities();
    for (const auto& p : d.polylines) {
      if (p.points.size() < 2) continue;
      dxf.writePolyline(dw, DL_PolylineData(static_cast<int>(p.points.size()), 0, 0, p.closed ? 1 : 0), attributes(p.layer));
      for (const Vec2& q : p.points) dxf.writeVertex(dw, DL_VertexData(q.x(), q.y(), 0.0, 0.0));
      dxf.writePolylineEnd(dw);
    }
    for (const auto& t : d.texts)
      dxf.writeText(dw, DL_TextData(t.at.x(), t.at.y(), 0.0, t.at.x(), t.at.y(), 0.0, t.height_mm, 1.0, 0, 0, 0, t.text,
                                    "standard", 0.0),
                    attributes(t.layer));
    for (const auto& p : d.points) dxf.writePoint(dw, DL_PointData(p.at.x(), p.at.y(), 0.0), attributes(p.layer));
    dw.sectionEnd();
    dxf.writeObjects(dw);
    dxf.writeObjectsEnd(dw);
    dw.dxfEOF();
    dw.close();
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error(path + ": cannot write the DXF (rename failed)");
  }
}

DxfDrawing readDxf(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw std::runtime_error(path + ": cannot open the DXF");
  Reader r;
  r.drawing.insunits = -1;
  DL_Dxf dxf;
  if (!dxf.in(path, &r)) throw std::runtime_error(path + ": cannot read the DXF");
  return r.drawing;
}

}  // namespace crackscan::measure
