// Discrete Dynamic Movement Primitives in Cartesian space (Ijspeert et al. 2013), learned from a
// demonstrated trajectory and replayed to new start and goal positions.
#pragma once

#include <array>
#include <span>
#include <vector>

#include "absl/status/statusor.h"

namespace roar::exec {

// A point or displacement in metres (world frame unless said otherwise).
using Vec3 = std::array<double, 3>;

// One sample of a trajectory: a time (seconds from the start) and a position.
struct TrajectorySample {
  double time = 0;
  Vec3 position{};
};

// Gains and basis size. The gains are Ijspeert et al.'s: alpha_z = 25, beta_z = alpha_z / 4
// (critically damped), alpha_x = alpha_z / 3; 50 bases keep a 30 cm curved demonstration
// within about 1 mm RMS.
struct DmpParameters {
  // Number of Gaussian bases per dimension, and the gains.
  int basis = 50;
  double alpha_z = 25.0;
  double beta_z = 25.0 / 4.0;
  double alpha_x = 25.0 / 3.0;
};

// A discrete DMP over three dimensions. Transformation system
//   tau dz = alpha_z (beta_z (g - y) - z) + S f(x),  tau dy = z,
// canonical system tau dx = -alpha_x x, forcing term f(x) = sum_i psi_i(x) w_i / sum_i psi_i(x) x
// with Gaussian bases psi_i, weights fitted by locally weighted regression. S = s R carries the
// demonstration to a new start and goal: R is the smallest rotation of the demonstrated
// displacement (goal - start) onto the new one, s the ratio of their lengths, so that the shape
// is kept (a similarity transform); when either displacement is zero (e.g. a stirring loop that
// ends where it began) S = I and the shape is replayed as demonstrated.
class Dmp {
 public:
  // Fits a DMP to a demonstration (at least 3 samples, strictly increasing times). The samples
  // are resampled at 1 kHz along a Catmull-Rom spline before differentiation.
  static absl::StatusOr<Dmp> Fit(std::span<const TrajectorySample> demo,
                                 const DmpParameters& parameters = {});
  // The same system without forcing term (a critically damped point attractor), the baseline
  // a fitted DMP is compared with.
  static Dmp Unforced(double duration, const DmpParameters& parameters = {});

  // Integrates from `start` to `goal` over `duration` seconds (the demonstration's time scaled),
  // returning samples every `dt` seconds, the first at time 0 and the last at `duration`.
  std::vector<TrajectorySample> Rollout(const Vec3& start, const Vec3& goal, double duration,
                                        double dt) const;

  // Duration, start and goal of the demonstration.
  double demo_duration() const { return demo_duration_; }
  const Vec3& demo_start() const { return demo_start_; }
  const Vec3& demo_goal() const { return demo_goal_; }
  // Fitted weights, one vector of `basis` per dimension.
  const std::array<std::vector<double>, 3>& weights() const { return weights_; }

 private:
  Dmp() = default;
  // The forcing term of the three dimensions at phase x.
  Vec3 Forcing(double x) const;

  DmpParameters p_;
  std::vector<double> centers_, widths_;
  std::array<std::vector<double>, 3> weights_;
  double demo_duration_ = 1;
  Vec3 demo_start_{}, demo_goal_{};
};

// The transform S = s R of Dmp (above) that carries the displacement `from` onto `to`, applied
// to `v`; the identity when either displacement is (nearly) zero.
Vec3 CarryDisplacement(const Vec3& from, const Vec3& to, const Vec3& v);

}  // namespace roar::exec
