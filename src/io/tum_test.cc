#include <gtest/gtest.h>

#include <fstream>

#include "io/test_util.h"
#include "io/tum.h"

namespace crackscan::io {
namespace {

using testing::TempDir;

Trajectory makeTrajectory() {
  std::vector<StampedPose> p;
  for (int i = 0; i < 20; ++i) {
    StampedPose s;
    s.t = testing::kT0 + i * 10'000'001LL;  // odd ns: must survive the text round trip
    s.T = makePose(Quat(Eigen::AngleAxisd(0.1 * i, Vec3(1, 2, 3).normalized())), Vec3(0.1 * i, -2.0, 1e-3 * i));
    p.push_back(s);
  }
  return Trajectory(p);
}

void expectSame(const Trajectory& a, const Trajectory& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a.poses()[i].t, b.poses()[i].t);
    EXPECT_TRUE(a.poses()[i].T.isApprox(b.poses()[i].T, 1e-12)) << i;
  }
}

TEST(Tum, RoundTripBothOrders) {
  TempDir d;
  const Trajectory t = makeTrajectory();
  writeTum(d / "xyzw.txt", t, TumOrder::kXyzw);
  writeTum(d / "wxyz.txt", t, TumOrder::kWxyz);
  expectSame(t, readTum(d / "xyzw.txt", TumOrder::kXyzw));
  expectSame(t, readTum(d / "wxyz.txt", TumOrder::kWxyz));
}

TEST(Tum, OrderMatters) {
  TempDir d;
  std::ofstream(d / "a.txt") << "# comment\n1.0 1 2 3 0 0 0 1\n";  // TUM: identity (qw last)
  const Trajectory a = readTum(d / "a.txt", TumOrder::kXyzw);
  EXPECT_TRUE(a.poses()[0].T.rotation().isApprox(Mat3::Identity()));
  EXPECT_EQ(a.poses()[0].t, kNsPerSecond);
  const Trajectory b = readTum(d / "a.txt", TumOrder::kWxyz);  // read as w=0, z=1: 180 deg about z
  EXPECT_NEAR(b.poses()[0].T.rotation()(0, 0), -1.0, 1e-12);
}

TEST(Tum, BadLinesNameFileAndLine) {
  TempDir d;
  std::ofstream(d / "short.txt") << "1.0 1 2 3 0 0 0 1\n2.0 1 2 3 0 0 1\n";
  std::ofstream(d / "order.txt") << "2.0 1 2 3 0 0 0 1\n2.0 1 2 3 0 0 0 1\n";
  std::ofstream(d / "nan.txt") << "1.0 nan 2 3 0 0 0 1\n";
  for (const char* f : {"short.txt", "order.txt", "nan.txt"}) {
    try {
      readTum(d / f);
      FAIL() << f;
    } catch (const std::runtime_error& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(std::string(f) + ":"), std::string::npos) << msg;
    }
  }
  EXPECT_THROW(readTum(d / "none.txt"), std::runtime_error);
}

// Found by fuzz/tum_fuzz: an 11-digit stamp overflowed int64 nanoseconds (UB) instead of being refused.
TEST(Tum, StampBeyondInt64NanosecondsIsRefused) {
  TempDir d;
  std::ofstream(d / "big.txt") << "17095516101 1 0 0 0 0 0 1\n";
  std::ofstream(d / "edge.txt") << "9223372036.9 1 0 0 0 0 0 1\n";
  for (const char* f : {"big.txt", "edge.txt"}) {
    try {
      readTum(d / f);
      FAIL() << f;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(std::string(f) + ":1: bad time"), std::string::npos) << e.what();
    }
  }
  // The largest whole-second stamp that fits is still exact.
  std::ofstream(d / "max.txt") << "9223372035.999999999 1 0 0 0 0 0 1\n";
  EXPECT_EQ(readTum(d / "max.txt").poses()[0].t, 9'223'372'035'999'999'999LL);
}

}  // namespace
}  // namespace crackscan::io
