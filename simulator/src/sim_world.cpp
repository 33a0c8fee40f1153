#include "hexapod/sim/sim_world.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross

#include <algorithm>
#include <cmath>
#include <limits>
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
//
// Every sum of products below is a plain loop in a fixed order, not an Eigen
// product or decomposition. Eigen's loops over blocks whose alignment is known
// only at run time (LLT's panels, the triangular solvers, products too large
// to unroll) peel scalar iterations up to the next packet boundary, and the
// peeled elements are summed without FMA while the vectorised ones use it. With
// AVX-512's 64-byte packets and this struct only 32-byte aligned, where the
// heap put it changed the last bit of the Cholesky factor, and a walking run
// diverged from there (issue 13; tests/simulator/test_determinism.cpp). Loops
// over scalars round the same wherever their data lives; Eigen stays for the
// 3-vector geometry, whose fixed-size expressions are unrolled with no
// run-time peeling.
struct SimWorld::Dynamics {
  struct Leg {
    double l00, l10, l11;  // L, lower triangular
    double inv00, inv11;   // 1 / L's diagonal
    double W[2][6];        // L^-1 M_lb
    double H[2][3];        // L^-1 G^T
    double y[2];           // L^-1 Q_l
  };
  std::array<Leg, kNumLegs> legs;
  double Ls[6][6];              // S = Ls Ls^T, lower triangle
  double Z[3 * kNumLegs][6];    // Ls^-1 E^T, one row per foot axis (a column of Ls^-1 E^T)
  double z[6];                  // Ls^-1 (Q_b - sum_l W_l^T y_l)
};

namespace {

// A contact point as the spring-damper ky, by over a step h (ODE's soft
// contact): ERP = h ky / (h ky + by), CFM = 1 / (h ky + by).
void setSpringDamper(dSurfaceParameters& surface, double ky, double by, double h) {
  surface.soft_erp = h * ky / (h * ky + by);
  surface.soft_cfm = 1.0 / (h * ky + by);
}

// S = L L^T in place (lower triangle), S symmetric positive definite.
void choleskyInPlace(double A[6][6]) {
  for (int j = 0; j < 6; ++j) {
    double d = A[j][j];
    for (int k = 0; k < j; ++k) d -= A[j][k] * A[j][k];
    A[j][j] = std::sqrt(d);
    const double inv = 1.0 / A[j][j];
    for (int i = j + 1; i < 6; ++i) {
      double v = A[i][j];
      for (int k = 0; k < j; ++k) v -= A[i][k] * A[j][k];
      A[i][j] = v * inv;
    }
  }
}

void lowerSolveInPlace(const double L[6][6], double b[6]) {  // L^-1 b
  for (int i = 0; i < 6; ++i) {
    double v = b[i];
    for (int k = 0; k < i; ++k) v -= L[i][k] * b[k];
    b[i] = v / L[i][i];
  }
}

void upperSolveInPlace(const double L[6][6], double b[6]) {  // L^-T b
  for (int i = 5; i >= 0; --i) {
    double v = b[i];
    for (int k = i + 1; k < 6; ++k) v -= L[k][i] * b[k];
    b[i] = v / L[i][i];
  }
}

double dot6(const double a[6], const double b[6]) {
  double s = 0;
  for (int k = 0; k < 6; ++k) s += a[k] * b[k];
  return s;
}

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
  dWorldSetGravity(world_, model.gravity[0], model.gravity[1], model.gravity[2]);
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
    dJointSetHingeParam(hip, dParamLoStop, model.q_min[hipIndex(leg)]);
    dJointSetHingeParam(hip, dParamHiStop, model.q_max[hipIndex(leg)]);
    dJointID knee = dJointCreateHinge(world_, nullptr);
    dJointAttach(knee, shank_[leg], thigh_[leg]);
    dJointSetHingeAnchor(knee, hx, hy, hz - r.thigh.length_m);
    dJointSetHingeAxis(knee, 0, -1, 0);
    dJointSetHingeParam(knee, dParamLoStop, model.q_min[kneeIndex(leg)]);
    dJointSetHingeParam(knee, dParamHiStop, model.q_max[kneeIndex(leg)]);
    hinge_[hipIndex(leg)] = hip;
    hinge_[kneeIndex(leg)] = knee;
  }
  link_boxes_[0] = {r.body.length_m, r.body.width_m, r.body.thickness_m, 0.0};
  const double margin = model.shank_contact_margin_m;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    link_boxes_[1 + leg] = {r.thigh.width_m, r.thigh.thickness_m, r.thigh.length_m, 0.0};
    link_boxes_[1 + kNumLegs + leg] = {r.shank.width_m, r.shank.thickness_m, r.shank.length_m - margin, 0.5 * margin};
  }
  if (model.link_collision) {
    // The collision boxes are the links' mass boxes, except that the shank's
    // stops shank_contact_margin_m short of the foot (cut from its foot end,
    // so the box is shifted towards the knee, +z in the link frame).
    plane_ = dCreatePlane(nullptr, 0, 0, 1, 0);
    for (int k = 0; k < static_cast<int>(link_geoms_.size()); ++k) {
      const LinkBox& x = link_boxes_[k];
      link_geoms_[k] = dCreateBox(nullptr, x.sx, x.sy, x.sz);
      dGeomSetBody(link_geoms_[k], linkBody(k));
      if (x.offset_z != 0) dGeomSetOffsetPosition(link_geoms_[k], 0, 0, x.offset_z);
    }
  }
  if (options_.fixed_base) {
    fixed_ = dJointCreateFixed(world_, nullptr);
    dJointAttach(fixed_, body_, nullptr);
    dJointSetFixed(fixed_);
  }
  setPose(z0, model.stand_q);
}

SimWorld::~SimWorld() {
  for (dGeomID g : link_geoms_) {
    if (g) dGeomDestroy(g);
  }
  if (plane_) dGeomDestroy(plane_);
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
    // The depth below the surface's tangent plane under the foot, along its
    // normal (on planar ground z and the z axis, exactly).
    double depth = -s.p[2];
    std::array<double, 3> normal = {0.0, 0.0, 1.0};
    if (!model_.terrain.planar()) {
      const TerrainPlane plane = model_.terrain.tangentPlane(s.p[0], s.p[1]);
      double local[3];
      plane.toLocal(s.p, local);
      depth = -local[2];
      normal = plane.normal;
    }
    if (depth <= 0) continue;
    dContact c{};
    c.surface.mode = dContactSoftERP | dContactSoftCFM;
    c.surface.mu = dInfinity;
    setSpringDamper(c.surface, ky, by, h);
    c.geom.pos[0] = s.p[0];
    c.geom.pos[1] = s.p[1];
    c.geom.pos[2] = s.p[2];
    for (int a = 0; a < 3; ++a) c.geom.normal[a] = normal[a];
    c.geom.depth = depth;
    dJointID j = dJointCreateContact(world_, contacts_, &c);
    dJointAttach(j, shank_[leg], nullptr);
    dJointSetFeedback(j, &feedback_[leg]);
    soft_contact_[leg] = true;
  }
}

bool SimWorld::jointOnStop(int joint) const {
  // ODE's limit row is active at the stop or past it; the stops are the
  // model's limits (the constructor sets them). The stop is one-sided: a
  // joint it holds moves off it as soon as it turns back, and the next step's
  // mobility frees it again.
  const double q = dJointGetHingeAngle(hinge_[joint]);
  return q <= model_.q_min[joint] || q >= model_.q_max[joint];
}

void SimWorld::footMobility(const std::array<double, kNumJoints>& tau, GroundProblem& problem) const {
  footMobility(tau, std::array<double, kNumJoints>{}, problem);
}

void SimWorld::footMobility(const std::array<double, kNumJoints>& tau, const std::array<double, kNumJoints>& pd_mass,
                            GroundProblem& problem) const {
  using Vec3 = Eigen::Vector3d;
  auto vec = [](const dReal* p) { return Vec3(p[0], p[1], p[2]); };
  const bool free_base = !options_.fixed_base;
  const Vec3 pb = vec(dBodyGetPosition(body_));
  const Vec3 gravity(model_.gravity[0], model_.gravity[1], model_.gravity[2]);
  // M_bb = [[m I, -S(sum m r)], [S(sum m r), sum I_w + m (|r|^2 I - r r^T)]]
  // over all 13 bodies (r from the base's origin), so only these three sums
  // are kept, not a 6x6 per body.
  double mass = 0;
  Vec3 moment = Vec3::Zero();
  double inertia[3][3] = {};
  struct Link {
    double m;
    Vec3 c, r;        // centre (world), and from the base
    double Iw[3][3];  // inertia about the centre, world axes
    Vec3 times(const Vec3& a) const {  // Iw a
      return Vec3(Iw[0][0] * a[0] + Iw[0][1] * a[1] + Iw[0][2] * a[2], Iw[1][0] * a[0] + Iw[1][1] * a[1] + Iw[1][2] * a[2],
                  Iw[2][0] * a[0] + Iw[2][1] * a[1] + Iw[2][2] * a[2]);
    }
  };
  auto readBody = [&](dBodyID b) {
    dMass dm;
    dBodyGetMass(b, &dm);
    Link l;
    l.m = dm.mass;
    l.c = vec(dBodyGetPosition(b));
    l.r = l.c - pb;
    // ODE's rotation and inertia are 3x4 row-major (a padding column).
    const dReal* R = dBodyGetRotation(b);
    double RI[3][3];  // R Ib
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) RI[i][j] = R[4 * i] * dm.I[j] + R[4 * i + 1] * dm.I[4 + j] + R[4 * i + 2] * dm.I[8 + j];
    const double r2 = l.r.squaredNorm();
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        l.Iw[i][j] = RI[i][0] * R[4 * j] + RI[i][1] * R[4 * j + 1] + RI[i][2] * R[4 * j + 2];  // R Ib R^T
        inertia[i][j] += l.Iw[i][j] + l.m * ((i == j ? r2 : 0.0) - l.r[i] * l.r[j]);
      }
    }
    mass += l.m;
    moment += l.m * l.r;
    return l;
  };
  readBody(body_);

  Dynamics& d = *dyn_;
  double S[6][6] = {};  // M_bb - sum_l W_l^T W_l; the sum first
  double r[6] = {};     // -sum_l W_l^T y_l, Q_b added below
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
    const Vec3 Ith = t.times(ah), Ish = s.times(ah), Isk = s.times(ak);
    double m00 = t.m * vth.squaredNorm() + ah.dot(Ith) + s.m * vsh.squaredNorm() + ah.dot(Ish) + pd_mass[hip];
    const double m10 = s.m * vsh.dot(vsk) + ak.dot(Ish);
    double m11 = s.m * vsk.squaredNorm() + ak.dot(Isk) + pd_mass[knee];
    if (jointOnStop(hip)) m00 *= 1.0 + kStopLockFactor;
    if (jointOnStop(knee)) m11 *= 1.0 + kStopLockFactor;
    // Joint rows of M's base coupling, linear then angular; its linear part
    // is also the joint's lever on gravity.
    const Vec3 hip_lin = t.m * vth + s.m * vsh, knee_lin = s.m * vsk;
    const Vec3 hip_ang = t.m * t.r.cross(vth) + Ith + s.m * s.r.cross(vsh) + Ish;
    const Vec3 knee_ang = s.m * s.r.cross(vsk) + Isk;
    double Mlb[2][6];
    for (int a = 0; a < 3; ++a) {
      Mlb[0][a] = free_base ? hip_lin[a] : 0.0;
      Mlb[0][3 + a] = free_base ? hip_ang[a] : 0.0;
      Mlb[1][a] = free_base ? knee_lin[a] : 0.0;
      Mlb[1][3 + a] = free_base ? knee_ang[a] : 0.0;
    }
    const double Ql[2] = {hip_lin.dot(gravity) + tau[hip],  // tau . q-dot is the joint's power
                          knee_lin.dot(gravity) + tau[knee]};

    Dynamics::Leg& L = d.legs[leg];
    L.l00 = std::sqrt(m00);
    L.inv00 = 1.0 / L.l00;
    L.l10 = m10 * L.inv00;
    L.l11 = std::sqrt(m11 - L.l10 * L.l10);
    L.inv11 = 1.0 / L.l11;
    const Vec3 g_hip = ah.cross(fv - oh), g_knee = ak.cross(fv - ok);  // the foot's joint columns G
    for (int c = 0; c < 6; ++c) {
      L.W[0][c] = Mlb[0][c] * L.inv00;
      L.W[1][c] = (Mlb[1][c] - L.l10 * L.W[0][c]) * L.inv11;
    }
    for (int a = 0; a < 3; ++a) {
      L.H[0][a] = g_hip[a] * L.inv00;
      L.H[1][a] = (g_knee[a] - L.l10 * L.H[0][a]) * L.inv11;
    }
    L.y[0] = Ql[0] * L.inv00;
    L.y[1] = (Ql[1] - L.l10 * L.y[0]) * L.inv11;
    for (int i = 0; i < 6; ++i) {
      for (int j = 0; j <= i; ++j) S[i][j] += L.W[0][i] * L.W[0][j] + L.W[1][i] * L.W[1][j];
      r[i] -= L.W[0][i] * L.y[0] + L.W[1][i] * L.y[1];
    }
    // E_i^T = Jb_i^T - W^T H with Jb_i = [I, -S(f - pb)]; row 3 leg + a of Z
    // holds column a of E_i^T until the solve below.
    const Vec3 lever = fv - pb;
    for (int a = 0; a < 3; ++a) {
      double* e = d.Z[3 * leg + a];
      for (int c = 0; c < 6; ++c) e[c] = -(L.W[0][c] * L.H[0][a] + L.W[1][c] * L.H[1][a]);
      if (free_base) {
        e[a] += 1.0;
        // column a of skew(lever): skew(l) e_a = l x e_a
        const Vec3 col = lever.cross(Vec3::Unit(a));
        for (int k = 0; k < 3; ++k) e[3 + k] += col[k];
      }
    }
  }
  if (free_base) {
    // S = M_bb - sum (lower triangle); skew(moment) fills the off-diagonal block.
    const double sk[3][3] = {{0, -moment.z(), moment.y()}, {moment.z(), 0, -moment.x()}, {-moment.y(), moment.x(), 0}};
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j <= i; ++j) d.Ls[i][j] = (i == j ? mass : 0.0) - S[i][j];
      for (int j = 0; j < 3; ++j) d.Ls[3 + i][j] = sk[i][j] - S[3 + i][j];
      for (int j = 0; j <= i; ++j) d.Ls[3 + i][3 + j] = inertia[i][j] - S[3 + i][3 + j];
    }
    const Vec3 gm = moment.cross(gravity);
    for (int a = 0; a < 3; ++a) {
      r[a] += mass * gravity[a];
      r[3 + a] += gm[a];
    }
  } else {
    // The welded base: W, E and r are all zero, so S only needs to be regular.
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j <= i; ++j) d.Ls[i][j] = i == j ? 1.0 : 0.0;
  }
  choleskyInPlace(d.Ls);
  for (auto& e : d.Z) lowerSolveInPlace(d.Ls, e);
  for (int i = 0; i < 6; ++i) d.z[i] = r[i];
  lowerSolveInPlace(d.Ls, d.z);

  // A = Z^T Z + blockdiag(H^T H), filled from its upper triangle so that it is
  // exactly symmetric.
  problem.num_feet = kNumLegs;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const Dynamics::Leg& L = d.legs[leg];
    for (int u = 0; u < 3; ++u) {
      const int i = 3 * leg + u;
      // free acceleration (velocity terms neglected)
      problem.accel_ext[i] = dot6(d.Z[i], d.z) + (L.H[0][u] * L.y[0] + L.H[1][u] * L.y[1]);
      for (int v = u; v < 3; ++v) {
        const int j = 3 * leg + v;
        problem.A(i, j) = problem.A(j, i) = dot6(d.Z[i], d.Z[j]) + (L.H[0][u] * L.H[0][v] + L.H[1][u] * L.H[1][v]);
      }
      for (int j = 3 * leg + 3; j < 3 * kNumLegs; ++j) problem.A(i, j) = problem.A(j, i) = dot6(d.Z[i], d.Z[j]);
    }
  }
}

void SimWorld::jointAccelerations(const std::array<double, 3 * kMaxFeet>& foot_forces,
                                  std::array<double, kNumJoints>& qdd) const {
  // The base first, qdd_b = S^-1 (r + E^T F) = Ls^-T (z + Z F); then each leg
  // from its own block, qdd_l = M_ll^-1 (Q_l + G^T F_l - M_lb qdd_b)
  // = L^-T (y + H F_l - W qdd_b).
  const Dynamics& d = *dyn_;
  double xb[6];
  for (int c = 0; c < 6; ++c) xb[c] = d.z[c];
  for (int i = 0; i < 3 * kNumLegs; ++i)
    for (int c = 0; c < 6; ++c) xb[c] += d.Z[i][c] * foot_forces[i];
  upperSolveInPlace(d.Ls, xb);
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const Dynamics::Leg& L = d.legs[leg];
    const double* F = &foot_forces[3 * leg];
    double v[2];
    for (int row = 0; row < 2; ++row) {
      v[row] = L.y[row] + (L.H[row][0] * F[0] + L.H[row][1] * F[1] + L.H[row][2] * F[2]);
      for (int c = 0; c < 6; ++c) v[row] -= L.W[row][c] * xb[c];
    }
    // L^-T v
    const double x1 = v[1] * L.inv11;
    const double x0 = (v[0] - L.l10 * x1) * L.inv00;
    qdd[hipIndex(leg)] = x0;
    qdd[kneeIndex(leg)] = x1;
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

LinkContacts SimWorld::addLinkContacts(double h) {
  LinkContacts n;
  if (!plane_) return n;
  dContact c{};
  // Coulomb friction, mu times the normal force (Approx1; without it ODE's mu
  // is a bound in N): the ground's mu, or 1 where the feet's is unbounded
  // (mu = 0, the thesis). The links never touch the ground in the thesis, and
  // an unbounded (rigid) friction at a link whipped along the ground by the
  // joints' 20 N m vaults the robot: at gait.period_s 0.8 it threw the body
  // 2 m up at 7 m/s; with mu 1 it crawls on its knees.
  c.surface.mode = dContactSoftERP | dContactSoftCFM | dContactApprox1;
  c.surface.mu = model_.link_contact_mu;
  setSpringDamper(c.surface, model_.config.ground.ky_n_per_m, model_.config.ground.by_n_s_per_m, h);
  const Terrain& terrain = model_.terrain;
  for (int k = 0; k < static_cast<int>(link_geoms_.size()); ++k) {
    // dCollide's own first test, without its dispatch and the geom's pose
    // update: while walking no box is down (1 nm of slack, so that rounding
    // in a different order never skips a box that ODE would find touching).
    if (terrain.planar()) {
      if (boxLowestZ(k) > 1e-9) continue;
    } else {
      // Steps and heightfields: the box against one plane for the surface
      // under it (docs/terrain.md). Steps: level, at the highest tread under
      // the box's corners and centre, so a box across an edge rests on it
      // (a riser's tangent plane would cut through the box). Heightfields,
      // smooth on the scale of a link: the tangent plane under its centre.
      const dGeomID g = link_geoms_[k];
      const dReal* c = dGeomGetPosition(g);
      const LinkBox& x = link_boxes_[k];
      if (terrain.params().kind == TerrainKind::Steps) {
        const dReal* R = dGeomGetRotation(g);
        double top = terrain.height(c[0], c[1]);
        for (int corner = 0; corner < 8; ++corner) {
          const double l[3] = {(corner & 1 ? 0.5 : -0.5) * x.sx, (corner & 2 ? 0.5 : -0.5) * x.sy,
                               (corner & 4 ? 0.5 : -0.5) * x.sz};
          top = std::max(top, terrain.height(c[0] + R[0] * l[0] + R[1] * l[1] + R[2] * l[2],
                                             c[1] + R[4] * l[0] + R[5] * l[1] + R[6] * l[2]));
        }
        if (boxLowestZ(k) > top + 1e-9) continue;
        dGeomPlaneSetParams(plane_, 0.0, 0.0, 1.0, top);
      } else {
        // The tangent plane rises at most |grad h| times the box's half
        // diagonal above the centre's height under any point of the box, so
        // a box above that misses it: one evaluation of the field (64
        // cosines) decides, instead of one per corner.
        double gx, gy;
        const double hc = terrain.heightAndGradient(c[0], c[1], gx, gy);
        const double reach = 0.5 * std::sqrt(x.sx * x.sx + x.sy * x.sy + x.sz * x.sz);
        if (boxLowestZ(k) > hc + reach * std::hypot(gx, gy) + 1e-9) continue;
        const TerrainPlane plane = TerrainPlane::through(c[0], c[1], hc, gx, gy);
        const std::array<double, 3>& n = plane.normal;
        dGeomPlaneSetParams(plane_, n[0], n[1], n[2],
                            n[0] * plane.origin[0] + n[1] * plane.origin[1] + n[2] * plane.origin[2]);
      }
    }
    dContactGeom found[4];
    // The body's box can lie on a face: its 4 vertices. A leg link turns about
    // its own axis only with the body (its hinge), so its deepest vertex is
    // enough; 4 each made dWorldStep's LCP 216 rows instead of 108 in a
    // collapse, and the step 8 times slower, for the same fall.
    const int count = dCollide(link_geoms_[k], plane_, k == 0 ? 4 : 1, found, sizeof(dContactGeom));
    for (int i = 0; i < count; ++i) {
      c.geom = found[i];
      dJointID j = dJointCreateContact(world_, contacts_, &c);
      dJointAttach(j, dGeomGetBody(found[i].g1), dGeomGetBody(found[i].g2));
    }
    (k == 0 ? n.body : k <= kNumLegs ? n.thigh : n.shank) += count;
  }
  return n;
}

double SimWorld::boxLowestZ(int k) const {
  // ODE's rotation is 3x4 row-major: its third row holds the world z of the
  // link's axes, along which the box has its sides (and its offset, along z).
  const dBodyID b = linkBody(k);
  const dReal* p = dBodyGetPosition(b);
  const dReal* R = dBodyGetRotation(b);
  const LinkBox& x = link_boxes_[k];
  return p[2] + R[10] * x.offset_z - 0.5 * (std::abs(R[8]) * x.sx + std::abs(R[9]) * x.sy + std::abs(R[10]) * x.sz);
}

double SimWorld::bodyLowestZ() const { return boxLowestZ(0); }

double SimWorld::collisionBoxLowestZ(int link) const {
  const dGeomID g = link_geoms_.at(static_cast<std::size_t>(link));
  if (!g) return std::numeric_limits<double>::infinity();
  dReal aabb[6];
  dGeomGetAABB(g, aabb);  // a box's AABB reaches down to its lowest vertex
  return aabb[4];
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
