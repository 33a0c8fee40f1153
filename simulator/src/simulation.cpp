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
      ground_(std::make_unique<GroundForceIntegrator>(model.config.ground, kNumLegs, model.vector_kernels)) {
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

void Simulation::loadMobility() {
  problem_.num_feet = kNumLegs;
  for (int leg = 0; leg < kNumLegs; ++leg) world_->footState(leg, problem_.feet[leg]);
  const int64_t m0 = monotonicNs();
  world_->footMobility(tau_, pd_mass_, problem_);
  mobility_ns_ = monotonicNs() - m0;
}

void Simulation::toFootPlanes() {
  // Every step each foot meets the tangent plane under it, so that a foot
  // in contact across a riser or a crest follows the surface. Its tangential
  // spring's anchor is kept in the world (anchor_world_) and put in the
  // step's plane.
  const int n = problem_.num_feet;
  for (int i = 0; i < n; ++i) {
    const FootPointState& f = problem_.feet[i];
    foot_planes_[i] = model_.terrain.tangentPlane(f.p[0], f.p[1]);
    if (contacts_[i].anchored) {
      double local[3];
      foot_planes_[i].toLocal(anchor_world_[i].data(), local);
      contacts_[i].anchor[0] = local[0];
      contacts_[i].anchor[1] = local[1];
    }
  }
  GroundProblem& local = local_problem_;
  local.num_feet = n;
  for (int i = 0; i < n; ++i) {
    const TerrainPlane& plane = foot_planes_[i];
    plane.toLocal(problem_.feet[i].p, local.feet[i].p);
    plane.toLocalVector(problem_.feet[i].v, local.feet[i].v);
    plane.toLocalVector(&problem_.accel_ext[3 * i], &local.accel_ext[3 * i]);
  }
  // Block (i, j) of the mobility: R_i^T A_ij R_j, R = [t1 t2 n].
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      double AR[3][3];  // A_ij R_j
      const TerrainPlane& pj = foot_planes_[j];
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) {
          const std::array<double, 3>& col = b == 0 ? pj.t1 : b == 1 ? pj.t2 : pj.normal;
          AR[a][b] = problem_.A(3 * i + a, 3 * j) * col[0] + problem_.A(3 * i + a, 3 * j + 1) * col[1] +
                     problem_.A(3 * i + a, 3 * j + 2) * col[2];
        }
      }
      const TerrainPlane& pi = foot_planes_[i];
      for (int b = 0; b < 3; ++b) {
        const double column[3] = {AR[0][b], AR[1][b], AR[2][b]};
        double out[3];
        pi.toLocalVector(column, out);
        for (int a = 0; a < 3; ++a) local.A(3 * i + a, 3 * j + b) = out[a];
      }
    }
  }
}

void Simulation::fromFootPlanes() {
  for (int i = 0; i < problem_.num_feet; ++i) {
    const TerrainPlane& plane = foot_planes_[i];
    plane.toWorldVector(&local_result_.mean_force[3 * i], &result_.mean_force[3 * i]);
    plane.toWorldVector(&local_result_.end_force[3 * i], &result_.end_force[3 * i]);
    plane.toWorld(local_result_.end_state[i].p, result_.end_state[i].p);
    plane.toWorldVector(local_result_.end_state[i].v, result_.end_state[i].v);
    // Along the plane's normal, as ODE moves the foot by h v_end (the next
    // step's plane, under the foot again, is this one to first order).
    result_.height_offset_m[i] = local_result_.height_offset_m[i];
    if (contacts_[i].anchored) {
      const double local[3] = {contacts_[i].anchor[0], contacts_[i].anchor[1], 0.0};
      plane.toWorld(local, anchor_world_[i].data());
    }
  }
}

void Simulation::groundStep(double h) {
  const int64_t t0 = monotonicNs();
  groundForce(h);
  timing_.ground_ns += monotonicNs() - t0;
  timing_.mobility_ns += mobility_ns_;
  mobility_ns_ = 0;
}

void Simulation::groundForce(double h) {
  const GroundParams& g = model_.config.ground;
  switch (model_.ground_model) {
    case GroundModel::OdeSoftContact:
      world_->addSoftContacts(g.ky_n_per_m, g.by_n_s_per_m, h);
      return;
    case GroundModel::Explicit: {
      loadMobility();  // for the implicit PD
      if (model_.terrain.planar()) {
        explicitGroundForce(g, problem_, contacts_, result_);
      } else {
        toFootPlanes();
        explicitGroundForce(g, local_problem_, contacts_, local_result_);
        fromFootPlanes();
      }
      break;
    }
    case GroundModel::Cvode: {
      // The mobility and free acceleration with the implicit PD (M + pd_mass
      // on the joints' diagonal): the sub-model sees the step's other forces
      // (gravity, joint torques, the PD's implicit part) as ODE will, so the
      // ground resists them inside the step and both end the step with the
      // same foot velocities.
      loadMobility();
      if (model_.terrain.planar()) {
        ground_->integrate(problem_, h, contacts_, result_);
      } else {
        toFootPlanes();
        ground_->integrate(local_problem_, h, contacts_, local_result_);
        fromFootPlanes();
      }
      // ODE's step moves each foot by h v_end: the next step starts a foot
      // in contact where the ground model ended it (GroundResult::height_offset_m).
      for (int leg = 0; leg < kNumLegs; ++leg) contacts_[leg].height_offset_m = result_.height_offset_m[leg];
      break;
    }
  }
}

void Simulation::step() {
  const double h = model_.physics_dt_s;
  const double t = time();
  const int n = model_.contact_event_substeps;
  LinkContacts links;
  // A step with a touchdown or lift-off may be retaken. Before ODE's step only
  // the ground's side changes (the contacts and their world anchors, the
  // result, the integrator's state and counters; the torques are recomputed), so a retake restores
  // those and starts again from the same state: a run is as deterministic as
  // without the trial.
  const bool may_retake = n > 1 && model_.ground_model == GroundModel::Cvode;
  const GroundStats& stats = ground_->stats();
  const int64_t events = stats.touchdowns + stats.liftoffs;
  if (may_retake) {
    retake_.contacts = contacts_;
    retake_.anchor_world = anchor_world_;
    retake_.result = result_;
    ground_->saveState(retake_.ground);
  }
  jointTorques(t, h);
  groundStep(h);
  if (!may_retake || stats.touchdowns + stats.liftoffs == events) {
    finishStep(h, links);
  } else {
    contacts_ = retake_.contacts;
    anchor_world_ = retake_.anchor_world;
    result_ = retake_.result;
    ground_->restore(retake_.ground);
    ++timing_.retaken_steps;
    const double hs = h / n;
    std::array<double, 3 * kMaxFeet> impulse{};
    for (int i = 0; i < n; ++i) {
      jointTorques(t + i * hs, hs);
      groundStep(hs);
      LinkContacts sub;
      finishStep(hs, sub);
      for (int k = 0; k < 3 * kMaxFeet; ++k) impulse[k] += hs * result_.mean_force[k];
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
  std::array<double, kNumJoints> q, qd, qc, qdc;
  world_->jointState(q, qd);
  const double limit = model_.torque_limit_n_m;
  const bool implicit_spring = model_.implicit_pd_spring && model_.ground_model != GroundModel::OdeSoftContact;
  // The command at the step's end for the implicit spring (backward Euler:
  // the PD aims at where the segment is when the step ends), at its start for
  // the explicit one.
  const double t_cmd = implicit_spring ? t + h : t;
  for (int j = 0; j < kNumJoints; ++j) evaluate(segments_[j], t_cmd, qc[j], qdc[j]);
  // The joint gains, with a failed leg's: limp no torque, locked its angles held.
  std::array<double, kNumJoints> kp = model_.kp, kd = model_.kd;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    if (leg_failure_[leg] == LegFailure::None) continue;
    for (int j : {hipIndex(leg), kneeIndex(leg)}) {
      if (leg_failure_[leg] == LegFailure::Limp) {
        kp[j] = kd[j] = 0.0;
      } else {
        qc[j] = locked_q_[j];
        qdc[j] = 0.0;
      }
    }
  }
  if (model_.ground_model == GroundModel::OdeSoftContact) {
    // The contact force is inside ODE's step: ODE's hinge motor is the PD,
    // kd (v - qd_new) with v = qd_cmd + kp / kd (q_cmd - q).
    std::array<double, kNumJoints> v;
    for (int j = 0; j < kNumJoints; ++j) {
      v[j] = kd[j] > 0 ? qdc[j] + kp[j] / kd[j] * (qc[j] - q[j]) : 0.0;
      tau_[j] = kd[j] > 0 ? 0.0 : pdTorque(kp[j], 0.0, limit, qc[j], qdc[j], q[j], qd[j]);
    }
    world_->setJointMotors(v, kd, limit);
  } else {
    // The PD law kp (q_cmd - q_new) + kd (qd_cmd - qd_new) at the step's end,
    // with ODE's update qd_new = qd + h qdd, q_new = q + h qd_new:
    //   tau = tau0 - (h kd + h^2 kp) qdd,  tau0 = kp (q_cmd - q - h qd) + kd (qd_cmd - qd),
    // tau0 the PD at the step's end had the joint not accelerated. The qdd
    // term is a mass on the joint's diagonal (pd_mass_), which the mobility
    // and the joint accelerations include. The explicit spring (the damper
    // alone implicit): tau0 = kp (q_cmd - q) + kd (qd_cmd - qd), mass h kd.
    bool beyond = false;
    for (int j = 0; j < kNumJoints; ++j) {
      const double q_end = implicit_spring ? q[j] + h * qd[j] : q[j];
      tau_[j] = kp[j] * (qc[j] - q_end) + kd[j] * (qdc[j] - qd[j]);
      pd_mass_[j] = h * kd[j] + (implicit_spring ? h * h * kp[j] : 0.0);
      beyond = beyond || std::abs(tau_[j]) > limit;
    }
    if (beyond) {
      // Under the CVODE ground a joint is held at the limit (mass 0) only if
      // the PD's torque at the step's end is beyond it too: tau0 - pd_mass
      // qdd, qdd predicted under the last step's ground force. tau0 alone
      // ignores that the joint accelerates towards its command within the
      // step; held at the limit with no damper, a light, stiffly damped joint
      // swung from one limit to the other every step (kd 4 at 5 ms: every
      // gait chaotic). The explicit ground keeps the tau0 rule.
      const bool predict = model_.ground_model == GroundModel::Cvode;
      std::array<double, kNumJoints> qdd{};
      if (predict) {
        loadMobility();
        world_->jointAccelerations(result_.mean_force, qdd);
      }
      for (int j = 0; j < kNumJoints; ++j) {
        if (std::abs(tau_[j]) > limit && (!predict || std::abs(tau_[j] - pd_mass_[j] * qdd[j]) > limit)) {
          tau_[j] = std::clamp(tau_[j], -limit, limit);
          pd_mass_[j] = 0.0;
        }
      }
    }
  }
  timing_.control_ns += monotonicNs() - t0;
}

void Simulation::finishStep(double h, LinkContacts& links) {
  const double limit = model_.torque_limit_n_m;
  const int64_t t1 = monotonicNs();
  if (model_.ground_model != GroundModel::OdeSoftContact) {
    // The PD's torque at the step's end, from the joint accelerations under
    // the ground force just found: tau = tau0 - pd_mass qdd.
    std::array<double, kNumJoints> qdd;
    world_->jointAccelerations(result_.mean_force, qdd);
    for (int j = 0; j < kNumJoints; ++j) {
      if (pd_mass_[j] > 0) tau_[j] = std::clamp(tau_[j] - pd_mass_[j] * qdd[j], -limit, limit);
    }
    for (int leg = 0; leg < kNumLegs; ++leg) {
      const double* f = &result_.mean_force[3 * leg];
      if (f[0] != 0 || f[1] != 0 || f[2] != 0) world_->addFootForce(leg, f);
    }
  }
  world_->addJointTorques(tau_);
  const int64_t t2 = monotonicNs();
  timing_.ground_ns += t2 - t1;
  // The body and the links on the ground are ODE contacts inside its step
  // (the feet are not: their force is above, Table 2.2).
  links = world_->addLinkContacts(h);
  world_->step(h);
  const int64_t t3 = monotonicNs();
  falls_.body_lowest_z_m = std::min(falls_.body_lowest_z_m, world_->bodyLowestZ());

  if (model_.ground_model == GroundModel::OdeSoftContact) {
    for (int leg = 0; leg < kNumLegs; ++leg) {
      world_->softContactForce(leg, &grf_[3 * leg]);
      loaded_[leg] = grf_[3 * leg + 2] > 0;
    }
    world_->motorTorques(tau_);
  } else {
    grf_ = result_.mean_force;
    // Contact is the stance of the gait: touchdown to lift-off, the foot in
    // the ground and its tangential spring anchored. A lightly loaded foot in
    // the ground can carry no normal force for a few milliseconds (the
    // damper cancels the spring as it rises), which is still stance.
    for (int leg = 0; leg < kNumLegs; ++leg) {
      loaded_[leg] = contacts_[leg].anchored;
    }
  }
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
  out.contacts = contacts_;
  out.anchor_world = anchor_world_;
  out.segments = segments_;
  out.tau = tau_;
  out.grf = grf_;
  out.loaded = loaded_;
  out.ground_result = result_;
  ground_->saveState(out.ground);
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
  contacts_ = c.contacts;
  anchor_world_ = c.anchor_world;
  segments_ = c.segments;
  tau_ = c.tau;
  grf_ = c.grf;
  loaded_ = c.loaded;
  result_ = c.ground_result;
  ground_->restore(c.ground);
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
