// What the ODE model of the robot is, and where its feet are, for the URDF's
// test (tests/python/test_urdf.py) to hold the generated URDF and MJCF against.
//
//   hexapod-robot-probe [--config FILE] < joint_vectors
//
// Builds the simulator's world (SimModel::fromConfig, SimWorld) and prints one
// JSON object:
//   - "bodies": each ODE body's mass, its inertia about its centre in its own
//     frame (dMass), and its position and rotation in the zero pose (every
//     joint 0, the body at body_start_z_m);
//   - "hinges": each hinge's anchor and axis in the zero pose, and its stops;
//   - "feet": for each joint vector on standard input (12 numbers a line, in
//     joint_targets_t order), the feet in the body frame by the project's
//     kinematics (hexapod::forwardKinematics, common/src/kinematics.cpp, at
//     SimModel's hip positions), and by ODE (SimWorld::setPose, footState)
//     relative to the body's centre.
// Numbers are printed with 17 significant digits (they read back exactly).
#include <ode/ode.h>

#include <array>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "hexapod/kinematics.hpp"
#include "hexapod/sim/sim_model.hpp"
#include "hexapod/sim/sim_world.hpp"

namespace {

void usage(FILE* to) {
  std::fprintf(to,
               "usage: hexapod-robot-probe [--config FILE] < joint_vectors\n"
               "Prints the ODE model's bodies and hinges, and the feet for each joint vector read from\n"
               "standard input (12 numbers a line), by the project's kinematics and by ODE, as JSON.\n");
}

void num(double x) { std::printf("%.17g", x); }

void vec(const double* v, int n) {
  std::printf("[");
  for (int i = 0; i < n; ++i) {
    if (i) std::printf(", ");
    num(v[i]);
  }
  std::printf("]");
}

void body(const char* name, dBodyID b, bool first) {
  dMass m;
  dBodyGetMass(b, &m);
  const dReal* p = dBodyGetPosition(b);
  const dReal* R = dBodyGetRotation(b);
  // ODE's 3x3 matrices are 3x4 row-major (a padding column).
  double I[9], Rm[9];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      I[3 * i + j] = m.I[4 * i + j];
      Rm[3 * i + j] = R[4 * i + j];
    }
  std::printf("%s    {\"name\": \"%s\", \"mass\": ", first ? "" : ",\n", name);
  num(m.mass);
  std::printf(", \"com_offset\": ");
  vec(m.c, 3);
  std::printf(", \"inertia\": ");
  vec(I, 9);
  std::printf(", \"pos\": ");
  vec(p, 3);
  std::printf(", \"rot\": ");
  vec(Rm, 9);
  std::printf("}");
}

}  // namespace

int main(int argc, char** argv) {
  using namespace hexapod;
  std::string config_path = defaultConfigPath();
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
      usage(stdout);
      return 0;
    }
    if (!std::strcmp(argv[i], "--config") && i + 1 < argc) {
      config_path = argv[++i];
      continue;
    }
    std::fprintf(stderr, "hexapod-robot-probe: unknown or incomplete option '%s'\n", argv[i]);
    usage(stderr);
    return 2;
  }
  std::vector<std::array<double, kNumJoints>> vectors;
  std::string line;
  while (std::getline(std::cin, line)) {
    std::istringstream in(line);
    std::array<double, kNumJoints> q{};
    int n = 0;
    while (n < kNumJoints && in >> q[n]) ++n;
    if (n == 0) continue;
    if (n != kNumJoints) {
      std::fprintf(stderr, "hexapod-robot-probe: a line of %d numbers, not %d: %s\n", n, kNumJoints, line.c_str());
      return 1;
    }
    vectors.push_back(q);
  }
  try {
    const Config config = loadConfig(config_path);
    const sim::SimModel model = sim::SimModel::fromConfig(config);
    sim::SimWorld world(model);
    const double z0 = model.body_start_z_m;
    world.setPose(z0, std::array<double, kNumJoints>{});

    std::printf("{\n  \"config\": \"%s\",\n  \"body_start_z_m\": ", config_path.c_str());
    num(z0);
    std::printf(",\n  \"total_mass_kg\": ");
    num(model.total_mass_kg);
    std::printf(",\n  \"bodies\": [\n");
    body("body", world.baseBody(), true);
    char name[32];
    for (int leg = 0; leg < kNumLegs; ++leg) {
      std::snprintf(name, sizeof name, "leg%d_thigh", leg + 1);
      body(name, world.thighBody(leg), false);
      std::snprintf(name, sizeof name, "leg%d_shank", leg + 1);
      body(name, world.shankBody(leg), false);
    }
    std::printf("\n  ],\n  \"hinges\": [\n");
    for (int j = 0; j < kNumJoints; ++j) {
      dVector3 a, o;
      dJointGetHingeAnchor(world.hingeJoint(j), o);
      dJointGetHingeAxis(world.hingeJoint(j), a);
      std::printf("%s    {\"name\": \"leg%d_%s\", \"index\": %d, \"anchor\": ", j ? ",\n" : "", j / 2 + 1,
                  j % 2 ? "knee" : "hip", j);
      vec(o, 3);
      std::printf(", \"axis\": ");
      vec(a, 3);
      std::printf(", \"lo\": ");
      num(dJointGetHingeParam(world.hingeJoint(j), dParamLoStop));
      std::printf(", \"hi\": ");
      num(dJointGetHingeParam(world.hingeJoint(j), dParamHiStop));
      std::printf("}");
    }
    std::printf("\n  ],\n  \"feet\": [\n");
    const LegGeometry geometry = LegGeometry::fromConfig(config.robot);
    for (std::size_t k = 0; k < vectors.size(); ++k) {
      const auto& q = vectors[k];
      double kin[3 * kNumLegs], ode[3 * kNumLegs];
      world.setPose(z0, q);
      for (int leg = 0; leg < kNumLegs; ++leg) {
        const FootPoint f = forwardKinematics(geometry, {q[hipIndex(leg)], q[kneeIndex(leg)]});
        const auto& hip = model.hip_body_m[leg];
        kin[3 * leg] = hip[0] + f.x;
        kin[3 * leg + 1] = hip[1];
        kin[3 * leg + 2] = hip[2] + f.z;
        sim::FootPointState s;
        world.footState(leg, s);
        ode[3 * leg] = s.p[0];
        ode[3 * leg + 1] = s.p[1];
        ode[3 * leg + 2] = s.p[2] - z0;
      }
      std::printf("%s    {\"q\": ", k ? ",\n" : "");
      vec(q.data(), kNumJoints);
      std::printf(", \"kinematics\": ");
      vec(kin, 3 * kNumLegs);
      std::printf(", \"ode\": ");
      vec(ode, 3 * kNumLegs);
      std::printf("}");
    }
    std::printf("\n  ]\n}\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hexapod-robot-probe: %s\n", e.what());
    return 1;
  }
  return 0;
}
