#include "hexapod/motion/gait_library.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <utility>
#include <vector>

#include "hexapod/motion/locomotion_controller.hpp"

#include "test_support.hpp"

namespace hexapod::motion::test {
namespace {

std::string tempPath(const std::string& name) {
  return ::testing::TempDir() + "motion_" + name + "_" + std::to_string(::getpid());
}

std::string readAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void writeAll(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

std::string loadError(const std::string& path, const Config& config) {
  try {
    GaitLibrary::load(path, config);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

// How fast training is belongs to the benchmark (BM_TrainGaitLibrary, goal
// <= 50 ms, in docs/benchmarks.md); a timed assertion here would flake on a
// loaded machine or under the sanitizers.
TEST(GaitLibrary, TrainsAllThreeGaits) {
  const auto start = std::chrono::steady_clock::now();
  const GaitLibrary library = GaitLibrary::train(defaultConfig());
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "[ training the three gaits took " << seconds * 1e3 << " ms ]\n";
  for (Gait g : kWalkingGaits) EXPECT_EQ(library.dmps(g).gait, g);
}

TEST(GaitLibrary, SaveThenLoadGivesIdenticalForcingTerms) {
  const std::string path = tempPath("roundtrip");
  defaultLibrary().save(path);
  const GaitLibrary back = GaitLibrary::load(path, defaultConfig());
  for (Gait g : kWalkingGaits) {
    for (WalkDirection d : {WalkDirection::Forward, WalkDirection::Backward}) {
      for (int j : {kHip, kKnee}) {
        const RhythmicDmp& a = defaultLibrary().dmps(g).joint(j, d);
        const RhythmicDmp& b = back.dmps(g).joint(j, d);
        EXPECT_EQ(a.goal(), b.goal());
        EXPECT_EQ(a.tauDemo(), b.tauDemo());
        for (double p = 0; p < kTwoPi; p += 0.05) EXPECT_EQ(a.forcing(p), b.forcing(p));
      }
    }
  }
  std::remove(path.c_str());
}

// The lines between the header and the first gait: "config.path value".
std::vector<std::pair<std::string, std::string>> recordedInputs(const std::string& library_text) {
  std::vector<std::pair<std::string, std::string>> inputs;
  std::istringstream lines(library_text);
  std::string line;
  std::getline(lines, line);  // the header
  while (std::getline(lines, line) && line.rfind("gait ", 0) != 0) {
    if (line.empty() || line[0] == '#') continue;
    const auto space = line.find(' ');
    inputs.emplace_back(line.substr(0, space), line.substr(space + 1));
  }
  return inputs;
}

std::string savedText(const GaitLibrary& library, const std::string& name) {
  const std::string path = tempPath(name);
  library.save(path);
  const std::string text = readAll(path);
  std::remove(path.c_str());
  return text;
}

// The case: a library trained for one ground or one mass, loaded
// against a config with another. Each is trained for real (not an edited
// file), and the message names the config path with both values.
TEST(GaitLibrary, ALibraryTrainedWithAnotherKyOrBodyMassIsRefusedNamingTheField) {
  struct Case {
    const char* expected;  // in the message
    void (*change)(Config&);
  };
  const Case cases[] = {
      {"ground.ky_n_per_m: library 1955, config 3910", [](Config& c) { c.ground.ky_n_per_m = 1955; }},
      {"robot.body.mass_kg: library 3, config 2", [](Config& c) { c.robot.body.mass_kg = 3.0; }},
      {"robot.shank.mass_kg: library 0.4, config 0.5", [](Config& c) { c.robot.shank.mass_kg = 0.4; }},
      {"simulator.gravity_m_per_s2: library 9.80665, config 9.81",
       [](Config& c) { c.simulator.gravity_m_per_s2 = 9.80665; }},
  };
  for (const Case& c : cases) {
    Config trained_for = defaultConfig();
    c.change(trained_for);
    const std::string path = tempPath("other_ground");
    GaitLibrary::train(trained_for).save(path);
    const std::string error = loadError(path, defaultConfig());
    EXPECT_NE(error.find(path + ": line "), std::string::npos) << error;
    EXPECT_NE(error.find(c.expected), std::string::npos) << c.expected << "\n" << error;
    EXPECT_NE(error.find("retrain with tools/hexapod train --config " + defaultConfig().source), std::string::npos)
        << error;
    // The same library loads against the config it was trained for.
    EXPECT_NO_THROW(GaitLibrary::load(path, trained_for)) << c.expected;
    std::remove(path.c_str());
  }
}

TEST(GaitLibrary, LoadingALibraryTrainedForAnotherConfigIsAnErrorNamingTheField) {
  const std::string path = tempPath("mismatch");
  defaultLibrary().save(path);
  struct Case {
    const char* field;
    void (*change)(Config&);
  };
  const Case cases[] = {
      {"controller.rate_hz: library 100, config 200", [](Config& c) { c.controller.rate_hz = 200; }},
      {"robot.thigh.length_m: library 0.15, config 0.16", [](Config& c) { c.robot.thigh.length_m = 0.16; }},
      {"robot.stand_height_m", [](Config& c) { c.robot.stand_height_m = 0.23; }},
      {"robot.knee_limits_rad[0]", [](Config& c) { c.robot.knee_min_rad = -2.5; }},
      {"ground.ky_n_per_m: library 3910, config 7820", [](Config& c) { c.ground.ky_n_per_m = 7820; }},
      {"robot.body.mass_kg: library 2, config 1.5", [](Config& c) { c.robot.body.mass_kg = 1.5; }},
      {"gait.stride_a_m", [](Config& c) { c.gait.stride_a_m = 0.04; }},
      {"gait.period_s", [](Config& c) { c.gait.period_s = 2.0; }},
      {"dmp.alpha_z", [](Config& c) { c.dmp.alpha_z = 20; }},
      {"gait.stance_profile: library constant_speed, config ellipse",
       [](Config& c) { c.gait.stance_profile = StanceProfile::Ellipse; }},
      {"elanfis.rules: library 30, config 20", [](Config& c) { c.elanfis.rules = 20; }},
      {"elanfis.seed: library 42, config 2147483647", [](Config& c) { c.elanfis.seed = 2147483647u; }},
      {"elanfis.ridge", [](Config& c) { c.elanfis.ridge = 1e-6; }},
      {"elanfis.membership: library von_mises, config bell", [](Config& c) { c.elanfis.membership = "bell"; }},
      {"gait.duty_factor.wave: library 0.8333333333, config 0.8", [](Config& c) { c.gait.duty_factor[2] = 0.8; }},
      {"gait.foot_path.surface_offset_fraction: library 0.6, config 0.5",
       [](Config& c) { c.gait.foot_path.surface_offset_fraction = 0.5; }},
      {"gait.foot_path.lift_shape_b: library 8, config 5", [](Config& c) { c.gait.foot_path.lift_shape_b = 5; }},
      {"gait.foot_path.landing_speed_m_per_s", [](Config& c) { c.gait.foot_path.landing_speed_m_per_s = 0.05; }},
      {"gait.foot_path.early_stance_dip_m.wave: library 0.0018, config 0",
       [](Config& c) { c.gait.foot_path.early_stance_dip_m[2] = 0.0; }},
  };
  for (const Case& c : cases) {
    Config other = defaultConfig();
    c.change(other);
    const std::string error = loadError(path, other);
    EXPECT_NE(error.find(path), std::string::npos) << error;
    EXPECT_NE(error.find(c.field), std::string::npos) << c.field << ": " << error;
    EXPECT_NE(error.find("retrain"), std::string::npos) << error;
  }
  // A config value training does not read does not matter.
  Config other = defaultConfig();
  other.joint_control.hip_kp_n_m_per_rad = 300;
  other.ground.kx_n_per_m = 4260;
  other.gait.coupling_k = 3;
  EXPECT_NO_THROW(GaitLibrary::load(path, other));
  std::remove(path.c_str());
}

// Every recorded input is checked: a library whose file says another value for
// any one of them is refused, naming it.
TEST(GaitLibrary, EveryRecordedInputIsCheckedAgainstTheConfig) {
  const std::string good = savedText(defaultLibrary(), "every_input");
  const auto inputs = recordedInputs(good);
  ASSERT_GE(inputs.size(), 40u);
  const std::string path = tempPath("every_input_edited");
  for (const auto& [field, value] : inputs) {
    char* end = nullptr;
    const double v = std::strtod(value.c_str(), &end);
    // Another number of the same kind (an integer stays an integer), or another word.
    std::string changed;
    if (*end != '\0') {
      changed = value + "_other";
    } else if (value.find_first_of(".e") == std::string::npos) {
      changed = std::to_string(static_cast<long long>(v) + 1);
    } else {
      std::ostringstream s;
      s << std::setprecision(6) << v * 1.25 + 0.001;
      changed = s.str();
    }
    std::string edited = good;
    const std::string line = "\n" + field + " " + value + "\n";
    edited.replace(edited.find(line), line.size(), "\n" + field + " " + changed + "\n");
    writeAll(path, edited);
    const std::string error = loadError(path, defaultConfig());
    EXPECT_NE(error.find(field + ": library " + changed + ", config "), std::string::npos)
        << field << " " << value << " -> " << changed << ": " << error;
  }
  // One left out: refused, naming the one missing.
  std::string edited = good;
  const std::string dip = "\ngait.foot_path.early_stance_dip_m.wave 0.0018\n";
  ASSERT_NE(edited.find(dip), std::string::npos);
  edited.replace(edited.find(dip), dip.size(), "\n");
  writeAll(path, edited);
  const std::string error = loadError(path, defaultConfig());
  EXPECT_NE(error.find("expected the recorded input 'gait.foot_path.early_stance_dip_m.wave'"), std::string::npos)
      << error;
  std::remove(path.c_str());
}

// An old-format file records too little to be checked: refused, saying to retrain.
TEST(GaitLibrary, AVersionOneLibraryIsRefusedSayingToRetrain) {
  std::string old = savedText(defaultLibrary(), "version_one");
  old.replace(0, old.find('\n'), "hexapod-gait-library 1");
  const std::string path = tempPath("version_one_edited");
  writeAll(path, old);
  const std::string error = loadError(path, defaultConfig());
  EXPECT_NE(error.find(path + ": line 1: format version 1 is not supported (this build reads 2 to 4)"),
            std::string::npos)
      << error;
  EXPECT_NE(error.find("older hexapod-train"), std::string::npos) << error;
  EXPECT_NE(error.find("retrain with tools/hexapod train"), std::string::npos) << error;
  std::remove(path.c_str());
}

// A version 2 file (before the backward DMPs) records every input and
// refinement that shaped it: it loads, its forward DMPs are the file's, and its
// backward DMPs are trained from those inputs, the same bits a version 4 file
// of the same training holds.
TEST(GaitLibrary, AVersionTwoLibraryLoadsWithItsBackwardDmpsTrainedFromItsInputs) {
  GaitRefinements refinements;
  refinements[static_cast<std::size_t>(Gait::Tripod)].fields = {{"gait.swing_height_b_m", 0.04}};
  const GaitLibrary refined = GaitLibrary::train(defaultConfig(), refinements);
  const std::string v4 = savedText(refined, "version_two_source");
  ASSERT_EQ(v4.rfind("hexapod-gait-library 4\n", 0), 0u);
  // The version 2 form: the same file without the backward joints.
  std::istringstream in(v4);
  std::string line, v2;
  bool skipping = false;
  while (std::getline(in, line)) {
    if (line.rfind("joint ", 0) == 0) skipping = line.find("_backward") != std::string::npos;
    if (line.rfind("gait ", 0) == 0 || line == "end") skipping = false;
    // Nor the backward walk's recorded inputs and the ramp floor, which version 2 did not have.
    if (!skipping && line.rfind("gait.foot_path.backward.", 0) != 0 &&
        line.rfind("gait.foot_path.ramp_floor_period_s ", 0) != 0) {
      v2 += line + "\n";
    }
  }
  v2.replace(0, v2.find('\n'), "hexapod-gait-library 2");
  ASSERT_EQ(v2.find("_backward"), std::string::npos);
  const std::string path = tempPath("version_two");
  writeAll(path, v2);
  const GaitLibrary loaded = GaitLibrary::load(path, defaultConfig());
  std::remove(path.c_str());
  EXPECT_EQ(savedText(loaded, "version_two_resaved"), v4);
  // The refinement shaped the backward training too (else the check above proves little).
  std::ostringstream unrefined, trained_at_load;
  defaultLibrary().dmps(Gait::Tripod).joint(kKnee, WalkDirection::Backward).forcingTerm().write(unrefined);
  loaded.dmps(Gait::Tripod).joint(kKnee, WalkDirection::Backward).forcingTerm().write(trained_at_load);
  EXPECT_NE(unrefined.str(), trained_at_load.str());
}

// A version 3 file was trained before the ramp floor (gait.foot_path.
// ramp_floor_period_s): it loads while the config's floor leaves the ramps
// their cycle fractions (at or below the period), and is refused, naming the
// field, when the floor would have stretched them.
TEST(GaitLibrary, AVersionThreeLibraryLoadsOnlyWhereTheRampFloorLeavesItsRampsAsTrained) {
  const std::string v4 = savedText(defaultLibrary(), "version_three_source");
  std::istringstream in(v4);
  std::string line, v3;
  while (std::getline(in, line)) {
    if (line.rfind("gait.foot_path.ramp_floor_period_s ", 0) != 0) v3 += line + "\n";
  }
  ASSERT_NE(v3.size(), v4.size());
  v3.replace(0, v3.find('\n'), "hexapod-gait-library 3");
  const std::string path = tempPath("version_three");
  writeAll(path, v3);
  Config config = defaultConfig();
  ASSERT_LE(config.gait.foot_path.ramp_floor_period_s, config.gait.period_s);
  EXPECT_EQ(savedText(GaitLibrary::load(path, config), "version_three_resaved"), v4);
  config.gait.foot_path.ramp_floor_period_s = 1.5 * config.gait.period_s;
  const std::string error = loadError(path, config);
  std::remove(path.c_str());
  EXPECT_NE(error.find("gait.foot_path.ramp_floor_period_s: library format 3, trained without it"),
            std::string::npos)
      << error;
}

// A library whose every recorded input matches walks as the one trained at
// start-up: the controller's targets are the same bit for bit through
// walking, transitions to every gait and a period change.
TEST(GaitLibrary, ALoadedLibraryDrivesTheControllerBitForBitAsTheTrainedOne) {
  const std::string path = tempPath("walks_as_before");
  defaultLibrary().save(path);
  const GaitLibrary loaded = GaitLibrary::load(path, defaultConfig());
  std::remove(path.c_str());
  LocomotionController trained_controller(defaultConfig(), defaultLibrary());
  LocomotionController loaded_controller(defaultConfig(), loaded);
  JointTargets a, b;
  CpgOutput cpg_a, cpg_b;
  int differing = 0;
  for (int tick = 0; tick < 1200; ++tick) {
    if (tick == 300 || tick == 600 || tick == 900) {
      const Gait next = tick == 300 ? Gait::Ripple : tick == 600 ? Gait::Wave : Gait::Tripod;
      const double period = tick == 900 ? 1.5 : 0.0;
      ASSERT_TRUE(trained_controller.requestGait(next, period, 0.0));
      ASSERT_TRUE(loaded_controller.requestGait(next, period, 0.0));
    }
    trained_controller.step(a, cpg_a);
    loaded_controller.step(b, cpg_b);
    differing += std::memcmp(a.q.data(), b.q.data(), sizeof(double) * kNumJoints) != 0 ||
                 std::memcmp(a.qd.data(), b.qd.data(), sizeof(double) * kNumJoints) != 0 ||
                 std::memcmp(cpg_a.phase.data(), cpg_b.phase.data(), sizeof(double) * kNumLegs) != 0;
  }
  EXPECT_EQ(differing, 0) << "ticks whose targets or phases differ";
}

// A library trained for some gaits (a rollout's own): the chosen gaits are the
// full library's bits, the others are absent, and it is never saved.
TEST(GaitLibrary, ASelectionTrainsOnlyItsGaitsEachAsInTheFullLibrary) {
  const GaitLibrary ripple_only = GaitLibrary::train(defaultConfig(), {}, GaitSelection{false, true, false});
  EXPECT_TRUE(ripple_only.has(Gait::Ripple));
  EXPECT_FALSE(ripple_only.has(Gait::Tripod));
  EXPECT_FALSE(ripple_only.has(Gait::Wave));
  EXPECT_FALSE(ripple_only.has(Gait::Stand));
  EXPECT_THROW(ripple_only.dmps(Gait::Tripod), std::invalid_argument);
  for (int j : {kHip, kKnee}) {
    const RhythmicDmp& a = defaultLibrary().dmps(Gait::Ripple).joint(j);
    const RhythmicDmp& b = ripple_only.dmps(Gait::Ripple).joint(j);
    std::ostringstream wa, wb;
    wa << std::setprecision(17);
    wb << std::setprecision(17);
    a.forcingTerm().write(wa);
    b.forcingTerm().write(wb);
    EXPECT_EQ(wa.str(), wb.str()) << jointName(j);
  }
  const std::string path = tempPath("partial");
  EXPECT_THROW(ripple_only.save(path), std::logic_error);
  EXPECT_FALSE(std::ifstream(path).good()) << "a refused save must leave no file";
  std::ostringstream out;
  EXPECT_THROW(ripple_only.write(out), std::logic_error);
  EXPECT_EQ(ripple_only.evaluate(defaultConfig()).size(), 4u);  // ripple's hip and knee, forward and backward
}

// The controller on such a library: it starts in a gait it has, refuses the
// others, and walks the one it has bit for bit as on the full library.
TEST(GaitLibrary, AControllerOnASelectionRefusesTheGaitsItLacks) {
  const GaitLibrary tripod_ripple = GaitLibrary::train(defaultConfig(), {}, GaitSelection{true, true, false});
  LocomotionController partial(defaultConfig(), tripod_ripple);
  LocomotionController full(defaultConfig(), defaultLibrary());
  EXPECT_FALSE(partial.requestGait(Gait::Wave, 0.0, 0.0));
  JointTargets a, b;
  CpgOutput cpg_a, cpg_b;
  int differing = 0;
  for (int tick = 0; tick < 600; ++tick) {
    if (tick == 250) {
      ASSERT_TRUE(partial.requestGait(Gait::Ripple, 0.0, 0.0));
      ASSERT_TRUE(full.requestGait(Gait::Ripple, 0.0, 0.0));
    }
    if (tick == 450) {
      ASSERT_TRUE(partial.requestGait(Gait::Stand, 0.0, 0.0));
      ASSERT_TRUE(full.requestGait(Gait::Stand, 0.0, 0.0));
    }
    partial.step(a, cpg_a);
    full.step(b, cpg_b);
    differing += std::memcmp(a.q.data(), b.q.data(), sizeof(double) * kNumJoints) != 0 ||
                 std::memcmp(a.qd.data(), b.qd.data(), sizeof(double) * kNumJoints) != 0;
  }
  EXPECT_EQ(differing, 0) << "ticks whose targets differ";
  // The config starts in tripod: a library without it cannot drive it.
  const GaitLibrary wave_only = GaitLibrary::train(defaultConfig(), {}, GaitSelection{false, false, true});
  EXPECT_THROW(LocomotionController(defaultConfig(), wave_only), std::invalid_argument);
}

TEST(GaitLibrary, MalformedFilesAreErrorsNamingFileAndLine) {
  const std::string good_path = tempPath("good");
  defaultLibrary().save(good_path);
  const std::string good = readAll(good_path);
  const std::string path = tempPath("bad");

  EXPECT_NE(loadError(tempPath("missing"), defaultConfig()).find("cannot open"), std::string::npos);

  writeAll(path, "hexapod-gait-library 9\n");
  EXPECT_NE(loadError(path, defaultConfig()).find("format version 9"), std::string::npos);

  writeAll(path, "something else\n");
  EXPECT_NE(loadError(path, defaultConfig()).find("not a gait library"), std::string::npos);

  writeAll(path, good.substr(0, good.size() / 2));
  const std::string truncated = loadError(path, defaultConfig());
  EXPECT_NE(truncated.find(path + ": line"), std::string::npos) << truncated;

  std::string edited = good;
  edited.replace(edited.find("controller.rate_hz 100"), 22, "controller.rate_hz abc");
  writeAll(path, edited);
  const std::string not_number = loadError(path, defaultConfig());
  EXPECT_NE(not_number.find("line 5: controller.rate_hz: 'abc' is not a finite number"), std::string::npos)
      << not_number;

  edited = good;
  edited.replace(edited.rfind("end"), 3, "more");
  writeAll(path, edited);
  EXPECT_NE(loadError(path, defaultConfig()).find("expected 'end'"), std::string::npos);
  std::remove(path.c_str());
  std::remove(good_path.c_str());
}

#ifdef HEXAPOD_TRAIN_EXE
int run(const std::string& args) {
  const int status = std::system((std::string(HEXAPOD_TRAIN_EXE) + " " + args + " >/dev/null 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(HexapodTrain, WritesALoadableLibraryAndExitsTwoOnBadInput) {
  const std::string out = tempPath("cli");
  EXPECT_EQ(run("--help"), 0);
  EXPECT_EQ(run("--config " + defaultConfigPath() + " --out " + out), 0);
  EXPECT_NO_THROW(GaitLibrary::load(out, defaultConfig()));
  EXPECT_EQ(run("--bogus"), 2);
  EXPECT_EQ(run("--config"), 2);
  EXPECT_EQ(run("--config /nonexistent.yaml --out " + out), 2);
  EXPECT_EQ(run("--config " + defaultConfigPath()), 2);  // no --out
  EXPECT_EQ(run("--config " + defaultConfigPath() + " --out /nonexistent-dir/lib.txt"), 2);
  std::remove(out.c_str());
}
#endif

}  // namespace
}  // namespace hexapod::motion::test
