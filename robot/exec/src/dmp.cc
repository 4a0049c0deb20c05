// Discrete Cartesian DMPs: locally weighted regression of the forcing term, rollout.
#include "roar/exec/dmp.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace roar::exec {
namespace {

constexpr double kFitStep = 0.001;          // resampling step of demonstrations (s)
constexpr double kIntegrationStep = 0.001;  // integration step of rollouts (s)

double Norm(const Vec3& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

Vec3 Sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }

Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

double Dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Rotates v about the unit axis k by angle theta (Rodrigues).
Vec3 Rotate(const Vec3& v, const Vec3& k, double theta) {
  double c = std::cos(theta), s = std::sin(theta);
  Vec3 kxv = Cross(k, v);
  double kv = Dot(k, v);
  Vec3 out;
  for (int i = 0; i < 3; ++i) out[i] = v[i] * c + kxv[i] * s + k[i] * kv * (1 - c);
  return out;
}

// Catmull-Rom interpolation of the demonstration at time t.
Vec3 SampleSpline(std::span<const TrajectorySample> d, double t) {
  size_t i = 0;
  while (i + 2 < d.size() && d[i + 1].time <= t) ++i;
  const TrajectorySample& p1 = d[i];
  const TrajectorySample& p2 = d[i + 1];
  const TrajectorySample& p0 = i > 0 ? d[i - 1] : p1;
  const TrajectorySample& p3 = i + 2 < d.size() ? d[i + 2] : p2;
  double h = p2.time - p1.time;
  double u = std::clamp((t - p1.time) / h, 0.0, 1.0);
  Vec3 out;
  for (int k = 0; k < 3; ++k) {
    // Tangents scaled to the segment (non-uniform Catmull-Rom).
    double m1 = (p2.position[k] - p0.position[k]) / std::max(p2.time - p0.time, 1e-12) * h;
    double m2 = (p3.position[k] - p1.position[k]) / std::max(p3.time - p1.time, 1e-12) * h;
    if (&p0 == &p1) m1 = p2.position[k] - p1.position[k];
    if (&p3 == &p2) m2 = p2.position[k] - p1.position[k];
    double u2 = u * u, u3 = u2 * u;
    out[k] = (2 * u3 - 3 * u2 + 1) * p1.position[k] + (u3 - 2 * u2 + u) * m1 +
             (-2 * u3 + 3 * u2) * p2.position[k] + (u3 - u2) * m2;
  }
  return out;
}

}  // namespace

Vec3 CarryDisplacement(const Vec3& from, const Vec3& to, const Vec3& v) {
  double nf = Norm(from), nt = Norm(to);
  if (nf < 1e-6 || nt < 1e-6) return v;
  double s = nt / nf;
  Vec3 a = {from[0] / nf, from[1] / nf, from[2] / nf};
  Vec3 b = {to[0] / nt, to[1] / nt, to[2] / nt};
  Vec3 axis = Cross(a, b);
  double sin_theta = Norm(axis), cos_theta = Dot(a, b);
  Vec3 r = v;
  if (sin_theta > 1e-9) {
    axis = {axis[0] / sin_theta, axis[1] / sin_theta, axis[2] / sin_theta};
    r = Rotate(v, axis, std::atan2(sin_theta, cos_theta));
  } else if (cos_theta < 0) {
    // Opposite directions: half a turn about an axis normal to them, vertical if possible.
    Vec3 k = Cross(a, {0, 0, 1});
    if (Norm(k) < 1e-6) k = Cross(a, {1, 0, 0});
    double nk = Norm(k);
    r = Rotate(v, {k[0] / nk, k[1] / nk, k[2] / nk}, M_PI);
  }
  return {s * r[0], s * r[1], s * r[2]};
}

absl::StatusOr<Dmp> Dmp::Fit(std::span<const TrajectorySample> demo,
                             const DmpParameters& parameters) {
  if (demo.size() < 3) {
    return absl::InvalidArgumentError(
        absl::StrCat("a demonstration needs at least 3 samples, got ", demo.size()));
  }
  for (size_t i = 1; i < demo.size(); ++i) {
    if (!(demo[i].time > demo[i - 1].time)) {
      return absl::InvalidArgumentError(
          absl::StrCat("demonstration times must increase (sample ", i + 1, ")"));
    }
  }
  if (parameters.basis < 2) return absl::InvalidArgumentError("a DMP needs at least 2 bases");
  Dmp dmp = Unforced(demo.back().time - demo.front().time, parameters);
  dmp.demo_start_ = demo.front().position;
  dmp.demo_goal_ = demo.back().position;

  // Resample uniformly, then differentiate by central differences.
  double t0 = demo.front().time, tau = dmp.demo_duration_;
  int n = std::max(3, static_cast<int>(std::lround(tau / kFitStep)) + 1);
  double h = tau / (n - 1);
  std::vector<Vec3> y(n);
  for (int i = 0; i < n; ++i) y[i] = SampleSpline(demo, t0 + i * h);
  const DmpParameters& p = dmp.p_;
  std::vector<double> x(n);
  for (int i = 0; i < n; ++i) x[i] = std::exp(-p.alpha_x * (i * h) / tau);
  for (int k = 0; k < 3; ++k) {
    std::vector<double> f(n);
    for (int i = 0; i < n; ++i) {
      double yd = (y[std::min(i + 1, n - 1)][k] - y[std::max(i - 1, 0)][k]) /
                  (h * (std::min(i + 1, n - 1) - std::max(i - 1, 0)));
      double ydd = i == 0 || i == n - 1 ? 0.0 : (y[i + 1][k] - 2 * y[i][k] + y[i - 1][k]) / (h * h);
      if (i == 0 || i == n - 1) yd = i == 0 ? 0.0 : yd;
      // f_target = tau^2 ydd - alpha_z (beta_z (g - y) - tau yd)
      f[i] = tau * tau * ydd - p.alpha_z * (p.beta_z * (dmp.demo_goal_[k] - y[i][k]) - tau * yd);
    }
    // Locally weighted regression, one weight per basis: w = sum psi x f / sum psi x^2.
    for (int b = 0; b < p.basis; ++b) {
      double num = 0, den = 0;
      for (int i = 0; i < n; ++i) {
        double psi =
            std::exp(-dmp.widths_[b] * (x[i] - dmp.centers_[b]) * (x[i] - dmp.centers_[b]));
        num += psi * x[i] * f[i];
        den += psi * x[i] * x[i];
      }
      dmp.weights_[k][b] = den > 1e-12 ? num / den : 0.0;
    }
  }
  return dmp;
}

Dmp Dmp::Unforced(double duration, const DmpParameters& parameters) {
  Dmp dmp;
  dmp.p_ = parameters;
  dmp.p_.basis = std::max(2, parameters.basis);
  dmp.demo_duration_ = duration > 0 ? duration : 1.0;
  int nb = dmp.p_.basis;
  dmp.centers_.resize(nb);
  dmp.widths_.resize(nb);
  // Centres spaced evenly in time, i.e. exponentially in the phase x.
  for (int b = 0; b < nb; ++b) dmp.centers_[b] = std::exp(-dmp.p_.alpha_x * b / (nb - 1.0));
  for (int b = 0; b < nb; ++b) {
    double gap =
        b + 1 < nb ? dmp.centers_[b] - dmp.centers_[b + 1] : dmp.centers_[b - 1] - dmp.centers_[b];
    dmp.widths_[b] = 1.0 / (0.55 * gap * 0.55 * gap);
  }
  for (auto& w : dmp.weights_) w.assign(nb, 0.0);
  return dmp;
}

Vec3 Dmp::Forcing(double x) const {
  Vec3 num = {0, 0, 0};
  double den = 0;
  for (int b = 0; b < p_.basis; ++b) {
    double psi = std::exp(-widths_[b] * (x - centers_[b]) * (x - centers_[b]));
    for (int d = 0; d < 3; ++d) num[d] += psi * weights_[d][b];
    den += psi;
  }
  if (den < 1e-300) return {0, 0, 0};
  return {num[0] / den * x, num[1] / den * x, num[2] / den * x};
}

std::vector<TrajectorySample> Dmp::Rollout(const Vec3& start, const Vec3& goal, double duration,
                                           double dt) const {
  std::vector<TrajectorySample> out;
  double tau = duration > 0 ? duration : demo_duration_;
  Vec3 demo_disp = Sub(demo_goal_, demo_start_), new_disp = Sub(goal, start);
  Vec3 y = start, z = {0, 0, 0};
  double x = 1.0, t = 0;
  int steps_per_sample = std::max(1, static_cast<int>(std::lround(dt / kIntegrationStep)));
  double h = dt / steps_per_sample;
  int samples = static_cast<int>(std::lround(tau / dt));
  out.reserve(samples + 1);
  out.push_back({0.0, y});
  for (int s = 1; s <= samples; ++s) {
    for (int k = 0; k < steps_per_sample; ++k) {
      Vec3 f = CarryDisplacement(demo_disp, new_disp, Forcing(x));
      for (int d = 0; d < 3; ++d) {
        double dz = (p_.alpha_z * (p_.beta_z * (goal[d] - y[d]) - z[d]) + f[d]) / tau;
        z[d] += dz * h;
        y[d] += z[d] / tau * h;
      }
      x += -p_.alpha_x * x / tau * h;
      t += h;
    }
    out.push_back({s * dt, y});
  }
  return out;
}

}  // namespace roar::exec
