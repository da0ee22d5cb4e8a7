// Matching on hand-made polylines: one to one (a small offset), a split, a merge, a new crack, a
// vanished one, a crossing crack that runs the other way (not linked), duplicate ids refused.
#include <gtest/gtest.h>

#include "monitor/matching.h"

namespace crackscan::monitor {
namespace {

CrackLine line(int id, Vec3 a, Vec3 b) { return {id, {a, b}}; }

const MatchGroup* groupOf(const MatchResult& r, int a_id, int b_id) {
  for (const auto& g : r.groups) {
    const bool ha = a_id < 0 || std::find(g.a.begin(), g.a.end(), a_id) != g.a.end();
    const bool hb = b_id < 0 || std::find(g.b.begin(), g.b.end(), b_id) != g.b.end();
    if (ha && hb && (a_id >= 0 || b_id >= 0)) return &g;
  }
  return nullptr;
}

TEST(Matching, SplitsMergesNewAndVanished) {
  const std::vector<CrackLine> a{
      line(1, Vec3(0, 0, 0), Vec3(0.2, 0, 0)),                   // matched (B 1.5 mm off, a bit longer)
      line(2, Vec3(0, 0.1, 0), Vec3(0.3, 0.1, 0)),               // split in B
      line(3, Vec3(0, 0.2, 0), Vec3(0.12, 0.2, 0)),              // merged in B with 4
      line(4, Vec3(0.14, 0.2, 0), Vec3(0.3, 0.2, 0)),
      line(5, Vec3(0, 0.4, 0), Vec3(0.1, 0.45, 0)),              // vanished
  };
  const std::vector<CrackLine> b{
      line(10, Vec3(-0.01, 0.0015, 0), Vec3(0.22, 0.0015, 0)),
      line(11, Vec3(0, 0.101, 0), Vec3(0.14, 0.101, 0)),
      line(12, Vec3(0.16, 0.099, 0), Vec3(0.3, 0.099, 0)),
      line(13, Vec3(0, 0.2, 0), Vec3(0.3, 0.2, 0)),
      line(14, Vec3(0.5, 0.5, 0), Vec3(0.6, 0.55, 0)),           // new
      line(15, Vec3(0.1, -0.05, 0), Vec3(0.1, 0.05, 0)),         // crosses 1 at right angles: new
  };
  const MatchResult r = matchCracks(a, b, MatchOptions{});
  const MatchGroup* g1 = groupOf(r, 1, 10);
  ASSERT_TRUE(g1);
  EXPECT_EQ(g1->kind, "matched");
  EXPECT_EQ(g1->b, std::vector<int>{10});
  const MatchGroup* g2 = groupOf(r, 2, -1);
  ASSERT_TRUE(g2);
  EXPECT_EQ(g2->kind, "split");
  EXPECT_EQ(g2->b, (std::vector<int>{11, 12}));
  const MatchGroup* g3 = groupOf(r, -1, 13);
  ASSERT_TRUE(g3);
  EXPECT_EQ(g3->kind, "merged");
  EXPECT_EQ(g3->a, (std::vector<int>{3, 4}));
  const MatchGroup* g5 = groupOf(r, 5, -1);
  ASSERT_TRUE(g5);
  EXPECT_EQ(g5->kind, "vanished");
  for (int id : {14, 15}) {
    const MatchGroup* g = groupOf(r, -1, id);
    ASSERT_TRUE(g) << id;
    EXPECT_EQ(g->kind, "new") << id;
    EXPECT_TRUE(g->a.empty());
  }
  // Every crack in exactly one group.
  std::size_t na = 0, nb = 0;
  for (const auto& g : r.groups) na += g.a.size(), nb += g.b.size();
  EXPECT_EQ(na, a.size());
  EXPECT_EQ(nb, b.size());
}

TEST(Matching, EmptyInputsAndDuplicateIds) {
  EXPECT_TRUE(matchCracks({}, {}, MatchOptions{}).groups.empty());
  const std::vector<CrackLine> a{line(1, Vec3(0, 0, 0), Vec3(0.1, 0, 0))};
  const MatchResult r = matchCracks(a, {}, MatchOptions{});
  ASSERT_EQ(r.groups.size(), 1u);
  EXPECT_EQ(r.groups[0].kind, "vanished");
  const std::vector<CrackLine> dup{a[0], a[0]};
  EXPECT_THROW(matchCracks(dup, a, MatchOptions{}), std::invalid_argument);
}

TEST(Matching, ResampleKeepsEndsAndStep) {
  const auto p = resample({Vec3(0, 0, 0), Vec3(0.1, 0, 0), Vec3(0.1, 0.05, 0)}, 0.01);
  EXPECT_EQ(p.size(), 16u);
  EXPECT_NEAR((p.back() - Vec3(0.1, 0.05, 0)).norm(), 0.0, 1e-12);
  const Projection pr = projectOnto(p, Vec3(0.05, 0.01, 0));
  EXPECT_NEAR(pr.distance, 0.01, 1e-9);
  EXPECT_NEAR(pr.s, 0.05, 1e-9);
}

}  // namespace
}  // namespace crackscan::monitor
