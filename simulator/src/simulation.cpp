#include "hexapod/sim/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "hexapod/periodic_loop.hpp"

namespace hexapod::sim {

Simulation::Simulation(const SimModel& model, WorldOptions options)
    : model_(model),
      world_(std::make_unique<SimWorld>(model, options)),
      contact_(ContactModel::create(model)) {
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
  const int64_t t0 = monotonicNs();
  contact_->groundForce(*world_, tau_, pd_mass_, h);
  timing_.ground_ns += monotonicNs() - t0;
  timing_.mobility_ns += contact_->mobilityNs();
}

void Simulation::step() {
  const double h = model_.physics_dt_s;
  const double t = time();
  const int n = model_.contact_event_substeps;
  LinkContacts links;
  // A step with a touchdown or lift-off may be retaken. Before ODE's step only
  // the ground's side changes (the contact model's state: the contacts, their
  // world anchors, the last force, the integrator's state and counters; the
  // torques are recomputed), so a retake restores it and starts again from
  // the same state: a run is as deterministic as without the trial.
  const bool may_retake = n > 1 && contact_->locatesContactEvents();
  const int64_t events = contact_->contactEvents();
  if (may_retake) contact_->save(retake_);
  jointTorques(t, h);
  groundStep(h);
  if (!may_retake || contact_->contactEvents() == events) {
    finishStep(h, links);
  } else {
    contact_->restore(retake_);
    ++timing_.retaken_steps;
    const double hs = h / n;
    std::array<double, 3 * kMaxFeet> impulse{};
    for (int i = 0; i < n; ++i) {
      jointTorques(t + i * hs, hs);
      groundStep(hs);
      LinkContacts sub;
      finishStep(hs, sub);
      for (int k = 0; k < 3 * kMaxFeet; ++k) impulse[k] += hs * grf_[k];
      links.body = std::max(links.body, sub.body);
      links.thigh = std::max(links.thigh, sub.thigh);
      links.shank = std::max(links.shank, sub.shank);
    }
    // The step's ground force is its substeps' impulse over the step.
    for (int k = 0; k < 3 * kMaxFeet; ++k) grf_[k] = impulse[k] / h;
  }
  ++steps_;
  ++timing_.steps;
  link_contacts_ = links;
  if (links.total() > 0) {
    if (falls_.link_steps++ == 0) falls_.first_t_s = t;
    if (links.body > 0 && falls_.body_steps++ == 0) falls_.body_first_t_s = t;
    falls_.contact_points += links.total();
  }
}

void Simulation::jointTorques(double t, double h) {
  const int64_t t0 = monotonicNs();
  PdStep& pd = pd_step_;
  world_->jointState(pd.q, pd.qd);
  pd.limit = model_.torque_limit_n_m;
  // The command where the spring is taken (SimModel::pd_spring_theta): the
  // PD aims at where the segment is at that instant of the step.
  const double t_cmd = t + contact_->commandTimeFraction() * h;
  for (int j = 0; j < kNumJoints; ++j) evaluate(segments_[j], t_cmd, pd.q_cmd[j], pd.qd_cmd[j]);
  // The joint gains, with a failed leg's: limp no torque, locked its angles held.
  pd.kp = model_.kp;
  pd.kd = model_.kd;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    if (leg_failure_[leg] == LegFailure::None) continue;
    for (int j : {hipIndex(leg), kneeIndex(leg)}) {
      if (leg_failure_[leg] == LegFailure::Limp) {
        pd.kp[j] = pd.kd[j] = 0.0;
      } else {
        pd.q_cmd[j] = locked_q_[j];
        pd.qd_cmd[j] = 0.0;
      }
    }
  }
  contact_->jointTorques(*world_, pd, h, tau_, pd_mass_);
  timing_.control_ns += monotonicNs() - t0;
}

void Simulation::finishStep(double h, LinkContacts& links) {
  const int64_t t1 = monotonicNs();
  contact_->applyForces(*world_, pd_mass_, tau_);
  world_->addJointTorques(tau_);
  const int64_t t2 = monotonicNs();
  timing_.ground_ns += t2 - t1;
  // The body and the links on the ground are ODE contacts inside its step
  // (the feet are not, but in ode_soft_contact: their force is the contact
  // model's, Table 2.2).
  links = world_->addLinkContacts(h);
  world_->step(h);
  const int64_t t3 = monotonicNs();
  falls_.body_lowest_z_m = std::min(falls_.body_lowest_z_m, world_->bodyLowestZ());
  contact_->readStep(*world_, grf_, loaded_, tau_);
  timing_.ode_ns += t3 - t2;
}

void Simulation::setLegFailure(int leg, LegFailure failure) {
  if (leg < 0 || leg >= kNumLegs) throw std::invalid_argument("setLegFailure: leg " + std::to_string(leg) + " is not 0 to 5");
  if (failure == LegFailure::Locked && leg_failure_[leg] != LegFailure::Locked) {
    std::array<double, kNumJoints> q, qd;
    world_->jointState(q, qd);
    for (int j : {hipIndex(leg), kneeIndex(leg)}) locked_q_[j] = q[j];
  }
  leg_failure_[leg] = failure;
}

void Simulation::advance(int n) {
  for (int i = 0; i < n; ++i) step();
}

namespace {

dBodyID checkpointBody(const SimWorld& world, int k) {
  return k == 0 ? world.baseBody() : k <= kNumLegs ? world.thighBody(k - 1) : world.shankBody(k - 1 - kNumLegs);
}

}  // namespace

void Simulation::checkpoint(SimCheckpoint& out) const {
  out.steps = steps_;
  for (int k = 0; k < static_cast<int>(out.bodies.size()); ++k) {
    const dBodyID b = checkpointBody(*world_, k);
    BodyCheckpoint& c = out.bodies[k];
    std::copy_n(dBodyGetPosition(b), 3, c.pos);
    std::copy_n(dBodyGetQuaternion(b), 4, c.quat);
    std::copy_n(dBodyGetRotation(b), 12, c.rot);
    std::copy_n(dBodyGetLinearVel(b), 3, c.lvel);
    std::copy_n(dBodyGetAngularVel(b), 3, c.avel);
  }
  contact_->save(out.contact);
  out.segments = segments_;
  out.tau = tau_;
  out.grf = grf_;
  out.loaded = loaded_;
  out.falls = falls_;
  out.link_contacts = link_contacts_;
  out.leg_failure = leg_failure_;
  out.locked_q = locked_q_;
  out.ode_random_seed = dRandGetSeed();
}

void Simulation::restore(const SimCheckpoint& c) {
  steps_ = c.steps;
  for (int k = 0; k < static_cast<int>(c.bodies.size()); ++k) {
    const dBodyID b = checkpointBody(*world_, k);
    const BodyCheckpoint& s = c.bodies[k];
    // dBodySetQuaternion and dBodySetRotation renormalise (and derive the one
    // from the other), which can change the last bits of a state ODE's own
    // step left. The body's own arrays, which the getters point into, take
    // the bits as they were; dBodySetPosition then tells the body's geoms
    // that it moved (their poses are recomputed from these arrays when next
    // read).
    std::copy_n(s.quat, 4, const_cast<dReal*>(dBodyGetQuaternion(b)));
    std::copy_n(s.rot, 12, const_cast<dReal*>(dBodyGetRotation(b)));
    dBodySetPosition(b, s.pos[0], s.pos[1], s.pos[2]);
    dBodySetLinearVel(b, s.lvel[0], s.lvel[1], s.lvel[2]);
    dBodySetAngularVel(b, s.avel[0], s.avel[1], s.avel[2]);
  }
  contact_->restore(c.contact);
  segments_ = c.segments;
  tau_ = c.tau;
  grf_ = c.grf;
  loaded_ = c.loaded;
  falls_ = c.falls;
  link_contacts_ = c.link_contacts;
  leg_failure_ = c.leg_failure;
  locked_q_ = c.locked_q;
  if (model_.config.simulator.ode_stepper == "quickstep") dRandSetSeed(c.ode_random_seed);
}

void Simulation::snapshot(SimState& out) const {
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
