#include "hexapod/motion/rhythmic_dmp.hpp"

#include <cmath>
#include <stdexcept>

namespace hexapod::motion {

Eigen::VectorXd forcingTarget(const DmpGains& gains, double tau, double goal, double dt,
                              const Eigen::Ref<const Eigen::VectorXd>& q) {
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
