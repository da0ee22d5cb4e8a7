#pragma once
// A 2D drawing in millimetres and its DXF file (AutoCAD 2000 / AC1015, written and read with
// dxflib): layers with colour, line weight and on/off, polylines, single-line texts and points.
#include <string>
#include <vector>

#include "core/pose.h"

namespace crackscan::measure {

struct DxfLayer {
  std::string name;
  int color = 7;          ///< AutoCAD colour index (1 red ... 7 white/black, 8 grey)
  int lineweight = 25;    ///< [1/100 mm] (13, 18, 25, 35, 50, 70 ...)
  bool off = false;       ///< hidden when the drawing opens
};

struct DxfPolyline {
  std::string layer;
  std::vector<Vec2> points;  ///< [mm]
  bool closed = false;
};

struct DxfText {
  std::string layer;
  Vec2 at = Vec2::Zero();    ///< [mm] left end of the baseline
  double height_mm = 2.5;    ///< [mm]
  std::string text;
};

struct DxfPoint {
  std::string layer;
  Vec2 at = Vec2::Zero();    ///< [mm]
};

struct DxfDrawing {
  std::vector<DxfLayer> layers;  ///< layer "0" is added on write when absent
  std::vector<DxfPolyline> polylines;
  std::vector<DxfText> texts;
  std::vector<DxfPoint> points;
  int insunits = 4;              ///< header $INSUNITS: 4 = millimetres (-1 when a file has none)
  const DxfLayer* layer(const std::string& name) const;  ///< nullptr when absent
};

/// Writes the drawing (header $INSUNITS and $MEASUREMENT metric) atomically. Throws std::invalid_argument for an
/// entity on an undeclared layer, std::runtime_error naming the file when it cannot be written.
void writeDxf(const DxfDrawing& drawing, const std::string& path);
/// Reads layers, (LW)POLYLINEs, TEXTs and POINTs back with dxflib's reader (other entities are
/// ignored) and $INSUNITS; throws std::runtime_error naming the file when it cannot be opened or
/// parsed.
DxfDrawing readDxf(const std::string& path);

}  // namespace crackscan::measure
