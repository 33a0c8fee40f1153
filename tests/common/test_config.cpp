// The config reader refuses bad files with a message naming the file and the
// field. Each case edits one line of the shipped file, so the test follows the
// file as it grows.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>

#include "hexapod/config.hpp"

namespace hexapod {
namespace {

std::string shippedText() {
  std::ifstream in(defaultConfigPath());
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Replaces the first line matching `pattern` (a regex on one line).
std::string withLine(const std::string& pattern, const std::string& replacement) {
  const std::string text = shippedText();
  std::regex re(pattern);
  std::smatch m;
  EXPECT_TRUE(std::regex_search(text, m, re)) << pattern;
  return m.prefix().str() + replacement + m.suffix().str();
}

std::string refusal(const std::string& text) {
  try {
    parseConfig(text, "test.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, ShippedFileLoads) {
  const Config c = loadConfig(defaultConfigPath());
  EXPECT_DOUBLE_EQ(c.robot.body.mass_kg, 2.0);  // Table 2.1
  EXPECT_DOUBLE_EQ(c.ground.ky_n_per_m, 3910.0);  // Table 2.2
  EXPECT_GT(c.controller.rate_hz, 0.0);
}

TEST(Config, WrongTypeIsRefusedNamingTheField) {
  const std::string msg = refusal(withLine("  ky_n_per_m: [0-9.]+", "  ky_n_per_m: stiff"));
  EXPECT_NE(msg.find("test.yaml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("ground.ky_n_per_m"), std::string::npos) << msg;
  EXPECT_NE(msg.find("number"), std::string::npos) << msg;
}

TEST(Config, MissingFieldIsRefusedNamingTheField) {
  const std::string msg = refusal(withLine("  rate_hz: [0-9.]+[^\n]*\n", ""));
  EXPECT_NE(msg.find("controller.rate_hz"), std::string::npos) << msg;
  EXPECT_NE(msg.find("missing"), std::string::npos) << msg;
}

TEST(Config, OutOfRangeValueIsRefusedNamingTheField) {
  const std::string msg = refusal(withLine("  physics_dt_s: [0-9.]+", "  physics_dt_s: -0.001"));
  EXPECT_NE(msg.find("simulator.physics_dt_s"), std::string::npos) << msg;
  EXPECT_NE(msg.find("in ("), std::string::npos) << msg;
}

TEST(Config, BooleanWhereANumberIsExpectedIsRefused) {
  const std::string msg = refusal(withLine("  mu: [0-9.]+", "  mu: true"));
  EXPECT_NE(msg.find("ground.mu"), std::string::npos) << msg;
}

// ground.link_collision (the body and the leg links collide with the ground,
// docs/simulator.md "Falls"): on in the shipped file, and a boolean.
TEST(Config, LinkCollisionIsOnInTheShippedFileAndABoolean) {
  EXPECT_TRUE(loadConfig(defaultConfigPath()).ground.link_collision);
  EXPECT_FALSE(parseConfig(withLine("  link_collision: true", "  link_collision: false"), "t.yaml").ground.link_collision);
  const std::string msg = refusal(withLine("  link_collision: true", "  link_collision: 1.0"));
  EXPECT_NE(msg.find("ground.link_collision"), std::string::npos) << msg;
  EXPECT_NE(msg.find("true or false"), std::string::npos) << msg;
}

TEST(Config, UnknownFieldIsRefused) {
  const std::string msg = refusal(withLine("  mu: [0-9.]+", "  mu: 0.0\n  muu: 1.0"));
  EXPECT_NE(msg.find("ground.muu"), std::string::npos) << msg;
}

TEST(Config, WrongFormatVersionIsRefused) {
  const std::string msg = refusal(withLine("format_version: 1", "format_version: 7"));
  EXPECT_NE(msg.find("format_version"), std::string::npos) << msg;
}

TEST(Config, TruncatedFileIsRefused) {
  const std::string text = shippedText();
  EXPECT_FALSE(refusal(text.substr(0, text.size() / 2)).empty());
}

TEST(Config, UnknownChoiceIsRefusedListingTheChoices) {
  const std::string msg = refusal(withLine("  interpolation: [a-z_]+", "  interpolation: linear"));
  EXPECT_NE(msg.find("joint_control.interpolation"), std::string::npos) << msg;
  EXPECT_NE(msg.find("hermite"), std::string::npos) << msg;
}

// terrain (docs/terrain.md): flat in the shipped file; a slope reads its
// angles; an angle with flat, a steep slope or a kind not built are refused.
TEST(Config, TerrainIsFlatInTheShippedFileAndASlopeReadsItsAngles) {
  EXPECT_EQ(loadConfig(defaultConfigPath()).terrain.kind, TerrainKind::Flat);
  std::string text = withLine("  kind: flat[^\n]*", "  kind: slope");
  const std::size_t at = text.find("  slope_pitch_deg: 0.0");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, std::string("  slope_pitch_deg: 0.0").size(), "  slope_pitch_deg: -12.5");
  const Config c = parseConfig(text, "t.yaml");
  EXPECT_EQ(c.terrain.kind, TerrainKind::Slope);
  EXPECT_EQ(c.terrain.slope_pitch_deg, -12.5);
  EXPECT_EQ(c.terrain.slope_roll_deg, 0.0);
  std::string msg = refusal(withLine("  slope_pitch_deg: [-0-9.]+", "  slope_pitch_deg: 5.0"));
  EXPECT_NE(msg.find("terrain.slope_pitch_deg"), std::string::npos) << msg;
  EXPECT_NE(msg.find("kind flat"), std::string::npos) << msg;
  msg = refusal(withLine("  slope_roll_deg: [-0-9.]+", "  slope_roll_deg: 60.0"));
  EXPECT_NE(msg.find("terrain.slope_roll_deg"), std::string::npos) << msg;
  msg = refusal(withLine("  kind: flat[^\n]*", "  kind: gravel"));
  EXPECT_NE(msg.find("terrain.kind"), std::string::npos) << msg;
  EXPECT_NE(msg.find("heightfield"), std::string::npos) << msg;
}

TEST(Config, StepsAndHeightfieldsReadTheirFields) {
  Config c = parseConfig(withLine("  kind: flat[^\n]*", "  kind: steps"), "t.yaml");
  EXPECT_EQ(c.terrain.kind, TerrainKind::Steps);
  EXPECT_EQ(c.terrain.steps_pattern, StepsPattern::Blocks);
  EXPECT_EQ(c.terrain.steps_height_m, 0.03);
  EXPECT_EQ(c.terrain.steps_count, 2);
  c = parseConfig(withLine("  kind: flat[^\n]*", "  kind: heightfield"), "t.yaml");
  EXPECT_EQ(c.terrain.kind, TerrainKind::Heightfield);
  EXPECT_EQ(c.terrain.heightfield_rms_m, 0.01);
  EXPECT_EQ(c.terrain.heightfield_correlation_m, 0.1);
  std::string msg = refusal(withLine("  steps_edge_m: [0-9.]+", "  steps_edge_m: 0.7"));
  EXPECT_NE(msg.find("terrain.steps_edge_m"), std::string::npos) << msg;
  msg = refusal(withLine("  heightfield_correlation_m: [0-9.]+", "  heightfield_correlation_m: 0.0"));
  EXPECT_NE(msg.find("terrain.heightfield_correlation_m"), std::string::npos) << msg;
  msg = refusal(withLine("  steps_pattern: [a-z]+", "  steps_pattern: spiral"));
  EXPECT_NE(msg.find("terrain.steps_pattern"), std::string::npos) << msg;
}

TEST(Config, NotYamlIsRefusedWithTheLine) {
  const std::string msg = refusal("robot: {body: [1, 2\n");
  EXPECT_NE(msg.find("test.yaml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("YAML"), std::string::npos) << msg;
}

// The foot path's walking constants are config fields (docs/config.md): the
// shipped values are the ones the walk was tuned at (docs/tuning.md).
TEST(Config, FootPathFieldsAreReadWithTheirShippedValues) {
  const FootPathShapeParams f = loadConfig(defaultConfigPath()).gait.foot_path;
  EXPECT_EQ(f.surface_offset_fraction, 0.6);
  EXPECT_EQ(f.lift_ramp_cycle_fraction, 0.2);
  EXPECT_EQ(f.lift_shape_b, 8);
  EXPECT_EQ(f.touchdown_ramp_cycle_fraction, 0.11);
  EXPECT_EQ(f.landing_speed_m_per_s, 0.1);
  EXPECT_EQ(f.full_lift_swing_fraction, 0.25);
  EXPECT_EQ(f.ramp_floor_period_s, 1.0);
  EXPECT_EQ(f.early_stance_dip_m[0], 0.0);
  EXPECT_EQ(f.early_stance_dip_m[1], 0.0);
  EXPECT_EQ(f.early_stance_dip_m[2], 0.0018);
  EXPECT_EQ(f.early_stance_dip_cycle_fraction, 0.2);
}

TEST(Config, BadFootPathFieldsAreRefusedNamingTheField) {
  std::string msg = refusal(withLine("    lift_shape_b: [0-9]+", "    lift_shape_b: 2"));
  EXPECT_NE(msg.find("gait.foot_path.lift_shape_b"), std::string::npos) << msg;
  EXPECT_NE(msg.find("an integer in [3, 100]"), std::string::npos) << msg;
  msg = refusal(withLine("    landing_speed_m_per_s: [0-9.]+", "    landing_speed_m_per_s: 0"));
  EXPECT_NE(msg.find("gait.foot_path.landing_speed_m_per_s"), std::string::npos) << msg;
  msg = refusal(withLine("    full_lift_swing_fraction: [0-9.]+", "    full_lift_swing_fraction: 0"));
  EXPECT_NE(msg.find("gait.foot_path.full_lift_swing_fraction"), std::string::npos) << msg;
  msg = refusal(withLine("    ramp_floor_period_s: [0-9.]+", "    ramp_floor_period_s: -1"));
  EXPECT_NE(msg.find("gait.foot_path.ramp_floor_period_s"), std::string::npos) << msg;
  msg = refusal(withLine("wave: 0\\.0018\\}", "wave: -0.001}"));
  EXPECT_NE(msg.find("gait.foot_path.early_stance_dip_m.wave"), std::string::npos) << msg;
  msg = refusal(withLine(", wave: 0\\.0018\\}", "}"));
  EXPECT_NE(msg.find("gait.foot_path.early_stance_dip_m.wave"), std::string::npos) << msg;
  EXPECT_NE(msg.find("missing"), std::string::npos) << msg;
}

TEST(Config, MissingFileIsRefused) {
  EXPECT_THROW(loadConfig("/nonexistent/hexapod.yaml"), ConfigError);
}

}  // namespace
}  // namespace hexapod
