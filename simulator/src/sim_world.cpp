#include "hexapod/sim/sim_world.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <mutex>

namespace hexapod::sim {

struct SimWorld::Dynamics {
  Eigen::LLT<Eigen::Matrix<double, 18, 18>> llt;
  Eigen::Matrix<double, 18, 19> Y;  // L^-1 [J^T, Q]
};

namespace {

void initOdeOnce() {
  static std::once_flag once;
  std::call_once(once, [] { dInitODE2(0); });
}

void setBox(dBodyID b, const BoxLink& link, bool along_z) {
  dMass m;
  // Links: width along x, thickness along y (the hinge axis), length along z.
  if (along_z) {
    dMassSetBoxTotal(&m, link.mass_kg, link.width_m, link.thickness_m, link.length_m);
  } else {
    dMassSetBoxTotal(&m, link.mass_kg, link.length_m, link.width_m, link.thickness_m);
  }
  dBodySetMass(b, &m);
}

// Rotation about the body's -y axis by angle a (positive: the link's tip forward).
void linkRotation(double a, dMatrix3 R) { dRFromAxisAndAngle(R, 0, -1, 0, a); }

}  // namespace

SimWorld::SimWorld(const SimModel& model, WorldOptions options)
    : model_(model), options_(options), dyn_(std::make_unique<Dynamics>()) {
  initOdeOnce();
  world_ = dWorldCreate();
  dWorldSetGravity(world_, 0, 0, -model.gravity_m_per_s2);
  contacts_ = dJointGroupCreate(0);
  quickstep_ = model.config.simulator.ode_stepper == "quickstep";
  const RobotParams& r = model.config.robot;

  body_ = dBodyCreate(world_);
  setBox(body_, r.body, false);
  // Built in the zero pose (every link straight down) so that ODE's hinge
  // angle 0 is the project's angle 0; then posed.
  const double z0 = model.body_start_z_m;
  dBodySetPosition(body_, 0, 0, z0);
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const auto& hb = model.hip_body_m[leg];
    const double hx = hb[0], hy = hb[1], hz = z0 + hb[2];
    thigh_[leg] = dBodyCreate(world_);
    setBox(thigh_[leg], r.thigh, true);
    dBodySetPosition(thigh_[leg], hx, hy, hz - 0.5 * r.thigh.length_m);
    shank_[leg] = dBodyCreate(world_);
    setBox(shank_[leg], r.shank, true);
    dBodySetPosition(shank_[leg], hx, hy, hz - r.thigh.length_m - 0.5 * r.shank.length_m);

    dJointID hip = dJointCreateHinge(world_, nullptr);
    dJointAttach(hip, thigh_[leg], body_);
    dJointSetHingeAnchor(hip, hx, hy, hz);
    dJointSetHingeAxis(hip, 0, -1, 0);
    dJointSetHingeParam(hip, dParamLoStop, r.hip_min_rad);
    dJointSetHingeParam(hip, dParamHiStop, r.hip_max_rad);
    dJointID knee = dJointCreateHinge(world_, nullptr);
    dJointAttach(knee, shank_[leg], thigh_[leg]);
    dJointSetHingeAnchor(knee, hx, hy, hz - r.thigh.length_m);
    dJointSetHingeAxis(knee, 0, -1, 0);
    dJointSetHingeParam(knee, dParamLoStop, r.knee_min_rad);
    dJointSetHingeParam(knee, dParamHiStop, r.knee_max_rad);
    hinge_[hipIndex(leg)] = hip;
    hinge_[kneeIndex(leg)] = knee;
  }
  if (options_.fixed_base) {
    fixed_ = dJointCreateFixed(world_, nullptr);
    dJointAttach(fixed_, body_, nullptr);
    dJointSetFixed(fixed_);
  }
  setPose(z0, model.stand_q);
}

SimWorld::~SimWorld() {
  dJointGroupDestroy(contacts_);
  dWorldDestroy(world_);
}

void SimWorld::setPose(double body_z, const std::array<double, kNumJoints>& q) {
  const RobotParams& r = model_.config.robot;
  dMatrix3 I;
  dRSetIdentity(I);
  dBodySetPosition(body_, 0, 0, body_z);
  dBodySetRotation(body_, I);
  dBodySetLinearVel(body_, 0, 0, 0);
  dBodySetAngularVel(body_, 0, 0, 0);
  if (fixed_) dJointSetFixed(fixed_);
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const auto& hb = model_.hip_body_m[leg];
    const double hip[3] = {hb[0], hb[1], body_z + hb[2]};
    const double a1 = q[hipIndex(leg)], a2 = q[hipIndex(leg)] + q[kneeIndex(leg)];
    dMatrix3 R1, R2;
    linkRotation(a1, R1);
    linkRotation(a2, R2);
    const double l1 = r.thigh.length_m, l2 = r.shank.length_m;
    // Link direction (from its top joint to its tip): (sin a, 0, -cos a).
    const double knee[3] = {hip[0] + l1 * std::sin(a1), hip[1], hip[2] - l1 * std::cos(a1)};
    dBodySetRotation(thigh_[leg], R1);
    dBodySetPosition(thigh_[leg], hip[0] + 0.5 * l1 * std::sin(a1), hip[1], hip[2] - 0.5 * l1 * std::cos(a1));
    dBodySetRotation(shank_[leg], R2);
    dBodySetPosition(shank_[leg], knee[0] + 0.5 * l2 * std::sin(a2), knee[1], knee[2] - 0.5 * l2 * std::cos(a2));
    for (dBodyID b : {thigh_[leg], shank_[leg]}) {
      dBodySetLinearVel(b, 0, 0, 0);
      dBodySetAngularVel(b, 0, 0, 0);
    }
  }
}

void SimWorld::jointState(std::array<double, kNumJoints>& q, std::array<double, kNumJoints>& qd) const {
  for (int j = 0; j < kNumJoints; ++j) {
    q[j] = dJointGetHingeAngle(hinge_[j]);
    qd[j] = dJointGetHingeAngleRate(hinge_[j]);
  }
}

void SimWorld::footState(int leg, FootPointState& s) const {
  const double tip = -0.5 * model_.config.robot.shank.length_m;
  dVector3 p, v;
  dBodyGetRelPointPos(shank_[leg], 0, 0, tip, p);
  dBodyGetRelPointVel(shank_[leg], 0, 0, tip, v);
  for (int a = 0; a < 3; ++a) {
    s.p[a] = p[a];
    s.v[a] = v[a];
  }
}

void SimWorld::bodyState(BodyState& s) const {
  const dReal* p = dBodyGetPosition(body_);
  const dReal* q = dBodyGetQuaternion(body_);
  const dReal* v = dBodyGetLinearVel(body_);
  const dReal* w = dBodyGetAngularVel(body_);
  for (int a = 0; a < 3; ++a) {
    s.pos[a] = p[a];
    s.vel[a] = v[a];
    s.omega[a] = w[a];
  }
  for (int a = 0; a < 4; ++a) s.quat[a] = q[a];
}

void SimWorld::addJointTorques(const std::array<double, kNumJoints>& tau) {
  for (int j = 0; j < kNumJoints; ++j) dJointAddHingeTorque(hinge_[j], tau[j]);
}

void SimWorld::addFootForce(int leg, const double f[3]) {
  FootPointState s;
  footState(leg, s);
  dBodyAddForceAtPos(shank_[leg], f[0], f[1], f[2], s.p[0], s.p[1], s.p[2]);
}

void SimWorld::addSoftContacts(double ky, double by, double h) {
  for (int leg = 0; leg < kNumLegs; ++leg) {
    soft_contact_[leg] = false;
    feedback_[leg] = dJointFeedback{};
    FootPointState s;
    footState(leg, s);
    if (s.p[2] >= 0) continue;
    dContact c{};
    c.surface.mode = dContactSoftERP | dContactSoftCFM;
    c.surface.mu = dInfinity;
    c.surface.soft_erp = h * ky / (h * ky + by);
    c.surface.soft_cfm = 1.0 / (h * ky + by);
    c.geom.pos[0] = s.p[0];
    c.geom.pos[1] = s.p[1];
    c.geom.pos[2] = s.p[2];
    c.geom.normal[2] = 1.0;
    c.geom.depth = -s.p[2];
    dJointID j = dJointCreateContact(world_, contacts_, &c);
    dJointAttach(j, shank_[leg], nullptr);
    dJointSetFeedback(j, &feedback_[leg]);
    soft_contact_[leg] = true;
  }
}

void SimWorld::footMobility(const std::array<double, kNumJoints>& tau, GroundProblem& problem) const {
  footMobility(tau, std::array<double, kNumJoints>{}, problem);
}

void SimWorld::footMobility(const std::array<double, kNumJoints>& tau, const std::array<double, kNumJoints>& damping_h,
                            GroundProblem& problem) const {
  // Generalised velocity: body linear (3), body angular (3), 12 joint rates.
  using Mat18 = Eigen::Matrix<double, 18, 18>;
  using Vec3 = Eigen::Vector3d;
  auto vec = [](const dReal* p) { return Vec3(p[0], p[1], p[2]); };
  auto skew = [](const Vec3& r) {
    Eigen::Matrix3d S;
    S << 0, -r.z(), r.y(), r.z(), 0, -r.x(), -r.y(), r.x(), 0;
    return S;
  };
  const Vec3 pb = vec(dBodyGetPosition(body_));
  Mat18 M = Mat18::Zero();
  // Generalised force of gravity and the joint torques.
  Eigen::Matrix<double, 18, 1> Q = Eigen::Matrix<double, 18, 1>::Zero();
  const Vec3 gravity(0, 0, -model_.gravity_m_per_s2);
  // Adds m Jv^T Jv + Jw^T I Jw for one body with the given chain of joints.
  auto addBody = [&](dBodyID b, const int* joints, int nj) {
    dMass m;
    dBodyGetMass(b, &m);
    const Vec3 c = vec(dBodyGetPosition(b));
    const dReal* R = dBodyGetRotation(b);  // 3x4 row-major
    Eigen::Matrix3d Rm;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) Rm(i, j) = R[4 * i + j];
    Eigen::Matrix3d Ib;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) Ib(i, j) = m.I[4 * i + j];
    const Eigen::Matrix3d Iw = Rm * Ib * Rm.transpose();
    // Compressed Jacobian over columns {0..5, joints}.
    Eigen::Matrix<double, 6, 8> J = Eigen::Matrix<double, 6, 8>::Zero();
    int cols[8] = {0, 1, 2, 3, 4, 5, 0, 0};
    J.block<3, 3>(0, 0).setIdentity();
    J.block<3, 3>(0, 3) = -skew(c - pb);
    J.block<3, 3>(3, 3).setIdentity();
    for (int k = 0; k < nj; ++k) {
      dVector3 a, o;
      dJointGetHingeAxis(hinge_[joints[k]], a);
      dJointGetHingeAnchor(hinge_[joints[k]], o);
      const Vec3 av(a[0], a[1], a[2]);
      J.block<3, 1>(0, 6 + k) = av.cross(c - Vec3(o[0], o[1], o[2]));
      J.block<3, 1>(3, 6 + k) = av;
      cols[6 + k] = 6 + joints[k];
    }
    Eigen::Matrix<double, 6, 6> W = Eigen::Matrix<double, 6, 6>::Zero();
    W.block<3, 3>(0, 0) = m.mass * Eigen::Matrix3d::Identity();
    W.block<3, 3>(3, 3) = Iw;
    const int n = 6 + nj;
    const Eigen::Matrix<double, 8, 8> B = J.transpose() * W * J;
    const Eigen::Matrix<double, 8, 1> Qg = J.topRows<3>().transpose() * (m.mass * gravity);
    for (int i = 0; i < n; ++i) {
      Q(cols[i]) += Qg(i);
      for (int j = 0; j < n; ++j) M(cols[i], cols[j]) += B(i, j);
    }
  };
  addBody(body_, nullptr, 0);
  Eigen::Matrix<double, 18, 18> JF = Eigen::Matrix<double, 18, 18>::Zero();
  const double tip = -0.5 * model_.config.robot.shank.length_m;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const int chain[2] = {hipIndex(leg), kneeIndex(leg)};
    addBody(thigh_[leg], chain, 1);
    addBody(shank_[leg], chain, 2);
    dVector3 f;
    dBodyGetRelPointPos(shank_[leg], 0, 0, tip, f);
    const Vec3 fv(f[0], f[1], f[2]);
    JF.block<3, 3>(3 * leg, 0).setIdentity();
    JF.block<3, 3>(3 * leg, 3) = -skew(fv - pb);
    for (int j : chain) {
      dVector3 a, o;
      dJointGetHingeAxis(hinge_[j], a);
      dJointGetHingeAnchor(hinge_[j], o);
      JF.block<3, 1>(3 * leg, 6 + j) = Vec3(a[0], a[1], a[2]).cross(fv - Vec3(o[0], o[1], o[2]));
    }
  }
  for (int j = 0; j < kNumJoints; ++j) Q(6 + j) += tau[j];  // tau . q-dot is the joint's power
  if (options_.fixed_base) {
    // The base does not move: only the joint block of M matters.
    JF.leftCols<6>().setZero();
    Q.head<6>().setZero();
    M.topRightCorner<6, 12>().setZero();
    M.bottomLeftCorner<12, 6>().setZero();
    M.topLeftCorner<6, 6>().setIdentity();
  }
  for (int j = 0; j < kNumJoints; ++j) M(6 + j, 6 + j) += damping_h[j];
  // M = L L^T: with Y = L^-1 [J^T, Q], the mobility J M^-1 J^T = Y1^T Y1 and
  // the free acceleration J M^-1 Q = Y1^T y2 (one triangular solve, one
  // symmetric product: half the work of solving with M and multiplying by J).
  Eigen::LLT<Mat18>& llt = dyn_->llt;
  llt.compute(M);
  Eigen::Matrix<double, 18, 19>& Y = dyn_->Y;
  Y.leftCols<18>() = JF.transpose();
  Y.col(18) = Q;
  llt.matrixL().solveInPlace(Y);
  const Eigen::Matrix<double, 18, 19> AX = Y.leftCols<18>().transpose().lazyProduct(Y);
  problem.num_feet = kNumLegs;
  for (int i = 0; i < 18; ++i) {
    for (int j = 0; j < 18; ++j) problem.A(i, j) = AX(i, j);
    problem.accel_ext[i] = AX(i, 18);  // free acceleration (velocity terms neglected)
  }
}

void SimWorld::jointAccelerations(const std::array<double, 3 * kMaxFeet>& foot_forces,
                                  std::array<double, kNumJoints>& qdd) const {
  // qdd = M'^-1 (Q + J^T F) = L^-T (L^-1 Q + (L^-1 J^T) F).
  Eigen::Matrix<double, 18, 1> r = dyn_->Y.col(18);
  r.noalias() += dyn_->Y.leftCols<18>() * Eigen::Map<const Eigen::Matrix<double, 18, 1>>(foot_forces.data());
  dyn_->llt.matrixU().solveInPlace(r);
  for (int j = 0; j < kNumJoints; ++j) qdd[j] = r(6 + j);
}

void SimWorld::setJointMotors(const std::array<double, kNumJoints>& v_target, const std::array<double, kNumJoints>& kd,
                              double fmax) {
  // ODE's constraint row with CFM: J v_new = c - CFM lambda (lambda a force),
  // so lambda = (v_target - qd_new) / CFM = kd (v_target - qd_new) with CFM = 1 / kd.
  motor_v_ = v_target;
  motor_kd_ = kd;
  motor_fmax_ = fmax;
  for (int j = 0; j < kNumJoints; ++j) {
    dJointSetHingeParam(hinge_[j], dParamVel, v_target[j]);
    dJointSetHingeParam(hinge_[j], dParamFMax, kd[j] > 0 ? fmax : 0.0);
    dJointSetHingeParam(hinge_[j], dParamCFM, kd[j] > 0 ? 1.0 / kd[j] : 1e-10);
  }
}

void SimWorld::motorTorques(std::array<double, kNumJoints>& tau) const {
  for (int j = 0; j < kNumJoints; ++j) {
    if (motor_kd_[j] > 0) {
      tau[j] = std::clamp(motor_kd_[j] * (motor_v_[j] - dJointGetHingeAngleRate(hinge_[j])), -motor_fmax_, motor_fmax_);
    }
  }
}

void SimWorld::softContactForce(int leg, double f[3]) const {
  for (int a = 0; a < 3; ++a) f[a] = soft_contact_[leg] ? feedback_[leg].f1[a] : 0.0;
}

void SimWorld::step(double h) {
  if (quickstep_) {
    dWorldQuickStep(world_, h);
  } else {
    dWorldStep(world_, h);
  }
  dJointGroupEmpty(contacts_);
}

}  // namespace hexapod::sim
