// DXF drawings written with dxflib and read back with dxflib's reader (and with ezdxf when the
// python3-ezdxf package is installed).
#include "measure/dxf.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace crackscan::measure {
namespace {

namespace fs = std::filesystem;

DxfDrawing sample() {
  DxfDrawing d;
  d.layers = {{"OUTLINE", 7, 35, false}, {"CRACK_0.2-0.3", 3, 25, false}, {"LOOKALIKE", 33, 13, true}};
  d.polylines.push_back({"OUTLINE", {{0, 0}, {1580, 0}, {1580, 300}, {0, 300}}, true});
  d.polylines.push_back({"CRACK_0.2-0.3", {{100.125, 20.5}, {101.0625, 40.25}, {99.875, 60.0078125}}, false});
  d.texts.push_back({"OUTLINE", {10.5, -30.25}, 25.0, "C3 0.42 mm"});
  d.points.push_back({"LOOKALIKE", {512.3456789, 123.987654321}});
  d.points.push_back({"LOOKALIKE", {-0.001, 1e5}});
  return d;
}

fs::path tempFile(const std::string& name) {
  return fs::temp_directory_path() / (name + "_" + std::to_string(::getpid()) + ".dxf");
}

TEST(Dxf, RoundTripKeepsLayersEntitiesAndCoordinates) {
  const DxfDrawing d = sample();
  const fs::path f = tempFile("dxf_roundtrip");
  writeDxf(d, f.string());
  const DxfDrawing r = readDxf(f.string());
  EXPECT_EQ(r.insunits, 4);
  for (const auto& l : d.layers) {
    const DxfLayer* g = r.layer(l.name);
    ASSERT_NE(g, nullptr) << l.name;
    EXPECT_EQ(g->color, l.color) << l.name;
    EXPECT_EQ(g->lineweight, l.lineweight) << l.name;
    EXPECT_EQ(g->off, l.off) << l.name;
  }
  EXPECT_NE(r.layer("0"), nullptr);
  ASSERT_EQ(r.polylines.size(), 2u);
  EXPECT_TRUE(r.polylines[0].closed);
  EXPECT_FALSE(r.polylines[1].closed);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(r.polylines[i].layer, d.polylines[i].layer);
    ASSERT_EQ(r.polylines[i].points.size(), d.polylines[i].points.size());
    for (std::size_t k = 0; k < d.polylines[i].points.size(); ++k)
      EXPECT_LT((r.polylines[i].points[k] - d.polylines[i].points[k]).norm(), 1e-6);
  }
  ASSERT_EQ(r.texts.size(), 1u);
  EXPECT_EQ(r.texts[0].text, "C3 0.42 mm");
  EXPECT_EQ(r.texts[0].layer, "OUTLINE");
  EXPECT_NEAR(r.texts[0].height_mm, 25.0, 1e-9);
  EXPECT_LT((r.texts[0].at - d.texts[0].at).norm(), 1e-6);
  ASSERT_EQ(r.points.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) EXPECT_LT((r.points[i].at - d.points[i].at).norm(), 1e-6);
  fs::remove(f);
}

TEST(Dxf, EntitiesOnUndeclaredLayersAndMissingFilesAreErrors) {
  DxfDrawing d = sample();
  d.polylines.push_back({"NOPE", {{0, 0}, {1, 1}}, false});
  EXPECT_THROW(writeDxf(d, tempFile("dxf_bad").string()), std::invalid_argument);
  EXPECT_THROW(readDxf("/nonexistent/x.dxf"), std::runtime_error);
  EXPECT_THROW(writeDxf(sample(), "/nonexistent-dir/x.dxf"), std::runtime_error);
}

// An independent reader: ezdxf counts the same entities per layer and sees the same vertices.
TEST(Dxf, EzdxfReadsTheSameDrawing) {
  // Debian's interpreter, where python3-ezdxf is installed (a python3 earlier on PATH may lack it).
  if (std::system("/usr/bin/python3 -c 'import ezdxf' > /dev/null 2>&1") != 0) GTEST_SKIP() << "python3-ezdxf not installed";
  const fs::path f = tempFile("dxf_ezdxf"), out = tempFile("dxf_ezdxf_out");
  writeDxf(sample(), f.string());
  const std::string script =
      "import ezdxf,sys\n"
      "doc=ezdxf.readfile(sys.argv[1]); msp=doc.modelspace()\n"
      "print(doc.header.get('$INSUNITS'))\n"
      "for e in msp:\n"
      "  t=e.dxftype()\n"
      "  if t=='LWPOLYLINE': print(t, e.dxf.layer, int(e.closed), ' '.join('%.6f,%.6f'%(p[0],p[1]) for p in e.get_points('xy')))\n"
      "  elif t=='TEXT': print(t, e.dxf.layer, e.dxf.text)\n"
      "  elif t=='POINT': print(t, e.dxf.layer, '%.6f,%.6f'%(e.dxf.location[0], e.dxf.location[1]))\n"
      "for l in doc.layers: print('LAYER', l.dxf.name, int(l.is_off()))\n";
  const fs::path py = tempFile("dxf_ezdxf_script");
  std::ofstream(py) << script;
  const std::string cmd = "/usr/bin/python3 " + py.string() + " " + f.string() + " > " + out.string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream in(out);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  EXPECT_EQ(text.substr(0, 2), "4\n") << text;
  EXPECT_NE(text.find("LWPOLYLINE OUTLINE 1 0.000000,0.000000 1580.000000,0.000000 1580.000000,300.000000 0.000000,300.000000"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("LWPOLYLINE CRACK_0.2-0.3 0 100.125000,20.500000 101.062500,40.250000 99.875000,60.007812"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("TEXT OUTLINE C3 0.42 mm"), std::string::npos) << text;
  EXPECT_NE(text.find("POINT LOOKALIKE 512.345679,123.987654"), std::string::npos) << text;
  EXPECT_NE(text.find("LAYER LOOKALIKE 1"), std::string::npos) << text;
  EXPECT_NE(text.find("LAYER OUTLINE 0"), std::string::npos) << text;
  fs::remove(f);
  fs::remove(out);
  fs::remove(py);
}

}  // namespace
}  // namespace crackscan::measure
