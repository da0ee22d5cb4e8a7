#include "io/las.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <functional>
#include <random>

#include "io/detail.h"
#include "io/inspect.h"
#include "io/test_util.h"

namespace crackscan::io {
namespace {

using testing::TempDir;

// A fused-like cloud: positions in a 2 m box away from the origin, 8-bit colours, labels, views.
PointCloud fusedCloud(int n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 2.f);
  std::uniform_int_distribution<int> byte(0, 255), views(0, 3);
  PointCloud c;
  std::vector<double> r(n), g(n), b(n), prob(n), label(n), count(n), nx(n), ny(n), nz(n);
  for (int i = 0; i < n; ++i) {
    c.xyz.emplace_back(12.3f + u(rng), -4.5f + u(rng), 1.2f + u(rng));
    r[i] = byte(rng), g[i] = byte(rng), b[i] = byte(rng);
    count[i] = views(rng);
    label[i] = count[i] > 0 && i % 7 == 0;
    prob[i] = static_cast<float>(count[i] > 0 ? (i % 100) / 99.0 : 0.0);
    const Eigen::Vector3d nn = Eigen::Vector3d(u(rng) - 1, u(rng) - 1, 1).normalized();
    nx[i] = static_cast<float>(nn.x()), ny[i] = static_cast<float>(nn.y()), nz[i] = static_cast<float>(nn.z());
  }
  c.setField("red", r, ScalarType::kUInt8);
  c.setField("green", g, ScalarType::kUInt8);
  c.setField("blue", b, ScalarType::kUInt8);
  c.setField("crack_prob", prob, ScalarType::kFloat32);
  c.setField("crack_label", label, ScalarType::kUInt8);
  c.setField("view_count", count, ScalarType::kUInt16);
  c.setField("nx", nx);
  c.setField("ny", ny);
  c.setField("nz", nz);
  return c;
}

template <class T>
T at(const std::string& b, std::size_t off) {
  T v;
  std::memcpy(&v, b.data() + off, sizeof(T));
  return v;
}

void writeBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

::testing::AssertionResult contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << text << "' lacks '" << part << "'";
}

std::string errorOf(const std::string& path) {
  try {
    readLas(path);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "no throw";
}

TEST(Las, FusedCloudRoundTrip) {
  TempDir dir;
  const PointCloud in = fusedCloud(5000, 1);
  const LasExport e = lasExport(in, RunFrames{});
  const LasWriteResult w = writeLas(dir / "c.las", e.cloud, e.options);
  EXPECT_EQ(w.points, 5000u);
  EXPECT_EQ(w.skipped_non_finite, 0u);
  const LasCloud back = readLas(dir / "c.las");
  ASSERT_EQ(back.xyz.size(), 5000u);
  EXPECT_EQ(back.header.version_minor, 4);
  EXPECT_EQ(back.header.point_format, 7);
  EXPECT_EQ(back.header.scale, Eigen::Vector3d::Constant(1e-4));
  EXPECT_EQ(back.header.offset, Eigen::Vector3d(12, -5, 1));  // the box minimum, floored to 1 m
  std::size_t crack = 0, concrete = 0, other = 0;
  double max_err = 0;
  for (std::size_t i = 0; i < 5000; ++i) {
    max_err = std::max(max_err, (back.xyz[i] - in.xyz[i].cast<double>()).cwiseAbs().maxCoeff());
    for (const char* ch : {"red", "green", "blue"}) ASSERT_EQ(back.cloud.field(ch)[i], in.field(ch)[i]) << ch << i;
    ASSERT_EQ(back.cloud.field("crack_prob")[i], in.field("crack_prob")[i]) << i;
    ASSERT_EQ(back.cloud.field("view_count")[i], in.field("view_count")[i]) << i;
    ASSERT_EQ(back.cloud.field("crack_label")[i], in.field("crack_label")[i]) << i;
    ASSERT_EQ(back.cloud.field("nx")[i], in.field("nx")[i]) << i;
    const double expected = in.field("crack_label")[i] == 1 ? kLasClassCrack
                            : in.field("view_count")[i] > 0 ? kLasClassConcrete
                                                            : kLasClassOther;
    const double cls = back.cloud.field("classification")[i];
    ASSERT_EQ(cls, expected) << i;
    crack += cls == kLasClassCrack, concrete += cls == kLasClassConcrete, other += cls == kLasClassOther;
  }
  EXPECT_LE(max_err, 0.5e-4 + 1e-9);  // half the 0.1 mm scale
  EXPECT_GT(max_err, 1e-5);           // really quantised
  EXPECT_GT(crack, 400u);
  EXPECT_GT(concrete, 3000u);
  EXPECT_GT(other, 1000u);
  EXPECT_EQ(back.cloud.typeOf("crack_prob"), ScalarType::kFloat32);
  EXPECT_EQ(back.cloud.typeOf("view_count"), ScalarType::kUInt16);
  EXPECT_FALSE(back.cloud.has("intensity"));  // all zero: left out
  // Header bounds are those of the stored points.
  Eigen::Vector3d lo = back.xyz[0], hi = back.xyz[0];
  for (const auto& p : back.xyz) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  EXPECT_LT((back.header.min - lo).norm(), 1e-12);
  EXPECT_LT((back.header.max - hi).norm(), 1e-12);
  // The frame statement travels in the crackscan VLR.
  EXPECT_EQ(back.wkt.rfind("LOCAL_CS[\"crackscan world\"", 0), 0u);
  bool statement = false;
  for (const auto& v : back.vlrs)
    if (v.user_id == "crackscan" && v.record_id == 1) {
      const auto j = nlohmann::json::parse(v.data);
      EXPECT_EQ(j["name"], "world");
      EXPECT_EQ(j["units"], "m");
      statement = true;
    }
  EXPECT_TRUE(statement);
}

// The bytes at the offsets of the LAS 1.4 R15 tables, read without readLas.
TEST(Las, HeaderBytesFollowTheSpecification) {
  TempDir dir;
  const LasExport e = lasExport(fusedCloud(100, 2), RunFrames{});
  writeLas(dir / "c.las", e.cloud, e.options);
  const std::string b = detail::readFile(dir / "c.las");
  // Extra bytes: crack_label u8, crack_prob f32, nx ny nz f32, view_count u16 (name order).
  const std::size_t record = 36 + 1 + 4 + 12 + 2;
  EXPECT_EQ(b.substr(0, 4), "LASF");
  EXPECT_EQ(at<std::uint16_t>(b, 6), 16u);  // global encoding: WKT
  EXPECT_EQ(b[24], 1);
  EXPECT_EQ(b[25], 4);
  EXPECT_EQ(at<std::uint16_t>(b, 94), 375u);
  EXPECT_EQ(b[104], 7);
  EXPECT_EQ(at<std::uint16_t>(b, 105), record);
  EXPECT_EQ(at<std::uint32_t>(b, 107), 0u);  // legacy count: 0 for formats 6-10
  EXPECT_EQ(at<std::uint64_t>(b, 247), 100u);
  EXPECT_EQ(at<std::uint64_t>(b, 255), 100u);  // first returns
  EXPECT_EQ(at<double>(b, 131), 1e-4);
  const std::uint32_t points_at = at<std::uint32_t>(b, 96);
  EXPECT_EQ(b.size(), points_at + 100 * record);
  ASSERT_EQ(at<std::uint32_t>(b, 100), 3u);  // WKT, extra bytes, frame statement
  // First VLR: LASF_Projection 2112.
  EXPECT_EQ(std::string(b.c_str() + 375 + 2), "LASF_Projection");
  EXPECT_EQ(at<std::uint16_t>(b, 375 + 18), 2112u);
  const std::size_t eb = 375 + 54 + at<std::uint16_t>(b, 375 + 20);
  EXPECT_EQ(std::string(b.c_str() + eb + 2), "LASF_Spec");
  EXPECT_EQ(at<std::uint16_t>(b, eb + 18), 4u);
  EXPECT_EQ(at<std::uint16_t>(b, eb + 20), 6u * 192u);
  const std::size_t d1 = eb + 54 + 192;  // second descriptor: crack_prob, float (type 9)
  EXPECT_EQ(b[d1 + 2], 9);
  EXPECT_EQ(std::string(b.c_str() + d1 + 4), "crack_prob");
  // The first point: return 1 of 1, its colour 8-bit x 257.
  const PointCloud& c = e.cloud;
  EXPECT_EQ(static_cast<unsigned char>(b[points_at + 14]), 0x11);
  EXPECT_EQ(at<std::uint16_t>(b, points_at + 30), c.field("red")[0] * 257);
  const std::int32_t X = at<std::int32_t>(b, points_at);
  EXPECT_NEAR(X * 1e-4 + at<double>(b, 155), c.xyz[0].x(), 0.5e-4 + 1e-7);
}

TEST(Las, UserFrameInMillimetresKeepsLargeCoordinates) {
  TempDir dir;
  const PointCloud in = fusedCloud(500, 3);
  RunFrames frames;
  // A survey grid: 30 deg about z, easting/northing-sized translation, millimetres.
  frames.exports = parseOutputFrame("name: grid\nunits: mm\ntranslation: [512345.678, 5401234.5, 312.25]\n"
                                    "quaternion_xyzw: [0, 0, 0.25881904510252074, 0.9659258262890683]\n",
                                    "grid.yaml");
  const LasExport e = lasExport(in, frames);
  writeLas(dir / "g.las", e.cloud, e.options);
  const LasCloud back = readLas(dir / "g.las");
  EXPECT_DOUBLE_EQ(back.header.scale.x(), 0.1);  // 0.1 mm in mm
  EXPECT_TRUE(contains(back.wkt, "UNIT[\"millimetre\",0.001"));
  double max_err = 0, max_normal_err = 0;
  const Mat3 R = frames.exports.T_out_world.linear();
  for (std::size_t i = 0; i < in.size(); ++i) {
    const Vec3 expected = frames.exports.fromWorld(in.xyz[i].cast<double>());
    max_err = std::max(max_err, (back.xyz[i] - expected).cwiseAbs().maxCoeff());
    const Vec3 n = R * Vec3(in.field("nx")[i], in.field("ny")[i], in.field("nz")[i]);
    const Vec3 nb(back.cloud.field("nx")[i], back.cloud.field("ny")[i], back.cloud.field("nz")[i]);
    max_normal_err = std::max(max_normal_err, (n - nb).norm());
  }
  EXPECT_LE(max_err, 0.05 + 1e-6);  // [mm] half the scale, at 5.4e9 mm
  EXPECT_LT(max_normal_err, 1e-6);
  EXPECT_GT(back.header.min.y(), 5.40e9);
}

TEST(Las, EmptyAndNonFiniteClouds) {
  TempDir dir;
  PointCloud empty;
  const LasExport e0 = lasExport(empty, RunFrames{});
  EXPECT_EQ(writeLas(dir / "e.las", e0.cloud, e0.options).points, 0u);
  EXPECT_EQ(readLas(dir / "e.las").xyz.size(), 0u);
  PointCloud c = fusedCloud(10, 4);
  c.xyz[3].x() = std::numeric_limits<float>::quiet_NaN();
  const LasExport e = lasExport(c, RunFrames{});
  const LasWriteResult w = writeLas(dir / "n.las", e.cloud, e.options);
  EXPECT_EQ(w.points, 9u);
  EXPECT_EQ(w.skipped_non_finite, 1u);
  const LasCloud back = readLas(dir / "n.las");
  ASSERT_EQ(back.xyz.size(), 9u);
  EXPECT_EQ(back.cloud.field("red")[3], c.field("red")[4]);  // the points after it moved up
}

TEST(Las, WriterRefusesBadOptions) {
  TempDir dir;
  const PointCloud c = fusedCloud(10, 5);
  LasWriteOptions o;
  EXPECT_THROW(writeLas(dir / "x.las", c, o), std::invalid_argument);  // no WKT
  o.wkt = "LOCAL_CS[\"x\"]";
  o.extra_fields = {"nope"};
  try {
    writeLas(dir / "x.las", c, o);
    FAIL();
  } catch (const std::invalid_argument& ex) {
    EXPECT_TRUE(contains(ex.what(), "extra bytes field 'nope' is not in the cloud"));
  }
  o.extra_fields.clear();
  o.scale = 1e-9;  // 2 m at 1 nm does not fit int32
  EXPECT_THROW(writeLas(dir / "x.las", c, o), std::invalid_argument);
}

TEST(Las, CorruptFilesGiveErrorsNamingFileAndField) {
  TempDir dir;
  const LasExport e = lasExport(fusedCloud(50, 6), RunFrames{});
  writeLas(dir / "ok.las", e.cloud, e.options);
  const std::string good = detail::readFile(dir / "ok.las");
  auto variant = [&](const std::string& name, const std::function<void(std::string&)>& edit) {
    std::string b = good;
    edit(b);
    writeBytes(dir / name, b);
    return errorOf(dir / name);
  };
  const std::string p = dir / "cut.las";
  EXPECT_EQ(variant("cut.las", [](std::string& b) { b.resize(b.size() - 10); }),
            p + ": truncated: the header promises 50 points of 55 bytes from byte " +
                std::to_string(at<std::uint32_t>(good, 96)) + ", but the file has " +
                std::to_string(good.size() - 10) + " bytes");
  EXPECT_EQ(variant("sig.las", [](std::string& b) { b[0] = 'X'; }),
            dir / "sig.las" + ": not a LAS file (no 'LASF' file signature)");
  EXPECT_EQ(variant("ver.las", [](std::string& b) { b[24] = 2; }),
            dir / "ver.las" + ": unsupported LAS version 2.4 (1.0-1.4)");
  EXPECT_EQ(variant("fmt.las", [](std::string& b) { b[104] = 9; }),
            dir / "fmt.las" + ": unsupported point data record format 9 (0-3, 6-8)");
  EXPECT_TRUE(contains(variant("laz.las", [](std::string& b) { b[104] = static_cast<char>(0x87); }),
              "compressed (LAZ"));
  EXPECT_EQ(variant("hs.las", [](std::string& b) { b[94] = static_cast<char>(200), b[95] = 0; }),
            dir / "hs.las" + ": header size 200 is below the 375 bytes of LAS 1.4");
  EXPECT_EQ(variant("rec.las", [](std::string& b) { b[105] = 20, b[106] = 0; }),
            dir / "rec.las" + ": point data record length 20 is below the 36 bytes of point format 7");
  EXPECT_TRUE(contains(variant("vlr.las", [](std::string& b) { b[375 + 20] = static_cast<char>(0xff), b[375 + 21] = 0x7f; }),
              "VLR 0 ('LASF_Projection' 2112, 32767 bytes) runs past the start of the point data"));
  EXPECT_TRUE(contains(variant("head.las", [](std::string& b) { b.resize(300); }),
              "truncated: header size 375 but the file has 300 bytes"));
  EXPECT_TRUE(contains(errorOf(dir / "missing.las"), "missing.las"));
}

// A LAS 1.2 point format 3 file made byte by byte: the reader also takes other tools' classic files.
TEST(Las, ReadsLas12PointFormat3) {
  TempDir dir;
  std::string b(227 + 34 * 2, '\0');
  b.replace(0, 4, "LASF");
  b[24] = 1, b[25] = 2;
  auto put16 = [&](std::size_t o, std::uint16_t v) { std::memcpy(&b[o], &v, 2); };
  auto put32 = [&](std::size_t o, std::uint32_t v) { std::memcpy(&b[o], &v, 4); };
  auto putD = [&](std::size_t o, double v) { std::memcpy(&b[o], &v, 8); };
  put16(94, 227);
  put32(96, 227);
  b[104] = 3;
  put16(105, 34);
  put32(107, 2);
  for (int a = 0; a < 3; ++a) putD(131 + 8 * a, 0.01), putD(155 + 8 * a, 100.0 * (a + 1));
  for (int i = 0; i < 2; ++i) {
    const std::size_t r = 227 + 34 * i;
    put32(r, 150 + i), put32(r + 4, static_cast<std::uint32_t>(-25)), put32(r + 8, 7);
    put16(r + 12, 1000 + i);
    b[r + 15] = static_cast<char>(0x80 | 6);  // withheld flag + class 6 (building)
    putD(r + 20, 12.5 * (i + 1));
    put16(r + 28, 65535), put16(r + 30, 257 * 10), put16(r + 32, 0);
  }
  writeBytes(dir / "v12.las", b);
  const LasCloud c = readLas(dir / "v12.las");
  ASSERT_EQ(c.xyz.size(), 2u);
  EXPECT_NEAR(c.xyz[1].x(), 101.51, 1e-9);
  EXPECT_NEAR(c.xyz[1].y(), 199.75, 1e-9);
  EXPECT_NEAR(c.xyz[1].z(), 300.07, 1e-9);
  EXPECT_EQ(c.cloud.field("classification")[0], 6);
  EXPECT_EQ(c.cloud.field("intensity")[1], 1001);
  EXPECT_EQ(c.cloud.field("gps_time")[1], 25.0);
  EXPECT_EQ(c.cloud.field("red")[0], 255);
  EXPECT_EQ(c.cloud.field("green")[0], 10);
  b.resize(227 + 34 + 10);
  writeBytes(dir / "cut12.las", b);
  EXPECT_TRUE(contains(errorOf(dir / "cut12.las"), "truncated: the header promises 2 points of 34 bytes"));
}

TEST(Las, FusedClasses) {
  PointCloud c;
  c.xyz.resize(4);
  c.setField("crack_label", {1, 0, 0, 1}, ScalarType::kUInt8);
  c.setField("view_count", {2, 1, 0, 0}, ScalarType::kUInt16);
  EXPECT_EQ(fusedCloudClasses(c), (std::vector<double>{64, 65, 1, 64}));
  PointCloud none;
  EXPECT_THROW(fusedCloudClasses(none), std::out_of_range);
}

TEST(Las, InspectDescribesClassesFieldsAndFrame) {
  TempDir dir;
  const PointCloud in = fusedCloud(300, 7);
  const LasExport e = lasExport(in, RunFrames{});
  writeLas(dir / "c.las", e.cloud, e.options);
  const LasInfo info = inspectLas(dir / "c.las");
  EXPECT_EQ(info.header.points, 300u);
  EXPECT_TRUE(info.warnings.empty()) << info.warnings.front();
  EXPECT_EQ(info.frame["name"], "world");
  EXPECT_EQ(info.extra_fields,
            (std::vector<std::string>{"crack_label", "crack_prob", "nx", "ny", "nz", "view_count"}));
  const std::vector<double> cls = fusedCloudClasses(in);
  std::uint64_t crack = std::count(cls.begin(), cls.end(), double(kLasClassCrack));
  EXPECT_EQ(info.classes.at(kLasClassCrack), crack);
  EXPECT_EQ(info.classes.at(kLasClassCrack) + info.classes.at(kLasClassConcrete) + info.classes.at(kLasClassOther), 300u);
  const std::string text = lasInfoText(info);
  EXPECT_TRUE(contains(text, "LAS 1.4, point format 7 (55 bytes a point, 19 extra), 300 points"));
  EXPECT_TRUE(contains(text, "frame: world [m]"));
  EXPECT_TRUE(contains(text, "crack (crackscan)"));
  EXPECT_TRUE(contains(text, "crack_prob : float32"));
  const nlohmann::json j = lasInfoJson(info);
  EXPECT_EQ(j["point_format"], 7);
  EXPECT_EQ(j["classes"].size(), info.classes.size());
  // The descriptor texts name the meaning of the fields.
  bool described = false;
  for (const auto& v : info.vlrs)
    if (v.user_id == "LASF_Spec" && v.record_id == 4)
      described = std::string(v.data.c_str() + 192 + 160) == "fused crack probability, 0-1";
  EXPECT_TRUE(described);
  // A stale header bound is reported.
  std::string b = detail::readFile(dir / "c.las");
  const double wrong = 99.0;
  std::memcpy(&b[179], &wrong, 8);  // max X
  writeBytes(dir / "stale.las", b);
  const LasInfo stale = inspectLas(dir / "stale.las");
  ASSERT_EQ(stale.warnings.size(), 1u);
  EXPECT_TRUE(contains(stale.warnings[0], "header bounds of X"));
}

}  // namespace
}  // namespace crackscan::io
