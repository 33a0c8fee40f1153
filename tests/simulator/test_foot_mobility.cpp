// The feet's mobility and free acceleration, and the joint accelerations that
// reuse its factorisation, against a plain dense computation read straight
// from ODE's state: the 18x18 mass matrix built body by body, J M^-1 J^T and
// M^-1 (Q + J^T F) by a dense Cholesky. SimWorld exploits the structure
// (no leg is coupled to another except through the base); the two must agree
// to rounding on randomly posed robots, free and with the base welded.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "hexapod/sim/sim_world.hpp"

namespace hexapod::sim {
namespace {

constexpr int kN = 6 + kNumJoints;  // base linear, base angular, the joints
using MatN = Eigen::Matrix<double, kN, kN>;
using VecN = Eigen::Matrix<double, kN, 1>;
using Vec3 = Eigen::Vector3d;

struct Reference {
  MatN A;     // J M^-1 J^T
  VecN a;     // J M^-1 Q
  VecN qdd;   // M^-1 (Q + J^T F), base then joints
};

Eigen::Matrix3d skew(const Vec3& r) {
  Eigen::Matrix3d S;
  S << 0, -r.z(), r.y(), r.z(), 0, -r.x(), -r.y(), r.x(), 0;
  return S;
}

Vec3 vec(const dReal* p) { return Vec3(p[0], p[1], p[2]); }

// Deliberately structure-blind: every body's full Jacobian over all 18
// coordinates, M = sum m Jv^T Jv + Jw^T I Jw.
Reference dense(const SimWorld& w, const SimModel& model, bool fixed_base, const std::array<double, kNumJoints>& tau,
                const std::array<double, kNumJoints>& damping_h, const std::array<double, 3 * kMaxFeet>& F) {
  const Vec3 pb = vec(dBodyGetPosition(w.baseBody()));
  const Vec3 g(model.gravity[0], model.gravity[1], model.gravity[2]);  // the model's, tilted on a slope
  MatN M = MatN::Zero();
  VecN Q = VecN::Zero();
  auto axisAnchor = [&](int j, Vec3& a, Vec3& o) {
    dVector3 av, ov;
    dJointGetHingeAxis(w.hingeJoint(j), av);
    dJointGetHingeAnchor(w.hingeJoint(j), ov);
    a = vec(av);
    o = vec(ov);
  };
  auto addBody = [&](dBodyID b, std::initializer_list<int> joints) {
    dMass m;
    dBodyGetMass(b, &m);
    const Vec3 c = vec(dBodyGetPosition(b));
    const dReal* R = dBodyGetRotation(b);
    Eigen::Matrix3d Rm, Ib;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        Rm(i, j) = R[4 * i + j];
        Ib(i, j) = m.I[4 * i + j];
      }
    const Eigen::Matrix3d Iw = Rm * Ib * Rm.transpose();
    Eigen::Matrix<double, 3, kN> Jv = Eigen::Matrix<double, 3, kN>::Zero();
    Eigen::Matrix<double, 3, kN> Jw = Eigen::Matrix<double, 3, kN>::Zero();
    Jv.leftCols<3>().setIdentity();
    Jv.middleCols<3>(3) = -skew(c - pb);
    Jw.middleCols<3>(3).setIdentity();
    for (int j : joints) {
      Vec3 a, o;
      axisAnchor(j, a, o);
      Jv.col(6 + j) = a.cross(c - o);
      Jw.col(6 + j) = a;
    }
    M += m.mass * Jv.transpose() * Jv + Jw.transpose() * Iw * Jw;
    Q += Jv.transpose() * (m.mass * g);
  };
  MatN J = MatN::Zero();
  addBody(w.baseBody(), {});
  const double tip = -0.5 * model.config.robot.shank.length_m;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    addBody(w.thighBody(leg), {hipIndex(leg)});
    addBody(w.shankBody(leg), {hipIndex(leg), kneeIndex(leg)});
    dVector3 fv;
    dBodyGetRelPointPos(w.shankBody(leg), 0, 0, tip, fv);
    const Vec3 f = vec(fv);
    J.block<3, 3>(3 * leg, 0).setIdentity();
    J.block<3, 3>(3 * leg, 3) = -skew(f - pb);
    for (int j : {hipIndex(leg), kneeIndex(leg)}) {
      Vec3 a, o;
      axisAnchor(j, a, o);
      J.block<3, 1>(3 * leg, 6 + j) = a.cross(f - o);
    }
  }
  for (int j = 0; j < kNumJoints; ++j) Q(6 + j) += tau[j];
  if (fixed_base) {
    J.leftCols<6>().setZero();
    Q.head<6>().setZero();
    M.topRightCorner<6, kNumJoints>().setZero();
    M.bottomLeftCorner<kNumJoints, 6>().setZero();
    M.topLeftCorner<6, 6>().setIdentity();
  }
  for (int j = 0; j < kNumJoints; ++j) M(6 + j, 6 + j) += damping_h[j];
  // The same model: a joint on its stop is locked by its diagonal (SimWorld::footMobility).
  for (int j = 0; j < kNumJoints; ++j)
    if (w.jointOnStop(j)) M(6 + j, 6 + j) *= 1.0 + SimWorld::kStopLockFactor;
  const Eigen::LLT<MatN> llt(M);
  const MatN MiJt = llt.solve(J.transpose());
  Reference r;
  r.A = J * MiJt;
  r.a = J * llt.solve(Q);
  r.qdd = llt.solve(Q + J.transpose() * Eigen::Map<const VecN>(F.data()));
  return r;
}

// Joints anywhere within their stops, the whole robot then turned and moved
// rigidly to a random place (free base only), and a few steps under random
// torques so that the hinges are as ODE leaves them, not exactly as posed.
void randomPose(SimWorld& w, const SimModel& model, bool fixed_base, std::mt19937& rng) {
  const RobotParams& r = model.config.robot;
  std::array<double, kNumJoints> q;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    q[hipIndex(leg)] = std::uniform_real_distribution<double>(r.hip_min_rad, r.hip_max_rad)(rng);
    q[kneeIndex(leg)] = std::uniform_real_distribution<double>(r.knee_min_rad, r.knee_max_rad)(rng);
  }
  w.setPose(0.5, q);
  if (!fixed_base) {
    std::normal_distribution<double> n01;
    const Eigen::Quaterniond turn = Eigen::Quaterniond(n01(rng), n01(rng), n01(rng), n01(rng)).normalized();
    const Eigen::Matrix3d Rt = turn.toRotationMatrix();
    const Vec3 shift(n01(rng), n01(rng), n01(rng));
    std::vector<dBodyID> bodies{w.baseBody()};
    for (int leg = 0; leg < kNumLegs; ++leg) {
      bodies.push_back(w.thighBody(leg));
      bodies.push_back(w.shankBody(leg));
    }
    for (dBodyID b : bodies) {
      const Vec3 p = Rt * vec(dBodyGetPosition(b)) + shift;
      const dReal* R = dBodyGetRotation(b);
      Eigen::Matrix3d Rb;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) Rb(i, j) = R[4 * i + j];
      const Eigen::Matrix3d Rn = Rt * Rb;
      dMatrix3 Rd{};
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) Rd[4 * i + j] = Rn(i, j);
      dBodySetPosition(b, p.x(), p.y(), p.z());
      dBodySetRotation(b, Rd);
    }
  }
  std::uniform_real_distribution<double> torque(-2.0, 2.0);
  for (int s = 0; s < 3; ++s) {
    std::array<double, kNumJoints> tau;
    for (double& t : tau) t = torque(rng);
    w.addJointTorques(tau);
    w.step(0.002);
  }
}

void checkAgainstDense(bool fixed_base) {
  const SimModel model = SimModel::fromConfig(loadConfig(defaultConfigPath()));
  WorldOptions opt;
  opt.fixed_base = fixed_base;
  SimWorld w(model, opt);
  std::mt19937 rng(fixed_base ? 7 : 11);
  std::uniform_real_distribution<double> torque(-5.0, 5.0), force(-80.0, 80.0);
  const double damping_max = model.physics_dt_s * 2.5;  // h kd at the configured gains
  // Rounding only: both factor the same well-conditioned M (A itself is
  // rank-deficient, but neither inverts it), so they agree to a small multiple
  // of eps times the largest entry; a structural mistake shows at 1e-3 or worse.
  constexpr double kRel = 1e-11;
  double worst = 0;
  for (int trial = 0; trial < 40; ++trial) {
    if (trial == 0) {
      w.setPose(model.body_start_z_m, model.stand_q);  // level and symmetric, as the simulation starts
    } else {
      randomPose(w, model, fixed_base, rng);
    }
    std::array<double, kNumJoints> tau, damping_h;
    std::array<double, 3 * kMaxFeet> F;
    for (double& t : tau) t = torque(rng);
    for (int j = 0; j < kNumJoints; ++j) {
      // Some joints saturated (no damper), as the simulation's PD leaves them.
      damping_h[j] = (trial + j) % 5 == 0 ? 0.0 : std::uniform_real_distribution<double>(0, damping_max)(rng);
    }
    for (double& f : F) f = force(rng);
    const Reference ref = dense(w, model, fixed_base, tau, damping_h, F);

    GroundProblem p;
    w.footMobility(tau, damping_h, p);
    std::array<double, kNumJoints> qdd;
    w.jointAccelerations(F, qdd);

    ASSERT_EQ(p.num_feet, kNumLegs);
    const double sA = ref.A.cwiseAbs().maxCoeff(), sa = ref.a.cwiseAbs().maxCoeff();
    const double sq = ref.qdd.tail<kNumJoints>().cwiseAbs().maxCoeff();
    for (int i = 0; i < kN; ++i) {
      for (int j = 0; j < kN; ++j) {
        EXPECT_NEAR(p.A(i, j), ref.A(i, j), kRel * sA) << "trial " << trial << " A(" << i << ", " << j << ")";
        EXPECT_EQ(p.A(i, j), p.A(j, i)) << "the mobility is symmetric by construction";
        worst = std::max(worst, std::abs(p.A(i, j) - ref.A(i, j)) / sA);
      }
      EXPECT_NEAR(p.accel_ext[i], ref.a(i), kRel * sa) << "trial " << trial << " a(" << i << ")";
      worst = std::max(worst, std::abs(p.accel_ext[i] - ref.a(i)) / sa);
    }
    for (int j = 0; j < kNumJoints; ++j) {
      EXPECT_NEAR(qdd[j], ref.qdd(6 + j), kRel * sq) << "trial " << trial << " qdd(" << j << ")";
      worst = std::max(worst, std::abs(qdd[j] - ref.qdd(6 + j)) / sq);
    }
    if (fixed_base) {
      // The welded base: no foot moves another's.
      for (int i = 0; i < kN; ++i) {
        for (int j = 0; j < kN; ++j) {
          if (i / 3 != j / 3) {
            EXPECT_EQ(p.A(i, j), 0.0);
          }
        }
      }
    }
    // The one-argument form is the undamped one.
    GroundProblem p0;
    w.footMobility(tau, p0);
    const Reference ref0 = dense(w, model, fixed_base, tau, {}, F);
    for (int i = 0; i < kN; ++i) EXPECT_NEAR(p0.A(i, i), ref0.A(i, i), kRel * ref0.A.cwiseAbs().maxCoeff());
  }
  ::testing::Test::RecordProperty("worst_relative_difference", std::to_string(worst));
  std::printf("worst difference relative to the largest entry: %.3g\n", worst);
}

TEST(FootMobility, MatchesTheDenseComputationOnAFreeRobot) { checkAgainstDense(false); }

TEST(FootMobility, MatchesTheDenseComputationWithTheBaseWelded) { checkAgainstDense(true); }

// The lock against ODE itself: a foot pushed so that its leg's hip presses on
// its stop moves, over a short step, as the mobility says, which leaves the
// hip out; the free tree's mobility would have the hip swing on.
TEST(FootMobility, AJointPressedOnItsStopLendsTheFootNoneOfItsMobility) {
  const SimModel model = SimModel::fromConfig(loadConfig(defaultConfigPath()));
  WorldOptions opt;
  opt.fixed_base = true;
  SimWorld w(model, opt);
  constexpr int kLeg = 0;
  const int hip = hipIndex(kLeg), knee = kneeIndex(kLeg);
  std::array<double, kNumJoints> q = model.stand_q;
  q[hip] = model.config.robot.hip_max_rad + 1e-9;  // on it after the pose's rounding; ODE's correction of 1e-9 rad is nothing
  w.setPose(0.5, q);
  ASSERT_TRUE(w.jointOnStop(hip));
  ASSERT_FALSE(w.jointOnStop(knee));
  // 40 N at the foot along its path as the hip turns further on (about 8 N m
  // into the stop, against the leg's weight's 1 N m the other way).
  dVector3 av, ov;
  dJointGetHingeAxis(w.hingeJoint(hip), av);
  dJointGetHingeAnchor(w.hingeJoint(hip), ov);
  FootPointState before;
  w.footState(kLeg, before);
  const Vec3 onward = vec(av).cross(vec(before.p) - vec(ov)).normalized();
  std::array<double, 3 * kMaxFeet> F{};
  for (int a = 0; a < 3; ++a) F[3 * kLeg + a] = 40.0 * onward[a];

  GroundProblem p;
  w.footMobility(std::array<double, kNumJoints>{}, p);
  Vec3 predicted;
  for (int a = 0; a < 3; ++a) {
    const int i = 3 * kLeg + a;
    predicted[a] = p.accel_ext[i];
    for (int b = 0; b < 3; ++b) predicted[a] += p.A(i, 3 * kLeg + b) * F[3 * kLeg + b];
  }
  // The free tree's mobility (the hip not held, kStopLockFactor 0) predicts
  // (184.5, 0, 38.3) m/s^2 here against ODE's (188.9, 0, 21.4): 17 m/s^2 off,
  // against a bound of 3.8.
  const double h = 1e-4;
  w.addFootForce(kLeg, &F[3 * kLeg]);
  w.step(h);
  FootPointState after;
  w.footState(kLeg, after);
  const Vec3 measured = (vec(after.v) - vec(before.v)) / h;
  std::printf("foot acceleration: ODE %.3f %.3f %.3f m/s^2, the mobility %.3f %.3f %.3f; along the hip's path "
              "%.4f against %.4f\n",
              measured.x(), measured.y(), measured.z(), predicted.x(), predicted.y(), predicted.z(),
              measured.dot(onward), predicted.dot(onward));
  EXPECT_LT((measured - predicted).norm(), 0.02 * predicted.norm());
  EXPECT_TRUE(w.jointOnStop(hip)) << "ODE held the hip on its stop";
}

}  // namespace
}  // namespace hexapod::sim
