#include "hexapod/motion/rhythmic_dmp.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <stdexcept>

namespace hexapod::motion {

double stableStepLimit(const DmpGains& gains) {
  // The positive root of 4 - 2 a h - a b h^2 = 0 (the eigenvalue of M at -1).
  const double a = gains.alpha_z, ab = gains.alpha_z * gains.beta_z;
  return (std::sqrt(a * a + 4.0 * ab) - a) / ab;
}

double maxTrainingStep(const DmpGains& gains) {
  // |L_h(pi / h)| = 4 / h^2 - 2 a / h - a b >= a b / G: the same root with b (1 + 1 / G).
  return stableStepLimit({gains.alpha_z, gains.beta_z * (1.0 + 1.0 / kMaxNyquistGain)});
}

int trainingSubsteps(const DmpGains& gains, double h_sample) {
  const double ratio = h_sample / maxTrainingStep(gains);
  return ratio <= 1.0 ? 1 : static_cast<int>(std::ceil(ratio));
}

double trainedStep(const DmpGains& gains, double tau_demo, double dt) {
  const double samples = std::max(1.0, std::round(kTwoPi * tau_demo / dt));
  const double h_sample = kTwoPi / samples;
  return h_sample / trainingSubsteps(gains, h_sample);
}

namespace {

// Eq 3.6 for n steps of h = h_sample / n per sample, on the trigonometric
// interpolant Q(s) = sum_m c_m exp(i w_m s) of the samples (s in samples,
// w_m = 2 pi m / N, m in (-N/2, N/2]): per harmonic the semi-implicit Euler
// operator D2 + a D- + a b, with the shifts s +- 1/n, is
//   L(w) = (2 cos(w / n) - 2) / h^2 + a (1 - exp(-i w / n)) / h + a b,
// and f_k = Re sum_m c_m L(w_m) exp(i w_m k) - a b g. At n = 1 this is the
// finite-difference form exactly (the shifts land on samples); a Nyquist term
// (even N) is cos(pi s), whose real part this is. O(N^2): N <= 1000 offline.
Eigen::VectorXd forcingTargetSubstepped(const DmpGains& gains, double h_sample, int n, double goal,
                                        const Eigen::Ref<const Eigen::VectorXd>& q) {
  const Eigen::Index count = q.size();
  const double h = h_sample / n;
  const double a = gains.alpha_z, ab = gains.alpha_z * gains.beta_z;
  Eigen::VectorXcd c = Eigen::VectorXcd::Zero(count), lc(count);
  Eigen::VectorXd w(count);
  for (Eigen::Index m = 0; m < count; ++m) {
    const Eigen::Index harmonic = 2 * m > count ? m - count : m;  // (-N/2, N/2]
    w[m] = kTwoPi * static_cast<double>(harmonic) / static_cast<double>(count);
    for (Eigen::Index k = 0; k < count; ++k) c[m] += q[k] * std::polar(1.0, -w[m] * static_cast<double>(k));
    c[m] /= static_cast<double>(count);
    const std::complex<double> op = (2.0 * std::cos(w[m] / n) - 2.0) / (h * h) +
                                    a * (1.0 - std::polar(1.0, -w[m] / n)) / h + ab;  // Eq 3.3-3.4, n steps
    lc[m] = c[m] * op;
  }
  Eigen::VectorXd f(count);
  for (Eigen::Index k = 0; k < count; ++k) {
    double sum = 0;
    for (Eigen::Index m = 0; m < count; ++m) sum += (lc[m] * std::polar(1.0, w[m] * static_cast<double>(k))).real();
    f[k] = sum - ab * goal;  // Eq 3.6
  }
  return f;
}

}  // namespace

Eigen::VectorXd forcingTarget(const DmpGains& gains, double tau, double goal, double dt,
                              const Eigen::Ref<const Eigen::VectorXd>& q) {
  const int substeps = trainingSubsteps(gains, dt / tau);
  if (substeps > 1) return forcingTargetSubstepped(gains, dt / tau, substeps, goal, q);
  const Eigen::Index n = q.size();
  Eigen::VectorXd f(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const double prev = q[(k + n - 1) % n], next = q[(k + 1) % n];  // periodic
    const double qdd = (next - 2.0 * q[k] + prev) / (dt * dt);
    const double qd_backward = (q[k] - prev) / dt;
    f[k] = tau * tau * qdd - gains.alpha_z * (gains.beta_z * (goal - q[k]) - tau * qd_backward);  // Eq 3.6
  }
  return f;
}

RhythmicDmp::RhythmicDmp(DmpGains gains, double tau_demo, double goal, std::unique_ptr<FunctionApproximator> forcing)
    : gains_(gains), tau_demo_(tau_demo), goal_(goal), forcing_(std::move(forcing)) {
  if (!forcing_) throw std::invalid_argument("RhythmicDmp: no forcing term");
  if (!(tau_demo_ > 0)) throw std::invalid_argument("RhythmicDmp: tau must be positive");
}

RhythmicDmp::RhythmicDmp(const RhythmicDmp& other)
    : gains_(other.gains_), tau_demo_(other.tau_demo_), goal_(other.goal_), forcing_(other.forcing_->clone()) {}

RhythmicDmp& RhythmicDmp::operator=(const RhythmicDmp& other) {
  if (this != &other) *this = RhythmicDmp(other);
  return *this;
}

ReproductionError measureReproduction(const RhythmicDmp& dmp, const std::function<double(double)>& demonstrated,
                                      double tau, double dt, double start_phase, DmpState start, int periods,
                                      int skip_periods) {
  const long ticks_per_period = std::lround(kTwoPi * tau / dt);
  const long ticks = ticks_per_period * periods;
  const long skip = ticks_per_period * skip_periods;
  DmpState state = start;
  double phase = start_phase;
  double sum_sq = 0, max_abs = 0;
  long counted = 0;
  for (long k = 0; k < ticks; ++k) {
    dmp.step(phase, tau, 1.0, dmp.goal(), dt, state);
    phase += dt / tau;  // Eq 3.5
    if (k < skip) continue;
    const double error = state.y - demonstrated(phase);
    sum_sq += error * error;
    max_abs = std::max(max_abs, std::abs(error));
    ++counted;
  }
  return {std::sqrt(sum_sq / std::max<long>(1, counted)), max_abs};
}

}  // namespace hexapod::motion
