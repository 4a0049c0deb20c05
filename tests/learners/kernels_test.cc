// Tests of the per-mode profile kernels.
#include "kernels.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "planted.h"

namespace roar::learners::internal {
namespace {

TEST(Kernels, ProfileKernelIsPsdAndGroupsAlikeObjects) {
  auto p = testing::MakePlanted();
  KernelOptions o;
  const auto profiles = Profiles(p.tensor, p.tensor.cells(), Mode::kObject, o);
  const Eigen::MatrixXd k = ExactKernel(profiles, o);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(k);
  EXPECT_GT(eig.eigenvalues().minCoeff(), -1e-9);
  // Same group (0 and 1) far more alike than different groups (0 and 12).
  EXPECT_GT(k(0, 1), k(0, 12) + 0.3);
  // Never a bare identity: distinct objects of a group are similar.
  EXPECT_GT(k(0, 1), 0.1);
}

TEST(Kernels, FeatureMapsReproduceTheKernel) {
  auto p = testing::MakePlanted();
  KernelOptions o;
  o.rank = 100;
  const auto profiles = Profiles(p.tensor, p.tensor.cells(), Mode::kObject, o);
  const Eigen::MatrixXd k = ExactKernel(profiles, o);
  const Eigen::MatrixXd f = FeatureMap(profiles, o);
  EXPECT_LT((f * f.transpose() - k).norm(), 1e-6 * k.norm());
  // Nyström on the same data approximates it.
  o.max_exact = 0;
  o.rank = 20;
  const Eigen::MatrixXd g = FeatureMap(profiles, o);
  EXPECT_LT((g * g.transpose() - k).norm(), 0.5 * k.norm());
}

TEST(Kernels, ObjectsKnownOnlyByFeaturesAreSimilarToLookalikes) {
  RelationTensor t;
  ASSERT_TRUE(t.Add("cucumber", "cut", "null").ok());
  ASSERT_TRUE(t.Add("knife", "cut", "with").ok());
  for (auto [obj, edible, sharp] :
       {std::tuple{"cucumber", 1.0, 0.0}, {"knife", 0.0, 1.0}, {"banana", 1.0, 0.0}}) {
    ASSERT_TRUE(t.SetFeature(obj, "edible", edible).ok());
    ASSERT_TRUE(t.SetFeature(obj, "sharp", sharp).ok());
  }
  KernelOptions o;
  const Eigen::MatrixXd k = ExactKernel(Profiles(t, t.cells(), Mode::kObject, o), o);
  const int32_t cucumber = t.objects().Find("cucumber"), knife = t.objects().Find("knife"),
                banana = t.objects().Find("banana");
  EXPECT_GT(k(banana, cucumber), k(banana, knife) + 0.1);
}

TEST(Kernels, GraphNeighboursMakeRelatedEntitiesAlike) {
  RelationTensor t(TensorKind::kGraph);
  ASSERT_TRUE(t.Add("mug.o", "HasMat", "ceramic.m").ok());
  ASSERT_TRUE(t.Add("ceramic.m", "MatCanBe", "wash.a").ok());
  ASSERT_TRUE(t.Add("apple.o", "ObjCanBe", "eat.a").ok());
  KernelOptions o;
  o.neighbour_weight = 3;
  const Eigen::MatrixXd k = ExactKernel(Profiles(t, t.cells(), Mode::kObject, o), o);
  const int32_t mug = t.objects().Find("mug.o"), ceramic = t.objects().Find("ceramic.m"),
                apple = t.objects().Find("apple.o");
  EXPECT_GT(k(mug, ceramic), k(mug, apple) + 0.01);
}

}  // namespace
}  // namespace roar::learners::internal
