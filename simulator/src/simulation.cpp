#include "hexapod/sim/simulation.hpp"

#include "hexapod/periodic_loop.hpp"

namespace hexapod::sim {

Simulation::Simulation(const SimModel& model, WorldOptions options)
    : model_(model),
      world_(std::make_unique<SimWorld>(model, options)),
      ground_(std::make_unique<GroundForceIntegrator>(model.config.ground, kNumLegs)) {
  for (int j = 0; j < kNumJoints; ++j) segments_[j] = holdSegment(0.0, model.stand_q[j]);
}

void Simulation::segmentsTo(Interpolation kind, double duration, const std::array<double, kNumJoints>& q,
                            const std::array<double, kNumJoints>& qd) {
  const double t = time();
  for (int j = 0; j < kNumJoints; ++j) {
    double q0, v0;
    evaluate(segments_[j], t, q0, v0);
    segments_[j] = makeSegment(kind, t, duration, q0, v0, q[j], qd[j]);
  }
}

void Simulation::setTargets(const std::array<double, kNumJoints>& q, const std::array<double, kNumJoints>& qd) {
  segmentsTo(model_.config.joint_control.interpolation, model_.control_period_s, q, qd);
}

void Simulation::holdCommand() {
  const double t = time();
  for (int j = 0; j < kNumJoints; ++j) {
    double q0, v0;
    evaluate(segments_[j], t, q0, v0);
    segments_[j] = holdSegment(t, q0);
  }
}

void Simulation::rampToStand(double duration_s) {
  const std::array<double, kNumJoints> zero{};
  segmentsTo(Interpolation::ZeroVelocityCubic, duration_s, model_.stand_q, zero);
}

void Simulation::commanded(std::array<double, kNumJoints>& q, std::array<double, kNumJoints>& qd) const {
  for (int j = 0; j < kNumJoints; ++j) evaluate(segments_[j], time(), q[j], qd[j]);
}

void Simulation::groundStep(double h) {
  const GroundParams& g = model_.config.ground;
  switch (model_.ground_model) {
    case GroundModel::OdeSoftContact:
      world_->addSoftContacts(g.ky_n_per_m, g.by_n_s_per_m, h);
      return;
    case GroundModel::Explicit:
      problem_.num_feet = kNumLegs;
      for (int leg = 0; leg < kNumLegs; ++leg) world_->footState(leg, problem_.feet[leg]);
      explicitGroundForce(g, problem_, contacts_, result_);
      break;
    case GroundModel::Cvode: {
      problem_.num_feet = kNumLegs;
      bool any = false;
      for (int leg = 0; leg < kNumLegs; ++leg) {
        world_->footState(leg, problem_.feet[leg]);
        const FootPointState& s = problem_.feet[leg];
        any = any || contacts_[leg].anchored || s.p[2] + std::min(s.v[2], 0.0) * h < 0;
      }
      // The mobility is only needed when some foot can touch the ground. The
      // sub-model sees the step's other forces (gravity, joint torques) through
      // the feet's free acceleration, so the ground resists them inside the step.
      if (any) {
        const int64_t m0 = monotonicNs();
        world_->footMobility(tau_, problem_);
        mobility_ns_ = monotonicNs() - m0;
      } else {
        problem_.accel_ext.fill(0.0);
      }
      ground_->integrate(problem_, h, contacts_, result_);
      break;
    }
  }
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const double* f = &result_.mean_force[3 * leg];
    if (f[0] != 0 || f[1] != 0 || f[2] != 0) world_->addFootForce(leg, f);
  }
}

void Simulation::step() {
  const double h = model_.physics_dt_s;
  const int64_t t0 = monotonicNs();
  std::array<double, kNumJoints> q, qd;
  world_->jointState(q, qd);
  const double t = time();
  for (int j = 0; j < kNumJoints; ++j) {
    double qc, qdc;
    evaluate(segments_[j], t, qc, qdc);
    tau_[j] = pdTorque(model_.kp[j], model_.kd[j], model_.torque_limit_n_m, qc, qdc, q[j], qd[j]);
  }
  world_->addJointTorques(tau_);
  const int64_t t1 = monotonicNs();
  groundStep(h);
  const int64_t t2 = monotonicNs();
  world_->step(h);
  const int64_t t3 = monotonicNs();
  ++steps_;

  if (model_.ground_model == GroundModel::OdeSoftContact) {
    for (int leg = 0; leg < kNumLegs; ++leg) {
      world_->softContactForce(leg, &grf_[3 * leg]);
      loaded_[leg] = grf_[3 * leg + 2] > 0;
    }
  } else {
    grf_ = result_.mean_force;
    for (int leg = 0; leg < kNumLegs; ++leg) {
      loaded_[leg] = contacts_[leg].anchored && result_.end_force[3 * leg + 2] > 0;
    }
  }
  ++timing_.steps;
  timing_.control_ns += t1 - t0;
  timing_.ground_ns += t2 - t1;
  timing_.mobility_ns += mobility_ns_;
  mobility_ns_ = 0;
  timing_.ode_ns += t3 - t2;
}

void Simulation::advance(int n) {
  for (int i = 0; i < n; ++i) step();
}

void Simulation::snapshot(robot_state_t& out) const {
  out.t = time();
  BodyState b;
  world_->bodyState(b);
  for (int a = 0; a < 3; ++a) {
    out.body_pos[a] = b.pos[a];
    out.body_vel[a] = b.vel[a];
    out.body_omega[a] = b.omega[a];
  }
  for (int a = 0; a < 4; ++a) out.body_quat[a] = b.quat[a];
  std::array<double, kNumJoints> q, qd;
  world_->jointState(q, qd);
  for (int j = 0; j < kNumJoints; ++j) {
    out.q[j] = q[j];
    out.qd[j] = qd[j];
    out.tau[j] = tau_[j];
  }
  for (int leg = 0; leg < kNumLegs; ++leg) {
    FootPointState s;
    world_->footState(leg, s);
    for (int a = 0; a < 3; ++a) {
      out.foot_pos[leg][a] = s.p[a];
      out.grf[leg][a] = grf_[3 * leg + a];
    }
    out.contact[leg] = loaded_[leg];
  }
}

}  // namespace hexapod::sim
