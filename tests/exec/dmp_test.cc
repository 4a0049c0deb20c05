// Tests of DMPs: a curved demonstration is reproduced closely while the unforced system misses
// it; new goals are reached with the demonstration's shape.
#include "roar/exec/dmp.h"

#include <cmath>

#include "roar_testing_core.h"

namespace roar::exec {
namespace {

// A curved demonstration: 30 cm along x with a 10 cm arc up and a 4 cm sideways bulge, over
// 1.5 s with a minimum-jerk time law.
std::vector<TrajectorySample> CurvedDemo() {
  std::vector<TrajectorySample> demo;
  for (int i = 0; i <= 75; ++i) {
    double u = i / 75.0, s = u * u * u * (10 - 15 * u + 6 * u * u);
    demo.push_back(
        {1.5 * u, {0.2 + 0.3 * s, 0.04 * std::sin(2 * M_PI * s), 0.5 + 0.1 * std::sin(M_PI * s)}});
  }
  return demo;
}

// RMS distance between a rollout and a reference sampled at the same times.
double Rms(const std::vector<TrajectorySample>& a, const std::vector<TrajectorySample>& b) {
  EXPECT_EQ(a.size(), b.size());
  double sum = 0;
  size_t n = std::min(a.size(), b.size());
  for (size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) sum += std::pow(a[i].position[k] - b[i].position[k], 2);
  }
  return std::sqrt(sum / n);
}

double Distance(const Vec3& a, const Vec3& b) {
  return std::sqrt(std::pow(a[0] - b[0], 2) + std::pow(a[1] - b[1], 2) + std::pow(a[2] - b[2], 2));
}

TEST(Dmp, ReproducesACurvedDemonstrationWhereTheUnforcedSystemMissesIt) {
  auto demo = CurvedDemo();
  auto dmp = Dmp::Fit(demo);
  ROAR_ASSERT_OK(dmp);
  auto rollout = dmp->Rollout(demo.front().position, demo.back().position, 1.5, 0.02);
  auto baseline =
      Dmp::Unforced(1.5).Rollout(demo.front().position, demo.back().position, 1.5, 0.02);
  // The demonstration at the rollout's times.
  std::vector<TrajectorySample> reference;
  for (const auto& s : rollout)
    reference.push_back(demo[static_cast<size_t>(std::lround(s.time / 0.02))]);
  double fitted = Rms(rollout, reference), unforced = Rms(baseline, reference);
  RecordProperty("rms_fitted_mm", std::to_string(fitted * 1000));
  RecordProperty("rms_unforced_mm", std::to_string(unforced * 1000));
  EXPECT_LT(fitted, 0.002) << "fitted RMS " << fitted;       // within 2 mm
  EXPECT_GT(unforced, 0.02) << "unforced RMS " << unforced;  // misses by more than 2 cm
  EXPECT_GT(unforced, 10 * fitted);
  EXPECT_LT(Distance(rollout.back().position, demo.back().position), 0.002);
}

TEST(Dmp, ReachesANewGoalWithTheDemonstrationsShape) {
  auto demo = CurvedDemo();
  auto dmp = Dmp::Fit(demo);
  ROAR_ASSERT_OK(dmp);
  // Start elsewhere and go 25 cm along y instead of 30 cm along x.
  Vec3 start = {0.5, -0.1, 0.45}, goal = {0.5, 0.15, 0.45};
  auto rollout = dmp->Rollout(start, goal, 1.5, 0.02);
  EXPECT_LT(Distance(rollout.back().position, goal), 0.002);
  // The demonstration carried by the same similarity transform (rotation onto the new
  // displacement, scale by the length ratio).
  Vec3 from = {0.3, 0, 0}, to = {0, 0.25, 0};
  std::vector<TrajectorySample> expected;
  for (const auto& s : rollout) {
    const auto& d = demo[static_cast<size_t>(std::lround(s.time / 0.02))];
    Vec3 rel = {d.position[0] - 0.2, d.position[1], d.position[2] - 0.5};
    Vec3 moved = CarryDisplacement(from, to, rel);
    expected.push_back({s.time, {start[0] + moved[0], start[1] + moved[1], start[2] + moved[2]}});
  }
  EXPECT_LT(Rms(rollout, expected), 0.002);
  // The arc still rises 25/30 of 10 cm above the straight line.
  double top = 0;
  for (const auto& s : rollout) top = std::max(top, s.position[2] - start[2]);
  EXPECT_NEAR(top, 0.1 * 0.25 / 0.3, 0.004);
  // Slower replay: the same path, twice the time.
  auto slow = dmp->Rollout(start, goal, 3.0, 0.04);
  EXPECT_LT(Rms(slow, rollout), 0.002);
}

TEST(Dmp, ReplaysALoopThatEndsWhereItBeganAsDemonstrated) {
  std::vector<TrajectorySample> loop;
  for (int i = 0; i <= 60; ++i) {
    double u = i / 60.0, s = u * u * u * (10 - 15 * u + 6 * u * u);
    double r = 0.02 * std::sin(M_PI * s);
    loop.push_back({2.0 * u, {r * std::cos(4 * M_PI * s), r * std::sin(4 * M_PI * s), 0}});
  }
  auto dmp = Dmp::Fit(loop);
  ROAR_ASSERT_OK(dmp);
  Vec3 at = {0.6, -0.15, 0.45};
  auto rollout = dmp->Rollout(at, at, 2.0, 0.02);
  double max_r = 0;
  for (const auto& s : rollout) {
    max_r = std::max(max_r, std::hypot(s.position[0] - at[0], s.position[1] - at[1]));
  }
  EXPECT_NEAR(max_r, 0.02, 0.003);
  EXPECT_LT(Distance(rollout.back().position, at), 0.002);
}

TEST(Dmp, RejectsBadDemonstrations) {
  std::vector<TrajectorySample> two = {{0, {0, 0, 0}}, {1, {1, 0, 0}}};
  EXPECT_EQ(Dmp::Fit(two).status().code(), absl::StatusCode::kInvalidArgument);
  std::vector<TrajectorySample> backwards = {{0, {0, 0, 0}}, {1, {1, 0, 0}}, {0.5, {2, 0, 0}}};
  auto bad = Dmp::Fit(backwards);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("times must increase"), std::string::npos);
}

}  // namespace
}  // namespace roar::exec
