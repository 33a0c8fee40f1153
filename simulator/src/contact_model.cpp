#include "hexapod/sim/contact_model.hpp"

#include <algorithm>
#include <cmath>

#include "hexapod/periodic_loop.hpp"
#include "hexapod/sim/interpolation.hpp"

namespace hexapod::sim {

namespace {

// The ground force found before ODE's step, by the section 2.2 model over the
// feet's mobility (cvode, explicit): the PD as torques with the implicit
// damper's mass, which the mobility includes, and the force handed to ODE as
// a constant over the step (docs/simulator.md "The ground force").
class FootForceModel : public ContactModel {
 public:
  explicit FootForceModel(const SimModel& model) : ContactModel(model) {}

  double commandTimeFraction() const override { return model_.pd_spring_theta; }

  void jointTorques(SimWorld& world, const PdStep& pd, double h, std::array<double, kNumJoints>& tau,
                    std::array<double, kNumJoints>& pd_mass) override {
    // The PD law kp (q_cmd - q_theta) + kd (qd_cmd - qd_new): the damper at
    // the step's end, the spring theta h into it (theta = pd_spring_theta,
    // the command taken there too), with ODE's update qd_new = qd + h qdd and
    // q_theta = q + theta h qd_new:
    //   tau = tau0 - (h kd + theta h^2 kp) qdd,  tau0 = kp (q_cmd - q - theta h qd) + kd (qd_cmd - qd),
    // tau0 the PD had the joint not accelerated. The qdd term is a mass on
    // the joint's diagonal (pd_mass), which the mobility and the joint
    // accelerations include. Theta 0 (explicit) leaves the damper's h kd.
    const double theta = model_.pd_spring_theta;
    bool beyond = false;
    for (int j = 0; j < kNumJoints; ++j) {
      const double q_spring = pd.q[j] + theta * h * pd.qd[j];
      tau[j] = pd.kp[j] * (pd.q_cmd[j] - q_spring) + pd.kd[j] * (pd.qd_cmd[j] - pd.qd[j]);
      pd_mass[j] = h * pd.kd[j] + theta * h * h * pd.kp[j];
      beyond = beyond || std::abs(tau[j]) > pd.limit;
    }
    if (!beyond) return;
    // Under the CVODE ground a joint is held at the limit (mass 0) only if
    // the PD's torque at the step's end is beyond it too: tau0 - pd_mass
    // qdd, qdd predicted under the last step's ground force. tau0 alone
    // ignores that the joint accelerates towards its command within the
    // step; held at the limit with no damper, a light, stiffly damped joint
    // swung from one limit to the other every step (kd 4 at 5 ms: every
    // gait chaotic). The explicit ground keeps the tau0 rule.
    const bool predict = predictsTorqueLimit();
    std::array<double, kNumJoints> qdd{};
    if (predict) {
      loadMobility(world, tau, pd_mass);
      world.jointAccelerations(state_.result.mean_force, qdd);
    }
    for (int j = 0; j < kNumJoints; ++j) {
      if (std::abs(tau[j]) > pd.limit && (!predict || std::abs(tau[j] - pd_mass[j] * qdd[j]) > pd.limit)) {
        tau[j] = std::clamp(tau[j], -pd.limit, pd.limit);
        pd_mass[j] = 0.0;
      }
    }
  }

  void groundForce(SimWorld& world, const std::array<double, kNumJoints>& tau,
                   const std::array<double, kNumJoints>& pd_mass, double h) override {
    // The mobility and free acceleration with the implicit PD (M + pd_mass
    // on the joints' diagonal): the model sees the step's other forces
    // (gravity, joint torques, the PD's implicit part) as ODE will, so the
    // ground resists them inside the step and both end the step with the
    // same foot velocities.
    loadMobility(world, tau, pd_mass);
    if (model_.terrain.planar()) {
      solve(problem_, h, state_.result);
    } else {
      toFootPlanes();
      solve(local_problem_, h, local_result_);
      fromFootPlanes();
    }
  }

  void applyForces(SimWorld& world, const std::array<double, kNumJoints>& pd_mass,
                   std::array<double, kNumJoints>& tau) override {
    // The PD's torque at the step's end, from the joint accelerations under
    // the ground force just found: tau = tau0 - pd_mass qdd.
    const double limit = model_.torque_limit_n_m;
    std::array<double, kNumJoints> qdd;
    world.jointAccelerations(state_.result.mean_force, qdd);
    for (int j = 0; j < kNumJoints; ++j) {
      if (pd_mass[j] > 0) tau[j] = std::clamp(tau[j] - pd_mass[j] * qdd[j], -limit, limit);
    }
    for (int leg = 0; leg < kNumLegs; ++leg) {
      const double* f = &state_.result.mean_force[3 * leg];
      if (f[0] != 0 || f[1] != 0 || f[2] != 0) world.addFootForce(leg, f);
    }
  }

  void readStep(const SimWorld&, std::array<double, 3 * kMaxFeet>& grf, std::array<bool, kNumLegs>& loaded,
                std::array<double, kNumJoints>&) const override {
    grf = state_.result.mean_force;
    // Contact is the stance of the gait: touchdown to lift-off, the foot in
    // the ground and its tangential spring anchored. A lightly loaded foot in
    // the ground can carry no normal force for a few milliseconds (the
    // damper cancels the spring as it rises), which is still stance.
    for (int leg = 0; leg < kNumLegs; ++leg) loaded[leg] = state_.contacts[leg].anchored;
  }

 protected:
  // The section 2.2 force over h for `problem`, into `result` and state_.contacts.
  virtual void solve(const GroundProblem& problem, double h, GroundResult& result) = 0;
  virtual bool predictsTorqueLimit() const { return false; }

 private:
  // problem_'s feet and their mobility under tau and pd_mass (SimWorld::footMobility).
  void loadMobility(const SimWorld& world, const std::array<double, kNumJoints>& tau,
                    const std::array<double, kNumJoints>& pd_mass) {
    problem_.num_feet = kNumLegs;
    for (int leg = 0; leg < kNumLegs; ++leg) world.footState(leg, problem_.feet[leg]);
    const int64_t m0 = monotonicNs();
    world.footMobility(tau, pd_mass, problem_);
    mobility_ns_ = monotonicNs() - m0;
  }

  // Steps and heightfields: problem_ in each foot's tangent plane under it
  // (local_problem_). Every step each foot meets the plane under it, so that
  // a foot in contact across a riser or a crest follows the surface; its
  // tangential spring's anchor is kept in the world and put in the step's plane.
  void toFootPlanes() {
    const int n = problem_.num_feet;
    std::array<FootContact, kMaxFeet>& contacts = state_.contacts;
    for (int i = 0; i < n; ++i) {
      const FootPointState& f = problem_.feet[i];
      foot_planes_[i] = model_.terrain.tangentPlane(f.p[0], f.p[1]);
      if (contacts[i].anchored) {
        double local[3];
        foot_planes_[i].toLocal(state_.anchor_world[i].data(), local);
        contacts[i].anchor[0] = local[0];
        contacts[i].anchor[1] = local[1];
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

  // local_result_ back in the world's axes, and the anchors with it.
  void fromFootPlanes() {
    GroundResult& result = state_.result;
    for (int i = 0; i < problem_.num_feet; ++i) {
      const TerrainPlane& plane = foot_planes_[i];
      plane.toWorldVector(&local_result_.mean_force[3 * i], &result.mean_force[3 * i]);
      plane.toWorldVector(&local_result_.end_force[3 * i], &result.end_force[3 * i]);
      plane.toWorld(local_result_.end_state[i].p, result.end_state[i].p);
      plane.toWorldVector(local_result_.end_state[i].v, result.end_state[i].v);
      // Along the plane's normal, as ODE moves the foot by h v_end (the next
      // step's plane, under the foot again, is this one to first order).
      result.height_offset_m[i] = local_result_.height_offset_m[i];
      if (state_.contacts[i].anchored) {
        const double local[3] = {state_.contacts[i].anchor[0], state_.contacts[i].anchor[1], 0.0};
        plane.toWorld(local, state_.anchor_world[i].data());
      }
    }
  }

  GroundProblem problem_;
  std::array<TerrainPlane, kMaxFeet> foot_planes_{};  // this step's, recomputed before it
  GroundProblem local_problem_;
  GroundResult local_result_;
};

// ground.model cvode: CVODE, stiffly (ground_force.hpp).
class StiffGround final : public FootForceModel {
 public:
  explicit StiffGround(const SimModel& model)
      : FootForceModel(model),
        integrator_(std::make_unique<GroundForceIntegrator>(model.config.ground, kNumLegs, model.vector_kernels)) {}

  bool locatesContactEvents() const override { return true; }
  const GroundStats& stats() const override { return integrator_->stats(); }
  void save(ContactModelState& out) const override {
    FootForceModel::save(out);
    integrator_->saveState(out.integrator);
  }
  void restore(const ContactModelState& in) override {
    FootForceModel::restore(in);
    integrator_->restore(in.integrator);
  }

 protected:
  bool predictsTorqueLimit() const override { return true; }
  void solve(const GroundProblem& problem, double h, GroundResult& result) override {
    integrator_->integrate(problem, h, state_.contacts, result);
    // ODE's step moves each foot by h v_end: the next step starts a foot in
    // contact where the ground model ended it (GroundResult::height_offset_m).
    for (int leg = 0; leg < kNumLegs; ++leg) state_.contacts[leg].height_offset_m = result.height_offset_m[leg];
  }

 private:
  std::unique_ptr<GroundForceIntegrator> integrator_;
};

// ground.model explicit: the force at the step's start, held over the step.
class ExplicitGround final : public FootForceModel {
 public:
  explicit ExplicitGround(const SimModel& model) : FootForceModel(model) {}

 protected:
  void solve(const GroundProblem& problem, double, GroundResult& result) override {
    explicitGroundForce(model_.config.ground, problem, state_.contacts, result);
  }
};

// ground.model ode_soft_contact: ODE's soft contact at each foot below the
// surface (SimWorld::addSoftContacts), inside ODE's step.
class OdeSoftContact final : public ContactModel {
 public:
  explicit OdeSoftContact(const SimModel& model) : ContactModel(model) {}

  double commandTimeFraction() const override { return 0.0; }

  void jointTorques(SimWorld& world, const PdStep& pd, double, std::array<double, kNumJoints>& tau,
                    std::array<double, kNumJoints>&) override {
    // The contact force is inside ODE's step: ODE's hinge motor is the PD,
    // kd (v - qd_new) with v = qd_cmd + kp / kd (q_cmd - q).
    std::array<double, kNumJoints> v;
    for (int j = 0; j < kNumJoints; ++j) {
      v[j] = pd.kd[j] > 0 ? pd.qd_cmd[j] + pd.kp[j] / pd.kd[j] * (pd.q_cmd[j] - pd.q[j]) : 0.0;
      tau[j] = pd.kd[j] > 0 ? 0.0 : pdTorque(pd.kp[j], 0.0, pd.limit, pd.q_cmd[j], pd.qd_cmd[j], pd.q[j], pd.qd[j]);
    }
    world.setJointMotors(v, pd.kd, pd.limit);
  }

  void groundForce(SimWorld& world, const std::array<double, kNumJoints>&, const std::array<double, kNumJoints>&,
                   double h) override {
    const GroundParams& g = model_.config.ground;
    world.addSoftContacts(g.ky_n_per_m, g.by_n_s_per_m, h);
  }

  void applyForces(SimWorld&, const std::array<double, kNumJoints>&, std::array<double, kNumJoints>&) override {}

  void readStep(const SimWorld& world, std::array<double, 3 * kMaxFeet>& grf, std::array<bool, kNumLegs>& loaded,
                std::array<double, kNumJoints>& tau) const override {
    for (int leg = 0; leg < kNumLegs; ++leg) {
      world.softContactForce(leg, &grf[3 * leg]);
      loaded[leg] = grf[3 * leg + 2] > 0;
    }
    world.motorTorques(tau);
  }
};

}  // namespace

std::unique_ptr<ContactModel> ContactModel::create(const SimModel& model) {
  switch (model.ground_model) {
    case GroundModel::Explicit:
      return std::make_unique<ExplicitGround>(model);
    case GroundModel::OdeSoftContact:
      return std::make_unique<OdeSoftContact>(model);
    case GroundModel::Cvode:
      break;
  }
  return std::make_unique<StiffGround>(model);
}

}  // namespace hexapod::sim
