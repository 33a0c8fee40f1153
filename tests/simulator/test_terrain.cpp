// The terrain's height function (hexapod/sim/terrain.hpp): steps and seeded
// heightfields, their gradients, their statistics, and the tangent plane's
// frame the contact models work in.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "hexapod/config.hpp"
#include "hexapod/sim/terrain.hpp"

namespace hexapod::sim {
namespace {

TerrainParams blocks(double height) {
  TerrainParams p;
  p.kind = TerrainKind::Steps;
  p.steps_pattern = StepsPattern::Blocks;
  p.steps_height_m = height;
  p.steps_first_m = 0.3;
  p.steps_spacing_m = 0.6;
  p.steps_count = 2;
  p.steps_edge_m = 0.005;
  return p;
}

TerrainParams field(int seed, double correlation = 0.1) {
  TerrainParams p;
  p.kind = TerrainKind::Heightfield;
  p.heightfield_rms_m = 0.01;
  p.heightfield_correlation_m = correlation;
  p.heightfield_seed = seed;
  p.heightfield_flat_until_m = 0.3;
  return p;
}

// The gradient against a central difference of the height (step 1e-6 m).
void expectGradientMatchesHeight(const Terrain& terrain, double x, double y) {
  double gx, gy;
  terrain.heightAndGradient(x, y, gx, gy);
  const double e = 1e-6;
  const double fx = (terrain.height(x + e, y) - terrain.height(x - e, y)) / (2 * e);
  const double fy = (terrain.height(x, y + e) - terrain.height(x, y - e)) / (2 * e);
  EXPECT_NEAR(gx, fx, 1e-5 * (1 + std::abs(fx))) << "at " << x << ", " << y;
  EXPECT_NEAR(gy, fy, 1e-5 * (1 + std::abs(fy))) << "at " << x << ", " << y;
}

TEST(Terrain, FlatAndSlopeAreThePlaneZZero) {
  for (TerrainKind kind : {TerrainKind::Flat, TerrainKind::Slope}) {
    TerrainParams p;
    p.kind = kind;
    const Terrain terrain(p);
    EXPECT_TRUE(terrain.planar());
    EXPECT_EQ(terrain.height(1.3, -0.7), 0.0);
    const TerrainPlane plane = terrain.tangentPlane(1.3, -0.7);
    EXPECT_EQ(plane.normal[2], 1.0);
  }
  EXPECT_TRUE(Terrain(blocks(0.0)).planar());
}

TEST(Terrain, BlocksRiseAtTheFirstEdgeAndDropBackAtTheSecond) {
  const Terrain terrain(blocks(0.03));
  EXPECT_FALSE(terrain.planar());
  EXPECT_EQ(terrain.height(0.0, 0.0), 0.0);
  EXPECT_EQ(terrain.height(0.3, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(terrain.height(0.306, 0.4), 0.03);
  EXPECT_DOUBLE_EQ(terrain.height(0.85, -0.2), 0.03);
  EXPECT_NEAR(terrain.height(0.906, 0.0), 0.0, 1e-15);
  EXPECT_NEAR(terrain.height(5.0, 0.0), 0.0, 1e-15);
  // The riser rises monotonically, its steepest slope 1.875 H / width (84 deg).
  double last = 0.0, steepest = 0.0;
  for (int i = 0; i <= 100; ++i) {
    double gx, gy;
    const double h = terrain.heightAndGradient(0.3 + 0.005 * i / 100.0, 0.0, gx, gy);
    EXPECT_GE(h, last);
    last = h;
    steepest = std::max(steepest, gx);
  }
  EXPECT_NEAR(steepest, 1.875 * 0.03 / 0.005, 1e-3);
  for (double x = 0.29; x < 0.92; x += 0.0007) expectGradientMatchesHeight(terrain, x, 0.1);
}

TEST(Terrain, StairsRiseAtEveryEdge) {
  TerrainParams p = blocks(-0.02);
  p.steps_pattern = StepsPattern::Stairs;
  p.steps_count = 3;
  const Terrain terrain(p);
  EXPECT_DOUBLE_EQ(terrain.height(0.5, 0.0), -0.02);
  EXPECT_DOUBLE_EQ(terrain.height(1.0, 0.0), -0.04);
  EXPECT_DOUBLE_EQ(terrain.height(9.0, 0.0), -0.06);
}

TEST(Terrain, AHeightfieldIsFlatBeforeItsStartAndItsGradientIsTheHeights) {
  const Terrain terrain(field(3));
  EXPECT_FALSE(terrain.planar());
  EXPECT_EQ(terrain.height(0.29, 0.1), 0.0);
  EXPECT_EQ(terrain.height(-2.0, 0.5), 0.0);
  for (double x = 0.25; x < 1.5; x += 0.0131) expectGradientMatchesHeight(terrain, x, 0.37 * x - 0.2);
}

TEST(Terrain, TheSameSeedGivesTheSameFieldAndAnotherSeedAnother) {
  const Terrain a(field(7)), b(field(7)), c(field(8));
  int differ = 0;
  for (double x = 0.5; x < 3.0; x += 0.1) {
    EXPECT_EQ(a.height(x, 0.2), b.height(x, 0.2));
    differ += a.height(x, 0.2) != c.height(x, 0.2);
  }
  EXPECT_GT(differ, 20);
}

// The field's RMS over seeds and its correlation at one correlation length,
// against the Gaussian covariance's exp(-1/2). A field drawn with twice the
// length (exp(-1/8) = 0.88 at that lag) must be told apart: the check can fail.
struct FieldStats {
  double rms = 0;
  double correlation_at_length = 0;
};

FieldStats measure(double correlation_drawn, double lag) {
  double sum2 = 0, sum_lag = 0;
  long n = 0;
  for (int seed = 1; seed <= 60; ++seed) {
    const Terrain terrain(field(seed, correlation_drawn));
    for (int i = 0; i < 40; ++i) {
      for (int j = 0; j < 10; ++j) {
        const double x = 1.0 + 0.37 * i, y = -1.5 + 0.31 * j;
        const double h = terrain.height(x, y);
        sum2 += h * h;
        sum_lag += h * terrain.height(x + lag, y);
        ++n;
      }
    }
  }
  FieldStats s;
  s.rms = std::sqrt(sum2 / n);
  s.correlation_at_length = sum_lag / sum2;
  return s;
}

TEST(Terrain, AHeightfieldHasItsRmsAndItsCorrelationLength) {
  const FieldStats s = measure(0.1, 0.1);
  EXPECT_NEAR(s.rms, 0.01, 0.0005);
  EXPECT_NEAR(s.correlation_at_length, std::exp(-0.5), 0.05);
  const FieldStats wrong = measure(0.2, 0.1);
  EXPECT_GT(std::abs(wrong.correlation_at_length - std::exp(-0.5)), 0.15);
}

TEST(Terrain, TheTangentPlanesFrameIsOrthonormalAndTouchesTheSurface) {
  const Terrain terrain(field(5));
  for (double x = 0.5; x < 2.0; x += 0.173) {
    const double y = 0.3 - 0.2 * x;
    const TerrainPlane plane = terrain.tangentPlane(x, y);
    const std::array<std::array<double, 3>, 3> axes = {plane.t1, plane.t2, plane.normal};
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) {
        const double dot = axes[a][0] * axes[b][0] + axes[a][1] * axes[b][1] + axes[a][2] * axes[b][2];
        EXPECT_NEAR(dot, a == b ? 1.0 : 0.0, 1e-12);
      }
    }
    EXPECT_GT(plane.normal[2], 0.0);
    // t1 x t2 = n: a right-handed frame, as the world's.
    EXPECT_NEAR(plane.t1[0] * plane.t2[1] - plane.t1[1] * plane.t2[0], plane.normal[2], 1e-12);
    // A point and a vector there and back.
    const double w[3] = {x + 0.01, y - 0.02, 0.05};
    double l[3], back[3];
    plane.toLocal(w, l);
    plane.toWorld(l, back);
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(back[a], w[a], 1e-15);
    // The surface near the point leaves the plane to second order: its
    // height above the plane shrinks 100-fold from 1 mm away to 0.1 mm (a
    // plane through the point at another tilt would shrink 10-fold).
    double off[2];
    for (int k = 0; k < 2; ++k) {
      const double d = k == 0 ? 1e-3 : 1e-4;
      const double s[3] = {x + d, y + d, terrain.height(x + d, y + d)};
      plane.toLocal(s, l);
      off[k] = std::abs(l[2]);
    }
    EXPECT_LT(off[0], 1e-5);
    EXPECT_LT(off[1], off[0] / 50.0 + 1e-15);
  }
}

// terrain.heightfield_file: a grid written here, read through the config.
struct GridFile {
  std::string path;
  explicit GridFile(const std::string& text) {
    path = "/tmp/hexapod_terrain_grid_" + std::to_string(::getpid()) + "_" + std::to_string(counter()++) + ".txt";
    std::ofstream(path) << text;
  }
  ~GridFile() { std::remove(path.c_str()); }
  static int& counter() {
    static int n = 0;
    return n;
  }
};

Config withGrid(const std::string& path) {
  std::ifstream in(defaultConfigPath());
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto replace = [&](const std::string& from, const std::string& to) {
    const std::size_t at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
  };
  replace("  kind: flat ", "  kind: heightfield ");
  replace("  heightfield_file: \"\"", "  heightfield_file: " + path);
  replace("  heightfield_flat_until_m: 0.3", "  heightfield_flat_until_m: -100.0");
  return parseConfig(text, "/tmp/t.yaml");
}

// A plane h = 0.01 + 0.02 (x - x0) - 0.01 (y - y0) on an 11 x 6 grid of 0.1 m.
std::string planeGrid() {
  std::string text = "# a tilted plane\n0.0 -0.25 0.1 11 6\n";
  for (int j = 0; j < 6; ++j) {
    for (int i = 0; i < 11; ++i) text += std::to_string(0.01 + 0.02 * (0.1 * i) - 0.01 * (0.1 * j)) + " ";
    text += "\n";
  }
  return text;
}

TEST(Terrain, AGridFileIsInterpolatedExactlyOnAPlaneAndSmoothlyElsewhere) {
  const GridFile plane(planeGrid());
  const Terrain terrain(withGrid(plane.path).terrain);
  EXPECT_FALSE(terrain.planar());
  for (double x = 0.03; x < 0.98; x += 0.047) {
    for (double y = -0.22; y < 0.24; y += 0.061) {
      double gx, gy;
      const double h = terrain.heightAndGradient(x, y, gx, gy);
      EXPECT_NEAR(h, 0.01 + 0.02 * x - 0.01 * (y + 0.25), 1e-8) << x << ", " << y;  // the file's 6 digits
      EXPECT_NEAR(gx, 0.02, 1e-6);
      EXPECT_NEAR(gy, -0.01, 1e-6);
    }
  }
  // Beyond the grid the edge holds: level along the axis it left.
  double gx, gy;
  EXPECT_NEAR(terrain.heightAndGradient(5.0, 0.0, gx, gy), 0.01 + 0.02 * 1.0 - 0.01 * 0.25, 1e-8);
  EXPECT_EQ(gx, 0.0);
  std::string bumps = "0 0 0.05 9 9\n";
  for (int j = 0; j < 9; ++j) {
    for (int i = 0; i < 9; ++i) bumps += std::to_string(0.01 * std::sin(1.3 * i) * std::cos(0.7 * j)) + " ";
    bumps += "\n";
  }
  const GridFile bumpy(bumps);
  const Terrain rough(withGrid(bumpy.path).terrain);
  for (double x = 0.02; x < 0.39; x += 0.0123) expectGradientMatchesHeight(rough, x, 0.4 - 0.9 * x);
}

TEST(Terrain, ABadGridFileIsRefusedNamingTheFieldAndTheLine) {
  auto refusal = [](const std::string& text) {
    const GridFile file(text);
    try {
      withGrid(file.path);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  std::string msg = refusal("0 0 0.1 3 2\n0.01 0.02 0.03\n0.01 0.02\n");
  EXPECT_NE(msg.find("terrain.heightfield_file"), std::string::npos) << msg;
  EXPECT_NE(msg.find("line 3"), std::string::npos) << msg;
  msg = refusal("0 0 0.1 3 2\n0.01 0.02 0.03\n");
  EXPECT_NE(msg.find("expected ny = 2"), std::string::npos) << msg;
  msg = refusal("0 0 -0.1 3 2\n0 0 0\n0 0 0\n");
  EXPECT_NE(msg.find("line 1"), std::string::npos) << msg;
  msg = refusal("0 0 0.1 2 2\n0 x\n0 0\n");
  EXPECT_NE(msg.find("'x'"), std::string::npos) << msg;
  try {
    withGrid("/nonexistent/grid.txt");
    ADD_FAILURE() << "a missing file was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hexapod::sim
