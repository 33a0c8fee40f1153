#include "hexapod/config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <vector>

#ifndef HEXAPOD_DEFAULT_CONFIG
#define HEXAPOD_DEFAULT_CONFIG "config/hexapod.yaml"
#endif

namespace hexapod {

const char* gaitName(Gait gait) {
  switch (gait) {
    case Gait::Tripod: return "tripod";
    case Gait::Ripple: return "ripple";
    case Gait::Wave: return "wave";
    case Gait::Stand: return "stand";
  }
  return "unknown";
}

const char* legFailureName(LegFailure failure) {
  switch (failure) {
    case LegFailure::None: return "restored";
    case LegFailure::Limp: return "limp";
    case LegFailure::Locked: return "locked";
  }
  return "unknown";
}

bool parseGaitName(const std::string& name, Gait& gait) {
  for (Gait g : {Gait::Tripod, Gait::Ripple, Gait::Wave, Gait::Stand}) {
    if (name == gaitName(g)) {
      gait = g;
      return true;
    }
  }
  return false;
}

std::string defaultConfigPath() { return HEXAPOD_DEFAULT_CONFIG; }

namespace {

// terrain.heightfield_file: '#' comments, then "x0 y0 cell_m nx ny", then ny
// rows of nx heights (m). Refused with the file's line on anything else.
TerrainParams::Grid readHeightfieldGrid(const std::string& path, const std::string& source) {
  const std::string field = source + ": field 'terrain.heightfield_file': " + path;
  std::ifstream in(path);
  if (!in) throw ConfigError(field + ": cannot open it");
  TerrainParams::Grid g;
  std::string line;
  int line_no = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++line_no;
    const std::size_t hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    std::istringstream words(line);
    std::vector<double> values;
    std::string word;
    while (words >> word) {
      char* end = nullptr;
      const double v = std::strtod(word.c_str(), &end);
      if (end == word.c_str() || *end != '\0' || !std::isfinite(v)) {
        throw ConfigError(field + ": line " + std::to_string(line_no) + ": '" + word + "' is not a finite number");
      }
      values.push_back(v);
    }
    if (values.empty()) continue;
    if (!header) {
      if (values.size() != 5 || values[2] <= 0 || values[3] < 2 || values[4] < 2 || values[3] > 4096 ||
          values[4] > 4096 || values[3] != std::floor(values[3]) || values[4] != std::floor(values[4])) {
        throw ConfigError(field + ": line " + std::to_string(line_no) +
                          ": expected the header 'x0 y0 cell_m nx ny' (cell_m > 0, nx and ny whole, 2 to 4096)");
      }
      g.x0 = values[0];
      g.y0 = values[1];
      g.cell_m = values[2];
      g.nx = static_cast<int>(values[3]);
      g.ny = static_cast<int>(values[4]);
      g.heights.reserve(static_cast<std::size_t>(g.nx) * g.ny);
      header = true;
      continue;
    }
    if (static_cast<int>(values.size()) != g.nx) {
      throw ConfigError(field + ": line " + std::to_string(line_no) + ": " + std::to_string(values.size()) +
                        " heights, expected nx = " + std::to_string(g.nx));
    }
    for (double v : values) {
      if (std::abs(v) > 1.0) {
        throw ConfigError(field + ": line " + std::to_string(line_no) + ": a height beyond 1 m");
      }
    }
    if (static_cast<int>(g.heights.size()) == g.nx * g.ny) {
      throw ConfigError(field + ": line " + std::to_string(line_no) + ": more than ny = " + std::to_string(g.ny) + " rows");
    }
    g.heights.insert(g.heights.end(), values.begin(), values.end());
  }
  if (!header) throw ConfigError(field + ": no header 'x0 y0 cell_m nx ny'");
  if (static_cast<int>(g.heights.size()) != g.nx * g.ny) {
    throw ConfigError(field + ": " + std::to_string(g.heights.size() / g.nx) + " rows, expected ny = " +
                      std::to_string(g.ny));
  }
  return g;
}

// Walks a YAML mapping, checking each field's type and range, and refuses any
// key it was not asked for: a misspelt field is an error, not a silent default.
class Section {
 public:
  Section(const YAML::Node& node, std::string path, const std::string& source)
      : node_(node), path_(std::move(path)), source_(source) {
    if (!node_ || !node_.IsMap()) fail(path_.empty() ? "(top level)" : path_, "a mapping");
  }

  Section child(const std::string& key) {
    return Section(get(key, "a mapping"), name(key), source_);
  }

  double number(const std::string& key, double min, double max, bool min_open = false) {
    const YAML::Node n = get(key, "a number");
    double v = 0;
    if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v) ||
        isBool(n)) {
      fail(name(key), "a finite number", n);
    }
    if (v < min || v > max || (min_open && v == min)) {
      std::ostringstream want;
      want << "a number in " << (min_open ? "(" : "[") << min << ", " << max << "]";
      fail(name(key), want.str(), n);
    }
    return v;
  }

  int integer(const std::string& key, long min, long max) {
    const YAML::Node n = get(key, "an integer");
    long v = 0;
    if (!n.IsScalar() || !YAML::convert<long>::decode(n, v) || isBool(n)) {
      fail(name(key), "an integer", n);
    }
    if (v < min || v > max) {
      fail(name(key), "an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]", n);
    }
    return static_cast<int>(v);
  }

  bool boolean(const std::string& key) {
    const YAML::Node n = get(key, "true or false");
    bool v = false;
    if (!n.IsScalar() || !isBool(n) || !YAML::convert<bool>::decode(n, v)) {
      fail(name(key), "true or false", n);
    }
    return v;
  }

  std::string text(const std::string& key) {
    const YAML::Node n = get(key, "a string");
    if (!n.IsScalar()) fail(name(key), "a string", n);
    return n.Scalar();
  }

  std::string choice(const std::string& key, const std::set<std::string>& allowed) {
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : " | ") + a;
    const YAML::Node n = get(key, "one of " + list);
    if (!n.IsScalar() || allowed.count(n.Scalar()) == 0) fail(name(key), "one of " + list, n);
    return n.Scalar();
  }

  // A fixed-length sequence of numbers, each in [min, max].
  template <std::size_t N>
  std::array<double, N> numbers(const std::string& key, double min, double max) {
    const YAML::Node n = get(key, "a list of " + std::to_string(N) + " numbers");
    if (!n.IsSequence() || n.size() != N) {
      fail(name(key), "a list of " + std::to_string(N) + " numbers", n);
    }
    std::array<double, N> out{};
    for (std::size_t i = 0; i < N; ++i) {
      double v = 0;
      if (!n[i].IsScalar() || !YAML::convert<double>::decode(n[i], v) || !std::isfinite(v) ||
          v < min || v > max) {
        std::ostringstream want;
        want << "a number in [" << min << ", " << max << "]";
        fail(name(key) + "[" + std::to_string(i) + "]", want.str(), n[i]);
      }
      out[i] = v;
    }
    return out;
  }

  // Call once every field has been read.
  void done() const {
    for (const auto& kv : node_) {
      const std::string key = kv.first.as<std::string>();
      if (used_.count(key) == 0) fail(name(key), "no such field (misspelt?)");
    }
  }

  [[noreturn]] void fail(const std::string& field, const std::string& expected) const {
    throw ConfigError(source_ + ": field '" + field + "': expected " + expected);
  }
  [[noreturn]] void fail(const std::string& field, const std::string& expected,
                         const YAML::Node& got) const {
    std::string shown = got.IsScalar() ? "'" + got.Scalar() + "'"
                        : got.IsSequence() ? "a list of " + std::to_string(got.size())
                        : got.IsMap() ? std::string("a mapping")
                                      : std::string("nothing");
    throw ConfigError(source_ + ": field '" + field + "': expected " + expected + ", got " +
                      shown);
  }

 private:
  static bool isBool(const YAML::Node& n) {
    bool b;
    return n.Tag() != "!" && YAML::convert<bool>::decode(n, b) && n.Scalar() != "0" &&
           n.Scalar() != "1";
  }
  std::string name(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }
  YAML::Node get(const std::string& key, const std::string& expected) {
    used_.insert(key);
    YAML::Node n = node_[key];
    if (!n.IsDefined() || n.IsNull()) fail(name(key), expected + " (the field is missing)");
    return n;
  }

  YAML::Node node_;
  std::string path_;
  const std::string& source_;
  std::set<std::string> used_;
};

BoxLink readBox(Section s, double min_size) {
  BoxLink b;
  b.length_m = s.number("length_m", min_size, 10.0, true);
  b.width_m = s.number("width_m", min_size, 10.0, true);
  b.thickness_m = s.number("thickness_m", min_size, 10.0, true);
  b.mass_kg = s.number("mass_kg", 0.0, 1000.0, true);
  s.done();
  return b;
}

void readLimits(Section& s, const std::string& key, double& lo, double& hi) {
  const auto v = s.numbers<2>(key, -M_PI, M_PI);
  if (v[0] >= v[1]) s.fail(key, "[min, max] with min < max");
  lo = v[0];
  hi = v[1];
}

Config parseRoot(const YAML::Node& root, const std::string& source) {
  Config c;
  c.source = source;
  Section top(root, "", c.source);
  const int version = top.integer("format_version", 0, 1000);
  if (version != 1) top.fail("format_version", "1 (this build reads format 1)", root["format_version"]);

  {
    Section s = top.child("robot");
    c.robot.body = readBox(s.child("body"), 0.0);
    c.robot.thigh = readBox(s.child("thigh"), 0.0);
    c.robot.shank = readBox(s.child("shank"), 0.0);
    c.robot.hip_x_m = s.numbers<3>("hip_x_m", -5.0, 5.0);
    c.robot.hip_y_m = s.number("hip_y_m", 0.0, 5.0, true);
    c.robot.hip_z_m = s.number("hip_z_m", -5.0, 5.0);
    readLimits(s, "hip_limits_rad", c.robot.hip_min_rad, c.robot.hip_max_rad);
    readLimits(s, "knee_limits_rad", c.robot.knee_min_rad, c.robot.knee_max_rad);
    const double reach = c.robot.thigh.length_m + c.robot.shank.length_m;
    c.robot.stand_height_m = s.number("stand_height_m", 0.0, reach, true);
    s.done();
  }
  {
    Section s = top.child("ground");
    c.ground.kx_n_per_m = s.number("kx_n_per_m", 0.0, 1e9);
    c.ground.bx_n_s_per_m = s.number("bx_n_s_per_m", 0.0, 1e9);
    c.ground.ky_n_per_m = s.number("ky_n_per_m", 0.0, 1e9, true);
    c.ground.by_n_s_per_m = s.number("by_n_s_per_m", 0.0, 1e9);
    c.ground.clamp_normal = s.boolean("clamp_normal");
    c.ground.mu = s.number("mu", 0.0, 100.0);
    c.ground.model = s.choice("model", {"cvode", "explicit", "ode_soft_contact"});
    c.ground.cvode_rtol = s.number("cvode_rtol", 0.0, 0.1, true);
    c.ground.cvode_atol_m = s.number("cvode_atol_m", 0.0, 0.1, true);
    c.ground.link_collision = s.boolean("link_collision");
    s.done();
  }
  {
    Section s = top.child("joint_control");
    c.joint_control.hip_kp_n_m_per_rad = s.number("hip_kp_n_m_per_rad", 0.0, 1e6);
    c.joint_control.hip_kd_n_m_s_per_rad = s.number("hip_kd_n_m_s_per_rad", 0.0, 1e6);
    c.joint_control.knee_kp_n_m_per_rad = s.number("knee_kp_n_m_per_rad", 0.0, 1e6);
    c.joint_control.knee_kd_n_m_s_per_rad = s.number("knee_kd_n_m_s_per_rad", 0.0, 1e6);
    c.joint_control.torque_limit_n_m = s.number("torque_limit_n_m", 0.0, 1e6, true);
    c.joint_control.interpolation = s.choice("interpolation", {"hermite", "zero_velocity_cubic"}) == "hermite"
                                        ? Interpolation::Hermite
                                        : Interpolation::ZeroVelocityCubic;
    const std::string spring = s.choice("pd_spring", {"explicit", "trapezoidal", "implicit"});
    c.joint_control.pd_spring = spring == "explicit"      ? PdSpring::Explicit
                                : spring == "trapezoidal" ? PdSpring::Trapezoidal
                                                          : PdSpring::Implicit;
    s.done();
  }
  {
    Section s = top.child("simulator");
    c.simulator.physics_dt_s = s.number("physics_dt_s", 0.0, 0.1, true);
    c.simulator.contact_event_step_s = s.number("contact_event_step_s", 0.0, 0.1, true);
    c.simulator.state_publish_every = s.integer("state_publish_every", 1, 1000);
    c.simulator.target_timeout_s = s.number("target_timeout_s", 0.0, 60.0, true);
    c.simulator.hold_before_ramp_s = s.number("hold_before_ramp_s", 0.0, 60.0);
    c.simulator.ramp_to_stand_s = s.number("ramp_to_stand_s", 0.0, 60.0, true);
    c.simulator.gravity_m_per_s2 = s.number("gravity_m_per_s2", 0.0, 100.0);
    c.simulator.initial_drop_m = s.number("initial_drop_m", 0.0, 1.0);
    c.simulator.ode_stepper = s.choice("ode_stepper", {"step", "quickstep"});
    s.done();
  }
  {
    Section s = top.child("terrain");
    const std::string kind = s.choice("kind", {"flat", "slope", "steps", "heightfield"});
    c.terrain.kind = kind == "slope"         ? TerrainKind::Slope
                     : kind == "steps"       ? TerrainKind::Steps
                     : kind == "heightfield" ? TerrainKind::Heightfield
                                             : TerrainKind::Flat;
    // Steeper than 45 degrees the robot cannot stand on a Table 2.2 ground
    // (its tangential spring would carry more than its normal one).
    c.terrain.slope_pitch_deg = s.number("slope_pitch_deg", -45.0, 45.0);
    c.terrain.slope_roll_deg = s.number("slope_roll_deg", -45.0, 45.0);
    if (c.terrain.kind == TerrainKind::Flat && (c.terrain.slope_pitch_deg != 0 || c.terrain.slope_roll_deg != 0)) {
      s.fail("terrain.slope_pitch_deg and terrain.slope_roll_deg", "0 with kind flat (kind: slope tilts the ground)");
    }
    c.terrain.steps_pattern = s.choice("steps_pattern", {"stairs", "blocks"}) == "stairs" ? StepsPattern::Stairs
                                                                                           : StepsPattern::Blocks;
    // A riser higher than the swing's lift (0.05 m shipped) is a wall.
    c.terrain.steps_height_m = s.number("steps_height_m", -0.2, 0.2);
    c.terrain.steps_first_m = s.number("steps_first_m", -100.0, 100.0);
    c.terrain.steps_spacing_m = s.number("steps_spacing_m", 0.0, 100.0, true);
    c.terrain.steps_count = s.integer("steps_count", 0, 1000);
    c.terrain.steps_edge_m = s.number("steps_edge_m", 0.0, 0.5, true);
    if (c.terrain.steps_edge_m >= c.terrain.steps_spacing_m) {
      s.fail("terrain.steps_edge_m", "shorter than terrain.steps_spacing_m (each riser ends before the next edge)");
    }
    c.terrain.heightfield_rms_m = s.number("heightfield_rms_m", 0.0, 0.1);
    c.terrain.heightfield_correlation_m = s.number("heightfield_correlation_m", 0.0, 100.0, true);
    c.terrain.heightfield_seed = s.integer("heightfield_seed", 0, 2147483647);
    c.terrain.heightfield_flat_until_m = s.number("heightfield_flat_until_m", -100.0, 100.0);
    c.terrain.heightfield_file = s.text("heightfield_file");
    if (!c.terrain.heightfield_file.empty()) {
      std::string path = c.terrain.heightfield_file;
      const std::size_t slash = c.source.rfind('/');
      if (path[0] != '/' && slash != std::string::npos) path = c.source.substr(0, slash + 1) + path;
      c.terrain.heightfield_file = path;
      c.terrain.heightfield_grid = readHeightfieldGrid(path, c.source);
    }
    s.done();
  }
  {
    Section s = top.child("controller");
    c.controller.rate_hz = s.number("rate_hz", 1.0, 10000.0);
    c.controller.stats_period_s = s.number("stats_period_s", 0.01, 3600.0);
    c.controller.state_timeout_s = s.number("state_timeout_s", 0.0, 3600.0, true);
    c.controller.gait_command_min_interval_s = s.number("gait_command_min_interval_s", 0.0, 60.0);
    {
      Section f = s.child("feedback");
      const std::string law = f.choice("law", {"open_loop", "tegotae", "phase_reset", "surface"});
      c.controller.feedback.law = law == "tegotae"       ? FeedbackLaw::Tegotae
                                  : law == "phase_reset" ? FeedbackLaw::PhaseReset
                                  : law == "surface"     ? FeedbackLaw::Surface
                                                         : FeedbackLaw::OpenLoop;
      c.controller.feedback.tegotae_sigma_rad_per_s = f.number("tegotae_sigma_rad_per_s", 0.0, 100.0);
      c.controller.feedback.phase_reset_gain = f.number("phase_reset_gain", 0.0, 1.0);
      c.controller.feedback.surface_gain = f.number("surface_gain", 0.0, 1.0);
      c.controller.feedback.surface_release_stance_fraction = f.number("surface_release_stance_fraction", 0.01, 0.5);
      c.controller.feedback.surface_press_below_load_fraction =
          f.number("surface_press_below_load_fraction", 0.01, 1.0);
      c.controller.feedback.surface_press_speed_damper_loads = f.number("surface_press_speed_damper_loads", 0.0, 10.0);
      f.done();
    }
    {
      Section st = s.child("steering");
      c.controller.steering.heading_gain_per_rad = st.number("heading_gain_per_rad", 0.0, 100.0);
      c.controller.steering.max_differential = st.number("max_differential", 0.0, 1.0);
      c.controller.steering.max_turn_rate_rad_s = st.number("max_turn_rate_rad_s", 0.0, 10.0);
      st.done();
    }
    s.done();
  }
  {
    Section s = top.child("gait");
    c.gait.stride_a_m = s.number("stride_a_m", 0.0, 1.0);
    c.gait.swing_height_b_m = s.number("swing_height_b_m", 0.0, 1.0);
    c.gait.stance_depth_b2_m = s.number("stance_depth_b2_m", 0.0, 1.0);
    c.gait.stance_profile = s.choice("stance_profile", {"constant_speed", "ellipse"}) == "ellipse"
                                ? StanceProfile::Ellipse
                                : StanceProfile::ConstantSpeed;
    c.gait.period_s = s.number("period_s", 0.01, 100.0);
    c.gait.coupling_k = s.number("coupling_k", 0.0, 1000.0);
    c.gait.transition_s = s.number("transition_s", 0.0, 100.0);
    {
      Section d = s.child("duty_factor");
      c.gait.duty_factor[0] = d.number("tripod", 0.0, 1.0, true);
      c.gait.duty_factor[1] = d.number("ripple", 0.0, 1.0, true);
      c.gait.duty_factor[2] = d.number("wave", 0.0, 1.0, true);
      for (double beta : c.gait.duty_factor) {
        if (beta >= 1.0) d.fail("gait.duty_factor", "values below 1 (a leg must swing)");
      }
      d.done();
    }
    {
      Section f = s.child("foot_path");
      FootPathShapeParams& shape = c.gait.foot_path;
      shape.surface_offset_fraction = f.number("surface_offset_fraction", 0.0, 10.0);
      shape.lift_ramp_cycle_fraction = f.number("lift_ramp_cycle_fraction", 0.0, 1.0, true);
      shape.lift_shape_b = f.integer("lift_shape_b", 3, 100);
      shape.touchdown_ramp_cycle_fraction = f.number("touchdown_ramp_cycle_fraction", 0.0, 1.0, true);
      shape.landing_speed_m_per_s = f.number("landing_speed_m_per_s", 0.0, 10.0, true);
      shape.full_lift_swing_fraction = f.number("full_lift_swing_fraction", 0.0, 1.0, true);
      shape.ramp_floor_period_s = f.number("ramp_floor_period_s", 0.0, 100.0);
      {
        Section dip = f.child("early_stance_dip_m");
        shape.early_stance_dip_m[0] = dip.number("tripod", 0.0, 0.1);
        shape.early_stance_dip_m[1] = dip.number("ripple", 0.0, 0.1);
        shape.early_stance_dip_m[2] = dip.number("wave", 0.0, 0.1);
        dip.done();
      }
      shape.early_stance_dip_cycle_fraction = f.number("early_stance_dip_cycle_fraction", 0.0, 1.0, true);
      {
        Section b = f.child("backward");
        shape.backward.surface_offset_fraction = b.number("surface_offset_fraction", 0.0, 10.0);
        shape.backward.lift_ramp_cycle_fraction = b.number("lift_ramp_cycle_fraction", 0.0, 1.0, true);
        shape.backward.stance_shift_m = b.number("stance_shift_m", -0.5, 0.5);
        b.done();
      }
      f.done();
    }
    Gait g = Gait::Tripod;
    parseGaitName(s.choice("initial_gait", {"tripod", "ripple", "wave", "stand"}), g);
    c.gait.initial_gait = g;
    s.done();
  }
  {
    Section s = top.child("dmp");
    c.dmp.alpha_z = s.number("alpha_z", 0.0, 1e4, true);
    c.dmp.beta_z = s.number("beta_z", 0.0, 1e4, true);
    s.done();
  }
  {
    Section s = top.child("elanfis");
    c.elanfis.rules = s.integer("rules", 1, 500);
    c.elanfis.membership = s.choice("membership", {"von_mises", "bell"});
    c.elanfis.center_jitter = s.number("center_jitter", 0.0, 0.5);
    c.elanfis.width_min = s.number("width_min", 0.0, 1e4, true);
    c.elanfis.width_max = s.number("width_max", 0.0, 1e4, true);
    if (c.elanfis.width_max < c.elanfis.width_min) s.fail("width_max", "a number >= width_min");
    c.elanfis.bell_exponent_min = s.number("bell_exponent_min", 0.0, 100.0, true);
    c.elanfis.bell_exponent_max = s.number("bell_exponent_max", 0.0, 100.0, true);
    if (c.elanfis.bell_exponent_max < c.elanfis.bell_exponent_min) {
      s.fail("bell_exponent_max", "a number >= bell_exponent_min");
    }
    c.elanfis.ridge = s.number("ridge", 0.0, 1e6);
    c.elanfis.draws = s.integer("draws", 1, 1000);
    c.elanfis.seed = static_cast<unsigned>(s.integer("seed", 0, 2147483647));
    s.done();
  }
  top.done();
  return c;
}

}  // namespace

Config parseConfig(const std::string& yaml_text, const std::string& source_name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source_name + ": not valid YAML (line " + std::to_string(e.mark.line + 1) +
                      "): " + e.msg);
  }
  try {
    return parseRoot(root, source_name);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source_name + ": " + e.msg);
  }
}

Config loadConfig(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open the config file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parseConfig(buffer.str(), path);
}

}  // namespace hexapod
