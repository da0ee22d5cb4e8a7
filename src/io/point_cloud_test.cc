#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>

#include "io/detail.h"
#include "io/pcd.h"
#include "io/ply.h"
#include "io/test_util.h"

namespace crackscan::io {
namespace {

using testing::TempDir;

// A cloud with one field of every scalar type, including negative and extreme values.
PointCloud makeTypedCloud(int n) {
  PointCloud c;
  for (int i = 0; i < n; ++i) c.xyz.emplace_back(0.5f * i, -1.25f * i, 3.0f + 1e-3f * i);
  auto col = [&](double (*f)(int)) {
    std::vector<double> v(n);
    for (int i = 0; i < n; ++i) v[i] = f(i);
    return v;
  };
  c.setField("f_int8", col([](int i) { return -128.0 + i; }), ScalarType::kInt8);
  c.setField("f_uint8", col([](int i) { return 255.0 - i; }), ScalarType::kUInt8);
  c.setField("f_int16", col([](int i) { return -32768.0 + 7 * i; }), ScalarType::kInt16);
  c.setField("f_uint16", col([](int i) { return 65535.0 - i; }), ScalarType::kUInt16);
  c.setField("f_int32", col([](int i) { return -2147483648.0 + i; }), ScalarType::kInt32);
  c.setField("f_uint32", col([](int i) { return 4294967295.0 - i; }), ScalarType::kUInt32);
  c.setField("f_float32", col([](int i) { return static_cast<double>(0.1f * i); }), ScalarType::kFloat32);
  c.setField("timestamp", col([](int i) { return 1700000000.123456789 + 1e-6 * i; }), ScalarType::kFloat64);
  return c;
}

void expectSameCloud(const PointCloud& a, const PointCloud& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a.xyz[i], b.xyz[i]) << i;
  ASSERT_EQ(a.fields.size(), b.fields.size());
  for (const auto& [name, v] : a.fields) {
    ASSERT_TRUE(b.has(name)) << name;
    EXPECT_EQ(a.typeOf(name), b.typeOf(name)) << name;
    const auto& w = b.field(name);
    for (std::size_t i = 0; i < v.size(); ++i) EXPECT_EQ(v[i], w[i]) << name << "[" << i << "]";
  }
}

TEST(PointCloud, SetFieldChecksLength) {
  PointCloud c;
  c.xyz.resize(3);
  EXPECT_THROW(c.setField("a", {1, 2}), std::invalid_argument);
  c.setField("a", {1, 2, 3}, ScalarType::kUInt8);
  EXPECT_EQ(c.typeOf("a"), ScalarType::kUInt8);
  EXPECT_THROW(c.field("b"), std::out_of_range);
}

TEST(Pcd, BinaryRoundTripAllTypes) {
  TempDir d;
  const PointCloud c = makeTypedCloud(50);
  writePcd(d / "a.pcd", c, PcdFormat::kBinary);
  expectSameCloud(c, readPcd(d / "a.pcd"));
}

TEST(Pcd, ChunkedWriteIsTheSameFileAsAWholeWrite) {
  TempDir d;
  const PointCloud c = makeTypedCloud(50);
  writePcd(d / "whole.pcd", c, PcdFormat::kBinary);
  PointCloud layout;
  for (const auto& [name, v] : c.fields) layout.setField(name, {}, c.typeOf(name));
  std::size_t calls = 0;
  writePcdChunked(
      d / "chunked.pcd", layout, c.size(),
      [&](std::size_t first, std::size_t n, PointCloud& chunk) {
        ++calls;
        chunk.xyz.assign(c.xyz.begin() + first, c.xyz.begin() + first + n);
        for (const auto& [name, v] : c.fields)
          chunk.setField(name, std::vector<double>(v.begin() + first, v.begin() + first + n), c.typeOf(name));
      },
      7);
  EXPECT_EQ(calls, 8u);  // 7 x 7 + 1
  auto slurp = [](const std::string& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  EXPECT_EQ(slurp(d / "whole.pcd"), slurp(d / "chunked.pcd"));
  // A chunk of the wrong length is a bug of the caller, and leaves no file.
  EXPECT_THROW(writePcdChunked(d / "bad.pcd", layout, 10, [](std::size_t, std::size_t, PointCloud&) {}),
               std::logic_error);
  EXPECT_FALSE(std::filesystem::exists(d / "bad.pcd"));
}

TEST(Pcd, AsciiRoundTripAllTypes) {
  TempDir d;
  const PointCloud c = makeTypedCloud(50);
  writePcd(d / "a.pcd", c, PcdFormat::kAscii);
  expectSameCloud(c, readPcd(d / "a.pcd"));
}

TEST(Pcd, HeaderIsStandard) {
  TempDir d;
  PointCloud c;
  c.xyz = {Eigen::Vector3f(1, 2, 3)};
  c.setField("intensity", {7});
  c.setField("ring", {3}, ScalarType::kUInt16);
  writePcd(d / "a.pcd", c, PcdFormat::kAscii);
  const std::string text = detail::readFile(d / "a.pcd");
  EXPECT_NE(text.find("VERSION 0.7\nFIELDS x y z intensity ring\nSIZE 4 4 4 4 2\nTYPE F F F F U\n"
                      "COUNT 1 1 1 1 1\nWIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA ascii\n"
                      "1 2 3 7 3\n"),
            std::string::npos)
      << text;
}

TEST(Pcd, PackedRgbRoundTrip) {
  TempDir d;
  PointCloud c;
  c.xyz = {Eigen::Vector3f(1, 2, 3), Eigen::Vector3f(4, 5, 6)};
  c.setField("red", {255, 0}, ScalarType::kUInt8);
  c.setField("green", {10, 128}, ScalarType::kUInt8);
  c.setField("blue", {0, 255}, ScalarType::kUInt8);
  for (auto fmt : {PcdFormat::kAscii, PcdFormat::kBinary}) {
    writePcd(d / "c.pcd", c, fmt);
    EXPECT_NE(detail::readFile(d / "c.pcd").find("FIELDS x y z rgb\n"), std::string::npos);
    expectSameCloud(c, readPcd(d / "c.pcd"));
  }
}

TEST(Pcd, ReadsPclStyleFile) {
  // PCL's own ascii output: float rgb, a padding field and a COUNT 3 field.
  TempDir d;
  std::ofstream(d / "p.pcd") << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
                                "FIELDS x y z _ normal rgb\nSIZE 4 4 4 1 4 4\nTYPE F F F U F F\n"
                                "COUNT 1 1 1 4 3 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
                                "POINTS 2\nDATA ascii\n1 2 3 0 0 0 0 0 0 1 1.6718135e-39\n"
                                "nan nan nan 0 0 0 0 1 0 0 0\n";
  const PointCloud c = readPcd(d / "p.pcd");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.xyz[0], Eigen::Vector3f(1, 2, 3));
  EXPECT_TRUE(std::isnan(c.xyz[1].x()));
  EXPECT_EQ(c.field("normal_2")[0], 1.0);
  EXPECT_EQ(c.field("normal_0")[1], 1.0);
  EXPECT_FALSE(c.has("_"));
  // 1.6718135e-39 is the float with bits 0x00123456 (PCL's packed rgb).
  EXPECT_EQ(c.field("red")[0], 0x12);
  EXPECT_EQ(c.field("green")[0], 0x34);
  EXPECT_EQ(c.field("blue")[0], 0x56);
}

// binary_compressed as PCL writes it: two size words, then LZF over field-major bytes.
std::string compressedPcd(const std::string& lzf, std::uint32_t raw_size) {
  const std::uint32_t words[2] = {static_cast<std::uint32_t>(lzf.size()), raw_size};
  return "VERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 1\nTYPE F F F U\nCOUNT 1 1 1 1\n"
         "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA binary_compressed\n" +
         std::string(reinterpret_cast<const char*>(words), 8) + lzf;
}

TEST(Pcd, ReadsBinaryCompressed) {
  // Points (1.5, -2, 4, 7) and (1.5, 0.25, 8, 200): x of point 1 repeats x of point 0, which the
  // stream encodes as a back-reference (length 4, distance 4).
  auto bytes = [](float v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  const std::string rest = bytes(-2.0f) + bytes(0.25f) + bytes(4.0f) + bytes(8.0f) + "\x07\xc8";
  const std::string lzf = std::string(1, '\x03') + bytes(1.5f) + std::string("\x40\x03", 2) +
                          std::string(1, static_cast<char>(rest.size() - 1)) + rest;
  TempDir d;
  std::ofstream(d / "c.pcd", std::ios::binary) << compressedPcd(lzf, 26);
  const PointCloud c = readPcd(d / "c.pcd");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.xyz[0], Eigen::Vector3f(1.5f, -2.0f, 4.0f));
  EXPECT_EQ(c.xyz[1], Eigen::Vector3f(1.5f, 0.25f, 8.0f));
  EXPECT_EQ(c.field("intensity"), (std::vector<double>{7, 200}));
  EXPECT_EQ(c.typeOf("intensity"), ScalarType::kUInt8);
}

TEST(Pcd, CorruptBinaryCompressedNamesTheFile) {
  TempDir d;
  // A back-reference before any output byte.
  std::ofstream(d / "c.pcd", std::ios::binary) << compressedPcd(std::string("\x40\x03", 2), 26);
  try {
    readPcd(d / "c.pcd");
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("c.pcd: PCD binary_compressed data is corrupt"), std::string::npos) << e.what();
  }
  std::ofstream(d / "s.pcd", std::ios::binary) << compressedPcd(std::string(1, '\x00') + "A", 25);
  try {
    readPcd(d / "s.pcd");
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("s.pcd: PCD binary_compressed holds 25 bytes, 26 expected"), std::string::npos)
        << e.what();
  }
}

TEST(Pcd, BadInputErrorsNameTheFile) {
  TempDir d;
  writePcd(d / "t.pcd", makeTypedCloud(100), PcdFormat::kBinary);
  std::filesystem::resize_file(d / "t.pcd", std::filesystem::file_size(d / "t.pcd") - 10);
  EXPECT_THROW(
      {
        try {
          readPcd(d / "t.pcd");
        } catch (const std::runtime_error& e) {
          EXPECT_NE(std::string(e.what()).find("t.pcd: PCD binary data truncated"), std::string::npos) << e.what();
          throw;
        }
      },
      std::runtime_error);
  std::ofstream(d / "noz.pcd") << "VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\n"
                                  "WIDTH 0\nHEIGHT 1\nPOINTS 0\nDATA ascii\n";
  EXPECT_THROW(readPcd(d / "noz.pcd"), std::runtime_error);
  std::ofstream(d / "bad.pcd") << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                                  "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 abc\n";
  EXPECT_THROW(readPcd(d / "bad.pcd"), std::runtime_error);
  EXPECT_THROW(readPcd(d / "missing.pcd"), std::runtime_error);
}

TEST(Pcd, EmptyCloud) {
  TempDir d;
  PointCloud c;
  writePcd(d / "e.pcd", c);
  EXPECT_EQ(readPcd(d / "e.pcd").size(), 0u);
}

TEST(Ply, BinaryRoundTripAllTypes) {
  TempDir d;
  const PointCloud c = makeTypedCloud(50);
  writePly(d / "a.ply", c, PlyFormat::kBinaryLittleEndian);
  expectSameCloud(c, readPly(d / "a.ply"));
}

TEST(Ply, AsciiRoundTripAllTypes) {
  TempDir d;
  const PointCloud c = makeTypedCloud(50);
  writePly(d / "a.ply", c, PlyFormat::kAscii);
  expectSameCloud(c, readPly(d / "a.ply"));
  EXPECT_NE(detail::readFile(d / "a.ply").find("property uchar f_uint8\n"), std::string::npos);
}

// Header comments carry the frame statement of cloud.ply; readers skip them.
TEST(Ply, HeaderCommentsAreWrittenAndSkipped) {
  TempDir d;
  const PointCloud c = makeTypedCloud(20);
  writePly(d / "a.ply", c, PlyFormat::kBinaryLittleEndian, {"frame {\"name\":\"world\",\"units\":\"m\"}"});
  EXPECT_NE(detail::readFile(d / "a.ply").find("\ncomment frame {\"name\":\"world\",\"units\":\"m\"}\n"),
            std::string::npos);
  expectSameCloud(c, readPly(d / "a.ply"));
  EXPECT_THROW(writePly(d / "b.ply", c, PlyFormat::kAscii, {"two\nlines"}), std::invalid_argument);
}

TEST(Ply, ReadsMeshAndBigEndian) {
  TempDir d;
  std::ofstream(d / "m.ply") << "ply\nformat ascii 1.0\ncomment mesh\nelement vertex 3\n"
                                "property double x\nproperty double y\nproperty double z\n"
                                "property uchar red\nelement face 1\nproperty list uchar int vertex_indices\n"
                                "end_header\n0 0 0 10\n1 0 0 20\n0 1 0 30\n3 0 1 2\n";
  const PointCloud m = readPly(d / "m.ply");
  ASSERT_EQ(m.size(), 3u);
  EXPECT_EQ(m.xyz[1], Eigen::Vector3f(1, 0, 0));
  EXPECT_EQ(m.field("red")[2], 30);
  EXPECT_EQ(m.typeOf("red"), ScalarType::kUInt8);

  std::string be = "ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\n"
                   "property float y\nproperty float z\nproperty ushort ring\nend_header\n";
  const unsigned char bytes[] = {0x3f, 0x80, 0, 0, 0x40, 0, 0, 0, 0xc0, 0x40, 0, 0, 0x01, 0x02};
  be.append(reinterpret_cast<const char*>(bytes), sizeof(bytes));
  std::ofstream(d / "be.ply", std::ios::binary) << be;
  const PointCloud b = readPly(d / "be.ply");
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b.xyz[0], Eigen::Vector3f(1, 2, -3));
  EXPECT_EQ(b.field("ring")[0], 0x0102);
}

TEST(Ply, BadInput) {
  TempDir d;
  std::ofstream(d / "n.ply") << "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n";
  EXPECT_THROW(readPly(d / "n.ply"), std::runtime_error);
  std::ofstream(d / "t.ply") << "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\n"
                                "property float y\nproperty float z\nend_header\n1 2 3\n";
  EXPECT_THROW(readPly(d / "t.ply"), std::runtime_error);
  std::ofstream(d / "x.ply") << "not a ply\n";
  EXPECT_THROW(readPly(d / "x.ply"), std::runtime_error);
}

TEST(Cloud, ByExtension) {
  TempDir d;
  const PointCloud c = makeTypedCloud(10);
  writeCloud(d / "a.PLY", c);
  writeCloud(d / "a.pcd", c);
  expectSameCloud(c, readCloud(d / "a.PLY"));
  expectSameCloud(c, readCloud(d / "a.pcd"));
  EXPECT_THROW(writeCloud(d / "a.xyz", c), std::runtime_error);
  EXPECT_THROW(readCloud(d / "a.las"), std::runtime_error);
}

TEST(Detail, StampText) {
  TimeNs t = 0;
  EXPECT_TRUE(detail::parseStampSeconds("1700000000.123456789", &t));
  EXPECT_EQ(t, 1700000000123456789LL);
  EXPECT_EQ(detail::formatStampSeconds9(t), "1700000000.123456789");
  EXPECT_TRUE(detail::parseStampSeconds("-0.5", &t));
  EXPECT_EQ(t, -500000000);
  EXPECT_EQ(detail::formatStampSeconds9(-500000000), "-0.500000000");
  EXPECT_TRUE(detail::parseStampSeconds("12", &t));
  EXPECT_EQ(t, 12 * kNsPerSecond);
  EXPECT_TRUE(detail::parseStampSeconds("1.5e3", &t));
  EXPECT_EQ(t, 1500 * kNsPerSecond);
  EXPECT_FALSE(detail::parseStampSeconds("abc", &t));
  EXPECT_FALSE(detail::parseStampSeconds("", &t));
  EXPECT_FALSE(detail::parseStampSeconds("1700000000000000000", &t));  // ns, not seconds: out of range
  EXPECT_FALSE(detail::parseStampSeconds("1e300", &t));
}

TEST(PointCloud, Summary) {
  PointCloud c;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  c.xyz = {{1, 2, 3}, {-1, 5, 0}, {nan, 0, 0}};
  c.setField("intensity", {3.0, std::nan(""), -2.0}, ScalarType::kUInt16);
  c.setField("empty", {std::nan(""), std::nan(""), std::nan("")});
  const CloudSummary s = summarizeCloud(c);
  EXPECT_EQ(s.points, 3u);
  EXPECT_EQ(s.non_finite_points, 1u);
  ASSERT_TRUE(s.has_bounds);
  EXPECT_EQ(s.min, Eigen::Vector3f(-1, 2, 0));
  EXPECT_EQ(s.max, Eigen::Vector3f(1, 5, 3));
  ASSERT_EQ(s.fields.size(), 2u);  // name order
  EXPECT_EQ(s.fields[0].name, "empty");
  EXPECT_FALSE(s.fields[0].has_range);
  EXPECT_EQ(s.fields[1].name, "intensity");
  EXPECT_EQ(s.fields[1].type, ScalarType::kUInt16);
  EXPECT_TRUE(s.fields[1].has_range);
  EXPECT_EQ(s.fields[1].min, -2.0);
  EXPECT_EQ(s.fields[1].max, 3.0);
  PointCloud only_nan;
  only_nan.xyz = {{nan, nan, nan}};
  EXPECT_FALSE(summarizeCloud(only_nan).has_bounds);
}

// Regression inputs found by fuzz/pcd_fuzz and fuzz/ply_fuzz (docs/fuzzing.md): each must be a
// std::runtime_error naming the file and the problem, never UB, a huge allocation or a hang.
void expectReadError(PointCloud (*read)(const std::string&), const std::string& path, const std::string& what) {
  try {
    read(path);
    ADD_FAILURE() << path << ": no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

TEST(Pcd, AsciiPackedColourInIntegerColumn) {
  // "-1" in a signed rgb column was cast to uint32 (UB); it is the bit pattern 0xffffffff.
  TempDir d;
  std::ofstream(d / "rgb.pcd") << "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F I\nWIDTH 2\nHEIGHT 1\n"
                                  "DATA ascii\n0 0 0 -1\n1 1 1 65794\n";  // 0xffffffff, 0x00010102
  const PointCloud c = readPcd(d / "rgb.pcd");
  EXPECT_EQ(c.field("red"), (std::vector<double>{255, 1}));
  EXPECT_EQ(c.field("green"), (std::vector<double>{255, 1}));
  EXPECT_EQ(c.field("blue"), (std::vector<double>{255, 2}));
}

TEST(Pcd, HeaderSizesBeyondTheFileAreRefusedBeforeAllocating) {
  TempDir d;
  const std::string head = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n";
  std::ofstream(d / "bin.pcd") << head << "WIDTH 1099511627776\nHEIGHT 1\nDATA binary\n0123";
  expectReadError(readPcd, d / "bin.pcd", "WIDTH must be in [0, 2^32)");
  std::ofstream(d / "bin2.pcd") << head << "WIDTH 4294967295\nHEIGHT 2\nDATA binary\n0123";
  expectReadError(readPcd, d / "bin2.pcd", "PCD binary data truncated");
  std::ofstream(d / "bin3.pcd") << head << "WIDTH 4294967295\nHEIGHT 4294967295\nDATA binary\n0123";
  expectReadError(readPcd, d / "bin3.pcd", "WIDTH * HEIGHT (4294967295 * 4294967295) is too large");
  std::ofstream(d / "asc.pcd") << head << "WIDTH 100000000\nHEIGHT 1\nDATA ascii\n1 2 3\n";
  expectReadError(readPcd, d / "asc.pcd", "PCD ascii data too short: 100000000 points");
  std::ofstream(d / "count.pcd") << "VERSION 0.7\nFIELDS x y z h\nSIZE 4 4 4 4\nTYPE F F F F\n"
                                    "COUNT 1 1 1 2147483647\nWIDTH 0\nHEIGHT 1\nDATA ascii\n";
  expectReadError(readPcd, d / "count.pcd", "COUNT must be in [1, 65536]");
  std::ofstream(d / "size.pcd") << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 -4\nTYPE F F F\nWIDTH 0\nDATA ascii\n";
  expectReadError(readPcd, d / "size.pcd", "SIZE must be 1, 2, 4 or 8");
  std::ofstream(d / "points.pcd") << head << "WIDTH 2\nHEIGHT 3\nPOINTS 7\nDATA ascii\n";
  expectReadError(readPcd, d / "points.pcd", "POINTS (7) != WIDTH * HEIGHT (2 * 3)");
  // 8 compressed bytes cannot expand to 4 GB: refused before the output buffer is allocated.
  const std::uint32_t words[2] = {8, 4294967292u};
  std::ofstream(d / "lzf.pcd", std::ios::binary)
      << head << "WIDTH 357913941\nHEIGHT 1\nDATA binary_compressed\n"
      << std::string(reinterpret_cast<const char*>(words), 8) << std::string(8, '\x1f');
  expectReadError(readPcd, d / "lzf.pcd", "PCD binary_compressed data is corrupt");
}

TEST(Ply, HeaderSizesBeyondTheFileAreRefusedBeforeAllocating) {
  TempDir d;
  const std::string props = "property float x\nproperty float y\nproperty float z\n";
  std::ofstream(d / "bin.ply") << "ply\nformat binary_little_endian 1.0\nelement vertex 9000000000000000000\n"
                               << props << "end_header\n0123";
  expectReadError(readPly, d / "bin.ply", "PLY binary data truncated");
  std::ofstream(d / "pre.ply") << "ply\nformat binary_little_endian 1.0\nelement junk 9000000000000000000\n"
                                  "property double a\nelement vertex 0\n"
                               << props << "end_header\n";
  expectReadError(readPly, d / "pre.ply", "element 'junk'");
  std::ofstream(d / "asc.ply") << "ply\nformat ascii 1.0\nelement vertex 100000000\n" << props << "end_header\n1 2 3\n";
  expectReadError(readPly, d / "asc.ply", "PLY ascii data too short: 100000000 vertices");
  // 2^62 lines to skip before the vertices: stops at the end of the data instead of looping.
  std::ofstream(d / "skip.ply") << "ply\nformat ascii 1.0\nelement face 4611686018427387904\n"
                                   "property list uchar int vertex_indices\nelement vertex 1\n"
                                << props << "end_header\n3 0 1 2\n";
  expectReadError(readPly, d / "skip.ply", "PLY ascii data ends at vertex 0 of 1");
  std::ofstream(d / "dup.ply") << "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n" << props
                               << "end_header\n1 2 3 4\n";
  expectReadError(readPly, d / "dup.ply", "PLY vertex property 'x' appears twice");
}

}  // namespace
}  // namespace crackscan::io
