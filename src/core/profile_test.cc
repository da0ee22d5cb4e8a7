#include "core/profile.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>
#include <vector>

namespace crackscan {
namespace {

TEST(Profile, CpuAndRssAreReadAndTheSamplerSeesAStagesPeak) {
  const double cpu0 = processCpuSeconds();
  volatile double x = 0;
  for (int i = 0; i < 20000000; ++i) x = x + 1e-9 * i;
  EXPECT_GT(processCpuSeconds(), cpu0);
  const std::size_t rss = currentRssBytes();
  ASSERT_GT(rss, 0u) << "no /proc/self/status";
  RssSampler sampler(5);
  sampler.mark();
  {
    std::vector<char> big(200u << 20, 1);  // 200 MiB, touched
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    EXPECT_GE(peakRssBytes(), rss + (150u << 20));
  }
  EXPECT_GE(sampler.peakBytes(), rss + (150u << 20)) << "the sampler missed the stretch's peak";
  sampler.mark();  // the next stretch starts from what is resident now
  EXPECT_LT(sampler.peakBytes(), currentRssBytes() + (50u << 20));
  EXPECT_GE(peakRssBytes(), rss + (150u << 20)) << "the process peak must stay for /usr/bin/time";
}

TEST(Profile, StepsAccumulateAcrossCallsAndThreadsOnlyWhenEnabled) {
  StepProfile& p = StepProfile::global();
  p.clear();
  p.enable(false);
  { ScopedStep s("test/off"); }
  EXPECT_TRUE(p.entries().empty());
  p.enable(true);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([] {
      for (int i = 0; i < 10; ++i) ScopedStep s("test/on");
    });
  for (auto& t : threads) t.join();
  { ScopedStep s("test/second"); }
  const auto e = p.entries();
  ASSERT_EQ(e.size(), 2u);
  EXPECT_EQ(e[0].name, "test/on");
  EXPECT_EQ(e[0].calls, 40u);
  EXPECT_GE(e[0].wall_s, 0.0);
  EXPECT_EQ(e[1].name, "test/second");
  p.enable(false);
  p.clear();
}

}  // namespace
}  // namespace crackscan
