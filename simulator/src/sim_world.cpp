#include "hexapod/sim/sim_world.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <mutex>

namespace hexapod::sim {

// M (18x18: base linear, base angular, the 12 joints) couples a leg's joints
// to another leg's only through the base, so each leg's 2x2 joint block
// M_ll = L L^T is eliminated on its own, leaving the base's 6x6 Schur
// complement S = M_bb - sum_l W_l^T W_l (W_l = L^-1 M_lb) to factor densely.
// That is M^-1 exactly, at a fraction of a dense 18x18 Cholesky, and the
// foot Jacobian's block sparsity (a foot moves with the base and its own leg
// only) carries through: foot i's Jacobian J_i = [Jb_i, G_i] condenses to
// E_i = Jb_i - H_i^T W_i on the base (H_i = L^-1 G_i^T), and
//   J M^-1 J^T = E S^-1 E^T + blockdiag(H_i^T H_i).
struct SimWorld::Dynamics {
  struct Leg {
    double l00, l10, l11;           // L, lower triangular
    double inv00, inv11;            // 1 / L's diagonal
    Eigen::Matrix<double, 2, 6> W;  // L^-1 M_lb
    Eigen::Matrix<double, 2, 3> H;  // L^-1 G^T
    Eigen::Vector2d y;              // L^-1 Q_l
    Eigen::Vector2d lowerSolve(Eigen::Vector2d v) const {  // L^-1 v
      v(0) *= inv00;
      v(1) = (v(1) - l10 * v(0)) * inv11;
      return v;
    }
    Eigen::Vector2d upperSolve(Eigen::Vector2d v) const {  // L^-T v
      v(1) *= inv11;
      v(0) = (v(0) - l10 * v(1)) * inv00;
      return v;
    }
  };
  std::array<Leg, kNumLegs> legs;
  Eigen::LLT<Eigen::Matrix<double, 6, 6>> base;  // S = Ls Ls^T
  Eigen::Matrix<double, 6, 3 * kNumLegs> Z;      // Ls^-1 E^T
  Eigen::Matrix<double, 6, 1> z;                 // Ls^-1 (Q_b - sum_l W_l^T y_l)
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
  using Vec3 = Eigen::Vector3d;
  using Mat3 = Eigen::Matrix3d;
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  auto vec = [](const dReal* p) { return Vec3(p[0], p[1], p[2]); };
  auto skew = [](const Vec3& r) {
    Mat3 S;
    S << 0, -r.z(), r.y(), r.z(), 0, -r.x(), -r.y(), r.x(), 0;
    return S;
  };
  const bool free_base = !options_.fixed_base;
  const Vec3 pb = vec(dBodyGetPosition(body_));
  const Vec3 gravity(0, 0, -model_.gravity_m_per_s2);
  // M_bb = [[m I, -S(sum m r)], [S(sum m r), sum I_w + m (|r|^2 I - r r^T)]]
  // over all 13 bodies (r from the base's origin), so only these three sums
  // are kept, not a 6x6 per body.
  double mass = 0;
  Vec3 moment = Vec3::Zero();
  Mat3 inertia = Mat3::Zero();
  struct Link {
    double m;
    Vec3 c, r;  // centre (world), and from the base
    Mat3 Iw;    // inertia about the centre, world axes
  };
  auto readBody = [&](dBodyID b) {
    dMass dm;
    dBodyGetMass(b, &dm);
    Link l;
    l.m = dm.mass;
    l.c = vec(dBodyGetPosition(b));
    l.r = l.c - pb;
    const Eigen::Map<const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>> R(dBodyGetRotation(b));
    const Eigen::Map<const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>> Ib(dm.I);
    l.Iw.noalias() = R.leftCols<3>() * Ib.leftCols<3>() * R.leftCols<3>().transpose();
    mass += l.m;
    moment += l.m * l.r;
    inertia += l.Iw + l.m * (l.r.squaredNorm() * Mat3::Identity() - l.r * l.r.transpose());
    return l;
  };
  readBody(body_);

  Dynamics& d = *dyn_;
  Mat6 schur_sum = Mat6::Zero();  // sum_l W_l^T W_l
  Vec6 r = Vec6::Zero();          // -sum_l W_l^T y_l, Q_b added below
  const double tip = -0.5 * model_.config.robot.shank.length_m;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const int hip = hipIndex(leg), knee = kneeIndex(leg);
    dVector3 av, ov, f;
    dJointGetHingeAxis(hinge_[hip], av);
    dJointGetHingeAnchor(hinge_[hip], ov);
    const Vec3 ah = vec(av), oh = vec(ov);
    dJointGetHingeAxis(hinge_[knee], av);
    dJointGetHingeAnchor(hinge_[knee], ov);
    const Vec3 ak = vec(av), ok = vec(ov);
    dBodyGetRelPointPos(shank_[leg], 0, 0, tip, f);
    const Vec3 fv = vec(f);
    const Link t = readBody(thigh_[leg]);
    const Link s = readBody(shank_[leg]);
    // Each link's Jacobian has only these joint columns (linear a x (c - o),
    // angular a), so M_ll and M_lb are a few dot products, not J^T W J.
    const Vec3 vth = ah.cross(t.c - oh), vsh = ah.cross(s.c - oh), vsk = ak.cross(s.c - ok);
    const Vec3 Ith = t.Iw * ah, Ish = s.Iw * ah, Isk = s.Iw * ak;
    const double m00 = t.m * vth.squaredNorm() + ah.dot(Ith) + s.m * vsh.squaredNorm() + ah.dot(Ish) + damping_h[hip];
    const double m10 = s.m * vsh.dot(vsk) + ak.dot(Ish);
    const double m11 = s.m * vsk.squaredNorm() + ak.dot(Isk) + damping_h[knee];
    // Joint rows of M's base coupling, linear then angular; its linear part
    // is also the joint's lever on gravity.
    Eigen::Matrix<double, 2, 6> Mlb;
    Mlb.block<1, 3>(0, 0) = (t.m * vth + s.m * vsh).transpose();
    Mlb.block<1, 3>(0, 3) = (t.m * t.r.cross(vth) + Ith + s.m * s.r.cross(vsh) + Ish).transpose();
    Mlb.block<1, 3>(1, 0) = (s.m * vsk).transpose();
    Mlb.block<1, 3>(1, 3) = (s.m * s.r.cross(vsk) + Isk).transpose();
    const Eigen::Vector2d Ql(Mlb.block<1, 3>(0, 0).dot(gravity) + tau[hip],
                             Mlb.block<1, 3>(1, 0).dot(gravity) + tau[knee]);  // tau . q-dot is the joint's power
    if (!free_base) Mlb.setZero();

    Dynamics::Leg& L = d.legs[leg];
    L.l00 = std::sqrt(m00);
    L.inv00 = 1.0 / L.l00;
    L.l10 = m10 * L.inv00;
    L.l11 = std::sqrt(m11 - L.l10 * L.l10);
    L.inv11 = 1.0 / L.l11;
    L.W.row(0) = Mlb.row(0) * L.inv00;
    L.W.row(1) = (Mlb.row(1) - L.l10 * L.W.row(0)) * L.inv11;
    Eigen::Matrix<double, 3, 2> G;  // the foot's joint columns
    G.col(0) = ah.cross(fv - oh);
    G.col(1) = ak.cross(fv - ok);
    L.H.row(0) = G.col(0).transpose() * L.inv00;
    L.H.row(1) = (G.col(1).transpose() - L.l10 * L.H.row(0)) * L.inv11;
    L.y = L.lowerSolve(Ql);
    schur_sum.noalias() += L.W.transpose() * L.W;
    r.noalias() -= L.W.transpose() * L.y;
    // E_i^T = Jb_i^T - W^T H with Jb_i = [I, -S(f - pb)].
    auto Et = d.Z.middleCols<3>(3 * leg);
    Et.noalias() = -L.W.transpose() * L.H;
    if (free_base) {
      Et.topRows<3>() += Mat3::Identity();
      Et.bottomRows<3>() += skew(fv - pb);
    }
  }
  Mat6 S;
  if (free_base) {
    S.topLeftCorner<3, 3>() = mass * Mat3::Identity();
    S.topRightCorner<3, 3>() = -skew(moment);
    S.bottomLeftCorner<3, 3>() = skew(moment);
    S.bottomRightCorner<3, 3>() = inertia;
    S -= schur_sum;
    r.head<3>() += mass * gravity;
    r.tail<3>() += moment.cross(gravity);
  } else {
    S.setIdentity();  // the welded base: W, E and r are all zero, so S only needs to be regular
  }
  d.base.compute(S);
  d.base.matrixL().solveInPlace(d.Z);
  d.z = d.base.matrixL().solve(r);

  // Only the upper triangle of Z^T Z is used, mirrored, so that A is exactly
  // symmetric whatever order the vectorised product sums in.
  const Eigen::Matrix<double, 3 * kNumLegs, 3 * kNumLegs> ZZ = d.Z.transpose().lazyProduct(d.Z);
  const Eigen::Matrix<double, 3 * kNumLegs, 1> a = d.Z.transpose() * d.z;
  problem.num_feet = kNumLegs;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const Dynamics::Leg& L = d.legs[leg];
    const Mat3 own = L.H.transpose() * L.H;
    const Vec3 own_a = L.H.transpose() * L.y;
    for (int u = 0; u < 3; ++u) {
      const int i = 3 * leg + u;
      problem.accel_ext[i] = a(i) + own_a(u);  // free acceleration (velocity terms neglected)
      for (int v = u; v < 3; ++v) {
        const int j = 3 * leg + v;
        problem.A(i, j) = problem.A(j, i) = ZZ(i, j) + own(u, v);
      }
      for (int j = 3 * leg + 3; j < 3 * kNumLegs; ++j) problem.A(i, j) = problem.A(j, i) = ZZ(i, j);
    }
  }
}

void SimWorld::jointAccelerations(const std::array<double, 3 * kMaxFeet>& foot_forces,
                                  std::array<double, kNumJoints>& qdd) const {
  // The base first, qdd_b = S^-1 (r + E^T F) = Ls^-T (z + Z F); then each leg
  // from its own block, qdd_l = M_ll^-1 (Q_l + G^T F_l - M_lb qdd_b)
  // = L^-T (y + H F_l - W qdd_b).
  const Dynamics& d = *dyn_;
  const Eigen::Map<const Eigen::Matrix<double, 3 * kMaxFeet, 1>> F(foot_forces.data());
  Eigen::Matrix<double, 6, 1> xb = d.z;
  xb.noalias() += d.Z * F;
  d.base.matrixU().solveInPlace(xb);
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const Dynamics::Leg& L = d.legs[leg];
    Eigen::Vector2d v = L.y;
    v.noalias() += L.H * F.segment<3>(3 * leg);
    v.noalias() -= L.W * xb;
    const Eigen::Vector2d x = L.upperSolve(v);
    qdd[hipIndex(leg)] = x(0);
    qdd[kneeIndex(leg)] = x(1);
  }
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
