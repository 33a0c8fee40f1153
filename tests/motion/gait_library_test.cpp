#include "hexapod/motion/gait_library.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>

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
    for (int j : {kHip, kKnee}) {
      const RhythmicDmp& a = defaultLibrary().dmps(g).joint(j);
      const RhythmicDmp& b = back.dmps(g).joint(j);
      EXPECT_EQ(a.goal(), b.goal());
      EXPECT_EQ(a.tauDemo(), b.tauDemo());
      for (double p = 0; p < kTwoPi; p += 0.05) EXPECT_EQ(a.forcing(p), b.forcing(p));
    }
  }
  std::remove(path.c_str());
}

TEST(GaitLibrary, LoadingALibraryTrainedForAnotherConfigIsAnErrorNamingTheField) {
  const std::string path = tempPath("mismatch");
  defaultLibrary().save(path);
  struct Case {
    const char* field;
    void (*change)(Config&);
  };
  const Case cases[] = {
      {"rate_hz", [](Config& c) { c.controller.rate_hz = 200; }},
      {"thigh_m", [](Config& c) { c.robot.thigh.length_m = 0.16; }},
      {"stand_height_m", [](Config& c) { c.robot.stand_height_m = 0.23; }},
      {"stride_a_m", [](Config& c) { c.gait.stride_a_m = 0.04; }},
      {"period_s", [](Config& c) { c.gait.period_s = 2.0; }},
      {"alpha_z", [](Config& c) { c.dmp.alpha_z = 20; }},
      {"stance_profile", [](Config& c) { c.gait.stance_profile = StanceProfile::Ellipse; }},
      {"rules", [](Config& c) { c.elanfis.rules = 20; }},
      {"wave duty_factor", [](Config& c) { c.gait.duty_factor[2] = 0.8; }},
  };
  for (const Case& c : cases) {
    Config other = defaultConfig();
    c.change(other);
    const std::string error = loadError(path, other);
    EXPECT_NE(error.find(path), std::string::npos) << error;
    EXPECT_NE(error.find(c.field), std::string::npos) << c.field << ": " << error;
    EXPECT_NE(error.find("retrain"), std::string::npos) << error;
  }
  std::remove(path.c_str());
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
  edited.replace(edited.find("rate_hz 100"), 11, "rate_hz abc");
  writeAll(path, edited);
  const std::string not_number = loadError(path, defaultConfig());
  EXPECT_NE(not_number.find("line 4: rate_hz: 'abc' is not a finite number"), std::string::npos) << not_number;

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
