// Tests of the packed state registry: round trips, duplicate detection and
// the memory bound of ceil(F/8) + 16 bytes per stored state.
#include "state_registry.h"

#include <random>

#include "gtest/gtest.h"

namespace roar::planner {
namespace {

std::vector<uint64_t> RandomState(int facts, std::mt19937_64& rng) {
  std::vector<uint64_t> s((facts + 63) / 64, 0);
  for (auto& w : s) w = rng();
  if (facts % 64) s.back() &= (uint64_t{1} << (facts % 64)) - 1;
  return s;
}

TEST(PddlStateRegistry, StoresUnpacksAndFindsStates) {
  std::mt19937_64 rng(1);
  for (int facts : {1, 7, 8, 9, 63, 64, 65, 200}) {
    SCOPED_TRACE(facts);
    StateRegistry reg(facts, /*store_g=*/true);
    EXPECT_EQ(reg.packed_bytes(), static_cast<size_t>((facts + 7) / 8));
    std::vector<std::vector<uint64_t>> states;
    for (int i = 0; i < 500; ++i) states.push_back(RandomState(facts, rng));
    std::vector<uint32_t> ids;
    for (const auto& s : states) ids.push_back(reg.Insert(s.data()).first);
    std::vector<uint64_t> out(reg.num_words());
    for (size_t i = 0; i < states.size(); ++i) {
      auto [id, inserted] = reg.Insert(states[i].data());
      EXPECT_FALSE(inserted);
      EXPECT_EQ(id, ids[i]);
      reg.Unpack(id, out.data());
      EXPECT_EQ(out, states[i]);
    }
    EXPECT_LE(reg.size(), states.size());
  }
  StateRegistry reg(70, /*store_g=*/true);
  std::vector<uint64_t> a{1, 0}, b{2, 1};
  uint32_t ia = reg.Insert(a.data()).first, ib = reg.Insert(b.data()).first;
  EXPECT_NE(ia, ib);
  reg.set_g(ib, 17);
  reg.set_parent(ib, ia);
  EXPECT_EQ(reg.g(ib), 17);
  EXPECT_EQ(reg.parent(ib), ia);
  EXPECT_EQ(reg.parent(ia), StateRegistry::kNone);
  EXPECT_EQ(reg.g(ia), INT32_MAX);
}

TEST(PddlStateRegistry, UsesAtMostCeilFOver8Plus16BytesPerState) {
  std::mt19937_64 rng(2);
  for (int facts : {20, 100, 461, 1000}) {
    for (bool g : {false, true}) {
      SCOPED_TRACE(std::to_string(facts) + (g ? " with g" : ""));
      StateRegistry reg(facts, g);
      const double bound = (facts + 7) / 8 + 16;
      for (int i = 1; i <= 200000; ++i) {
        auto s = RandomState(facts, rng);
        reg.Insert(s.data());
        // The bound holds at every size, right after each growth too.
        if (i % 997 == 0 || i == 200000) {
          ASSERT_LE(static_cast<double>(reg.used_bytes()) / reg.size(), bound) << i;
        }
      }
      // What is allocated approaches what is used: at most a few chunks more.
      EXPECT_LE(static_cast<double>(reg.allocated_bytes()) / reg.size(), bound + 1);
    }
  }
}

}  // namespace
}  // namespace roar::planner
