// Tests of the name -> value registry every kind of registered implementation uses.
#include "roar/common/registry.h"

#include <gtest/gtest.h>

namespace roar::common {
namespace {

TEST(Registry, FindsByNameAndListsTheNamesSorted) {
  Registry<int> r("learner");
  ASSERT_TRUE(r.Add("mmr", "tensor max-margin", 2).ok());
  ASSERT_TRUE(r.Add("ha", "homogeneity analysis", 1).ok());
  auto ha = r.Find("ha");
  ASSERT_TRUE(ha.ok()) << ha.status();
  EXPECT_EQ((*ha)->value, 1);
  EXPECT_EQ((*ha)->summary, "homogeneity analysis");
  EXPECT_EQ(r.Names(), (std::vector<std::string>{"ha", "mmr"}));
  auto entries = r.Entries();
  ASSERT_EQ(entries.size(), 2u);
  EXPECT_EQ(entries[1].name, "mmr");
  EXPECT_EQ(entries[1].value, 2);
}

TEST(Registry, AnUnknownNameIsNotFoundAndListsTheKnownOnes) {
  Registry<int> r("learner");
  ASSERT_TRUE(r.Add("ha", "", 1).ok());
  ASSERT_TRUE(r.Add("mmr", "", 2).ok());
  auto svm = r.Find("svm");
  EXPECT_EQ(svm.status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(svm.status().message(), "unknown learner 'svm' (known: ha, mmr)");
}

TEST(Registry, ADuplicateNameIsRefusedAndTheFirstStays) {
  Registry<int> r("search");
  ASSERT_TRUE(r.Add("astar", "first", 1).ok());
  absl::Status again = r.Add("astar", "second", 2);
  EXPECT_EQ(again.code(), absl::StatusCode::kAlreadyExists);
  EXPECT_EQ(again.message(), "search 'astar' is registered twice");
  EXPECT_EQ((*r.Find("astar"))->value, 1);
  EXPECT_EQ((*r.Find("astar"))->summary, "first");
  EXPECT_EQ(r.Add("", "no name", 3).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(r.Names(), std::vector<std::string>{"astar"});
}

TEST(RegistrarDeathTest, RegisteringANameTwiceAbortsNamingIt) {
  Registry<int> r("arm backend");
  Registrar<int> first(r, "mujoco", "", 1);
  EXPECT_DEATH(Registrar<int>(r, "mujoco", "", 2), "arm backend 'mujoco' is registered twice");
}

}  // namespace
}  // namespace roar::common
