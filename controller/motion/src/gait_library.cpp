#include "hexapod/motion/gait_library.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "hexapod/kinematics.hpp"
#include "text_io.hpp"

namespace hexapod::motion {

namespace {

constexpr double kTrainingOffsetsTicks[] = {0.0, 0.5};
constexpr double kValidationOffsetsTicks[] = {0.25, 0.75};
constexpr Gait kWalkingGaits[] = {Gait::Tripod, Gait::Ripple, Gait::Wave};

double standingAngle(const Config& config, int joint) {
  const LegAngles stand = standingPose(config.robot);
  return joint == kHip ? stand.hip : stand.knee;
}

void checkJointLimits(const Config& config, Gait gait, WalkDirection direction, int joint, const Eigen::VectorXd& q) {
  const double lo = joint == kHip ? config.robot.hip_min_rad : config.robot.knee_min_rad;
  const double hi = joint == kHip ? config.robot.hip_max_rad : config.robot.knee_max_rad;
  if (q.minCoeff() < lo || q.maxCoeff() > hi) {
    std::ostringstream msg;
    msg << config.source << ": the " << gaitName(gait)
        << (direction == WalkDirection::Backward ? " backward" : "") << " demonstration's " << jointName(joint)
        << " angle spans ["
        << q.minCoeff() << ", " << q.maxCoeff() << "] rad, outside robot." << jointName(joint) << "_limits_rad [" << lo
        << ", " << hi << "]; reduce gait.stride_a_m or gait.swing_height_b_m";
    throw std::runtime_error(msg.str());
  }
}

// A refinable field: its range as the config loader has it (config.cpp).
struct RefinableField {
  const char* path;
  double min, max;
  bool min_exclusive, integer;
  void (*set)(Config&, int gait, double);
};

const RefinableField kRefinableFields[] = {
    {"gait.swing_height_b_m", 0.0, 1.0, false, false, [](Config& c, int, double v) { c.gait.swing_height_b_m = v; }},
    {"gait.stance_depth_b2_m", 0.0, 1.0, false, false, [](Config& c, int, double v) { c.gait.stance_depth_b2_m = v; }},
    {"gait.foot_path.surface_offset_fraction", 0.0, 10.0, false, false,
     [](Config& c, int, double v) { c.gait.foot_path.surface_offset_fraction = v; }},
    {"gait.foot_path.lift_ramp_cycle_fraction", 0.0, 1.0, true, false,
     [](Config& c, int, double v) { c.gait.foot_path.lift_ramp_cycle_fraction = v; }},
    {"gait.foot_path.lift_shape_b", 3.0, 100.0, false, true,
     [](Config& c, int, double v) { c.gait.foot_path.lift_shape_b = static_cast<int>(v); }},
    {"gait.foot_path.touchdown_ramp_cycle_fraction", 0.0, 1.0, true, false,
     [](Config& c, int, double v) { c.gait.foot_path.touchdown_ramp_cycle_fraction = v; }},
    {"gait.foot_path.landing_speed_m_per_s", 0.0, 10.0, true, false,
     [](Config& c, int, double v) { c.gait.foot_path.landing_speed_m_per_s = v; }},
    {"gait.foot_path.full_lift_swing_fraction", 0.0, 1.0, true, false,
     [](Config& c, int, double v) { c.gait.foot_path.full_lift_swing_fraction = v; }},
    {"gait.foot_path.early_stance_dip_m", 0.0, 0.1, false, false,
     [](Config& c, int g, double v) { c.gait.foot_path.early_stance_dip_m[static_cast<std::size_t>(g)] = v; }},
    {"gait.foot_path.early_stance_dip_cycle_fraction", 0.0, 1.0, true, false,
     [](Config& c, int, double v) { c.gait.foot_path.early_stance_dip_cycle_fraction = v; }},
};

}  // namespace

Config FootPathRefinement::applied(const Config& config, Gait gait) const {
  if (gait == Gait::Stand) throw std::invalid_argument("FootPathRefinement: Stand has no foot path");
  Config out = config;
  for (const auto& [path, value] : fields) {
    const RefinableField* field = nullptr;
    for (const RefinableField& f : kRefinableFields) {
      if (path == f.path) field = &f;
    }
    std::ostringstream why;
    if (field == nullptr) {
      why << "refine " << gaitName(gait) << ": '" << path << "' is not a refinable field (";
      for (const RefinableField& f : kRefinableFields) why << (&f == kRefinableFields ? "" : ", ") << f.path;
      why << ")";
    } else if (!std::isfinite(value) || value < field->min || value > field->max ||
               (field->min_exclusive && value <= field->min)) {
      why << "refine " << gaitName(gait) << " " << path << ": " << value << " is outside "
          << (field->min_exclusive ? "(" : "[") << field->min << ", " << field->max << "]";
    } else if (field->integer && value != std::floor(value)) {
      why << "refine " << gaitName(gait) << " " << path << ": " << value << " is not an integer";
    }
    if (!why.str().empty()) throw std::invalid_argument(why.str());
    field->set(out, static_cast<int>(gait), value);
  }
  return out;
}

const char* jointName(int joint) { return joint == kHip ? "hip" : "knee"; }

ForcingTrainingData forcingTrainingData(const Config& config, Gait gait, int joint, WalkDirection direction) {
  const FootPathParams path = FootPathParams::fromConfig(config, gait, direction);
  const LegGeometry leg = LegGeometry::fromConfig(config.robot);
  ForcingTrainingData data;
  data.tau = tauForPeriod(config.gait.period_s);
  data.goal = standingAngle(config, joint);
  const DmpGains gains{config.dmp.alpha_z, config.dmp.beta_z};
  auto collect = [&](const double* offsets, int count, Eigen::VectorXd& phases, Eigen::VectorXd& targets) {
    std::vector<LegDemonstration> demos;
    for (int i = 0; i < count; ++i) {
      demos.push_back(sampleDemonstration(path, leg, config.gait.period_s, config.controller.rate_hz, offsets[i]));
    }
    const Eigen::Index n = demos[0].hip.q.size();
    phases.resize(n * count);
    targets.resize(n * count);
    for (int i = 0; i < count; ++i) {
      const JointDemonstration& j = demos[i].joint(joint);
      checkJointLimits(config, gait, direction, joint, j.q);
      phases.segment(i * n, n) = j.phase;
      targets.segment(i * n, n) = forcingTarget(gains, data.tau, data.goal, demos[i].dt_s, j.q);
      data.dt = demos[i].dt_s;
    }
  };
  collect(kTrainingOffsetsTicks, 2, data.phase, data.target);
  collect(kValidationOffsetsTicks, 2, data.validation_phase, data.validation_target);
  return data;
}

double demonstratedJointAngle(const Config& config, Gait gait, int joint, double phase, WalkDirection direction) {
  const LegAngles q = legAnglesAt(FootPathParams::fromConfig(config, gait, direction),
                                  LegGeometry::fromConfig(config.robot), phase);
  return joint == kHip ? q.hip : q.knee;
}

std::uint32_t elanfisSeed(const Config& config, Gait gait, WalkDirection direction) {
  // Draws use seed, seed+1, ... (at most 1000 draws): keep the gaits' and the
  // directions' ranges apart. Forward is the seed it always was.
  const auto set = static_cast<std::uint32_t>(gait) +
                   (direction == WalkDirection::Backward ? static_cast<std::uint32_t>(kNumWalkingGaits) : 0u);
  return config.elanfis.seed + 1000u * set;
}

std::pair<RhythmicDmp, RhythmicDmp> trainJointDmps(const Config& config, Gait gait, WalkDirection direction,
                                                   std::vector<ElanfisFitReport>* reports,
                                                   const FootPathRefinement& refinement) {
  if (!refinement.empty()) return trainJointDmps(refinement.applied(config, gait), gait, direction, reports);
  const ForcingTrainingData hip = forcingTrainingData(config, gait, kHip, direction);
  const ForcingTrainingData knee = forcingTrainingData(config, gait, kKnee, direction);
  // Hip and knee run on the same phase samples, so they can share one premise.
  Eigen::MatrixXd targets(hip.target.size(), 2), validation(hip.validation_target.size(), 2);
  targets << hip.target, knee.target;
  validation << hip.validation_target, knee.validation_target;
  std::vector<Elanfis> models = Elanfis::fitShared(config.elanfis, elanfisSeed(config, gait, direction), hip.phase,
                                                   targets, hip.validation_phase, validation, reports);
  const DmpGains gains{config.dmp.alpha_z, config.dmp.beta_z};
  return {RhythmicDmp(gains, hip.tau, hip.goal, std::make_unique<Elanfis>(std::move(models[0]))),
          RhythmicDmp(gains, knee.tau, knee.goal, std::make_unique<Elanfis>(std::move(models[1])))};
}

GaitDmps trainGaitDmps(const Config& config, Gait gait, std::vector<ElanfisFitReport>* reports,
                       const FootPathRefinement& refinement) {
  auto forward = trainJointDmps(config, gait, WalkDirection::Forward, reports, refinement);
  auto backward = trainJointDmps(config, gait, WalkDirection::Backward, reports, refinement);
  return {gait, config.gait.duty_factor[static_cast<int>(gait)], std::move(forward.first), std::move(forward.second),
          std::move(backward.first), std::move(backward.second)};
}

GaitLibrary GaitLibrary::train(const Config& config, const GaitRefinements& refinements,
                               const GaitSelection& selection) {
  std::vector<std::optional<GaitDmps>> gaits;
  for (Gait g : kWalkingGaits) {
    const auto index = static_cast<std::size_t>(g);
    gaits.push_back(selection[index] ? std::optional<GaitDmps>(trainGaitDmps(config, g, nullptr, refinements[index]))
                                     : std::nullopt);
  }
  GaitLibrary library(std::move(gaits));
  library.config_ = config;
  library.refinements_ = refinements;
  return library;
}

bool GaitLibrary::has(Gait gait) const {
  const auto index = static_cast<std::size_t>(gait);
  return gait != Gait::Stand && index < gaits_.size() && gaits_[index].has_value();
}

const GaitDmps& GaitLibrary::dmps(Gait gait) const {
  if (gait == Gait::Stand) throw std::invalid_argument("GaitLibrary::dmps: Stand has no DMPs");
  if (!has(gait)) throw std::invalid_argument(std::string("GaitLibrary::dmps: ") + gaitName(gait) + " was not trained");
  return *gaits_[static_cast<std::size_t>(gait)];
}

std::vector<FitSummary> GaitLibrary::evaluate(const Config& config) const {
  std::vector<FitSummary> out;
  const double dt = 1.0 / config.controller.rate_hz;
  // Forward gaits first, as before the backward sets existed, then the backward ones.
  for (WalkDirection direction : {WalkDirection::Forward, WalkDirection::Backward}) {
    for (const std::optional<GaitDmps>& trained : gaits_) {
      if (!trained) continue;
      const GaitDmps& g = *trained;
      for (int joint : {kHip, kKnee}) {
        const RhythmicDmp& dmp = g.joint(joint, direction);
        const Gait gait = g.gait;
        auto demo = [&](double phase) { return demonstratedJointAngle(config, gait, joint, phase, direction); };
        // Start on the demonstrated cycle at a phase that is no training sample.
        const double start_phase = 0.37;
        const double tau = dmp.tauDemo();
        const double eps = 1e-6;
        const DmpState start{demo(start_phase),
                             tau * (demo(start_phase + eps) - demo(start_phase - eps)) / (2 * eps)};
        const ReproductionError e = measureReproduction(dmp, demo, tau, dt, start_phase, start, 6, 2);
        const ForcingTrainingData data = forcingTrainingData(config, gait, joint, direction);
        const double f_rms = std::sqrt((dmp.forcingTerm().predict(data.validation_phase) - data.validation_target)
                                           .squaredNorm() /
                                       static_cast<double>(data.validation_target.size()));
        out.push_back({gait, joint, f_rms, e.rms_rad, e.max_abs_rad, direction});
      }
    }
  }
  return out;
}

// ---- File form ----------------------------------------------------------------

namespace {

const char* profileName(StanceProfile p) { return p == StanceProfile::Ellipse ? "ellipse" : "constant_speed"; }

// One config value that training reads, under its config path.
struct RecordedInput {
  enum class Kind { Number, Integer, Word };
  std::string field;
  Kind kind;
  double number = 0;  // Number and Integer
  std::string word;   // Word
};

RecordedInput number(std::string field, double v) { return {std::move(field), RecordedInput::Kind::Number, v, {}}; }
RecordedInput integer(std::string field, long v) {
  return {std::move(field), RecordedInput::Kind::Integer, static_cast<double>(v), {}};
}
RecordedInput word(std::string field, std::string v) {
  return {std::move(field), RecordedInput::Kind::Word, 0, std::move(v)};
}

// Every config value that training reads (forcingTrainingData, trainGaitDmps
// and what they call: FootPathParams::fromConfig, LegGeometry, standingPose,
// checkJointLimits, Elanfis::fitShared, elanfisSeed), so that the file says
// what shaped it and load() can refuse a library trained for another config.
// Add a field here when training starts reading one (and bump kFormatVersion);
// tests/python/test_gait_library_inputs.py changes every config field in turn
// and fails if one that changes the trained library is not recorded here.
// `version`: the inputs a file of that version records (2 lacks the backward
// walk's gait.foot_path.backward fields, which only the backward DMPs read; 2
// and 3 lack gait.foot_path.ramp_floor_period_s, which load() checks itself).
std::vector<RecordedInput> trainingInputs(const Config& c, int version = GaitLibrary::kFormatVersion) {
  const char* gaits[] = {"tripod", "ripple", "wave"};
  std::vector<RecordedInput> in = {
      number("controller.rate_hz", c.controller.rate_hz),
      number("robot.body.mass_kg", c.robot.body.mass_kg),
      number("robot.thigh.length_m", c.robot.thigh.length_m),
      number("robot.thigh.mass_kg", c.robot.thigh.mass_kg),
      number("robot.shank.length_m", c.robot.shank.length_m),
      number("robot.shank.mass_kg", c.robot.shank.mass_kg),
      number("robot.hip_limits_rad[0]", c.robot.hip_min_rad),
      number("robot.hip_limits_rad[1]", c.robot.hip_max_rad),
      number("robot.knee_limits_rad[0]", c.robot.knee_min_rad),
      number("robot.knee_limits_rad[1]", c.robot.knee_max_rad),
      number("robot.stand_height_m", c.robot.stand_height_m),
      number("ground.ky_n_per_m", c.ground.ky_n_per_m),
      number("simulator.gravity_m_per_s2", c.simulator.gravity_m_per_s2),
      number("gait.stride_a_m", c.gait.stride_a_m),
      number("gait.swing_height_b_m", c.gait.swing_height_b_m),
      number("gait.stance_depth_b2_m", c.gait.stance_depth_b2_m),
      word("gait.stance_profile", profileName(c.gait.stance_profile)),
      number("gait.period_s", c.gait.period_s),
  };
  for (int g = 0; g < kNumWalkingGaits; ++g) {
    in.push_back(number(std::string("gait.duty_factor.") + gaits[g], c.gait.duty_factor[g]));
  }
  const FootPathShapeParams& f = c.gait.foot_path;
  in.push_back(number("gait.foot_path.surface_offset_fraction", f.surface_offset_fraction));
  in.push_back(number("gait.foot_path.lift_ramp_cycle_fraction", f.lift_ramp_cycle_fraction));
  in.push_back(integer("gait.foot_path.lift_shape_b", f.lift_shape_b));
  in.push_back(number("gait.foot_path.touchdown_ramp_cycle_fraction", f.touchdown_ramp_cycle_fraction));
  in.push_back(number("gait.foot_path.landing_speed_m_per_s", f.landing_speed_m_per_s));
  in.push_back(number("gait.foot_path.full_lift_swing_fraction", f.full_lift_swing_fraction));
  if (version >= 4) in.push_back(number("gait.foot_path.ramp_floor_period_s", f.ramp_floor_period_s));
  for (int g = 0; g < kNumWalkingGaits; ++g) {
    in.push_back(number(std::string("gait.foot_path.early_stance_dip_m.") + gaits[g], f.early_stance_dip_m[g]));
  }
  in.push_back(number("gait.foot_path.early_stance_dip_cycle_fraction", f.early_stance_dip_cycle_fraction));
  if (version >= 3) {
    in.push_back(number("gait.foot_path.backward.surface_offset_fraction", f.backward.surface_offset_fraction));
    in.push_back(number("gait.foot_path.backward.lift_ramp_cycle_fraction", f.backward.lift_ramp_cycle_fraction));
    in.push_back(number("gait.foot_path.backward.stance_shift_m", f.backward.stance_shift_m));
  }
  const ElanfisParams& e = c.elanfis;
  const std::vector<RecordedInput> rest = {
      number("dmp.alpha_z", c.dmp.alpha_z),
      number("dmp.beta_z", c.dmp.beta_z),
      integer("elanfis.rules", e.rules),
      word("elanfis.membership", e.membership),
      number("elanfis.center_jitter", e.center_jitter),
      number("elanfis.width_min", e.width_min),
      number("elanfis.width_max", e.width_max),
      number("elanfis.bell_exponent_min", e.bell_exponent_min),
      number("elanfis.bell_exponent_max", e.bell_exponent_max),
      number("elanfis.ridge", e.ridge),
      integer("elanfis.draws", e.draws),
      integer("elanfis.seed", static_cast<long>(e.seed)),
  };
  in.insert(in.end(), rest.begin(), rest.end());
  return in;
}

std::string text(const RecordedInput& r) {
  if (r.kind == RecordedInput::Kind::Word) return r.word;
  if (r.kind == RecordedInput::Kind::Integer) return std::to_string(static_cast<long>(r.number));
  // The fewest digits that read back as the same double (0.15, not
  // 0.14999999999999999): the value is exact and the file stays readable.
  for (int digits = 15;; ++digits) {
    std::ostringstream s;
    s << std::setprecision(digits) << r.number;
    if (digits == 17 || std::strtod(s.str().c_str(), nullptr) == r.number) return s.str();
  }
}

bool sameValue(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(b)); }

// As short as tells the two apart.
std::pair<std::string, std::string> shown(double a, double b) {
  for (int digits : {10, 17}) {
    std::ostringstream x, y;
    x << std::setprecision(digits) << a;
    y << std::setprecision(digits) << b;
    if (x.str() != y.str() || digits == 17) return {x.str(), y.str()};
  }
  return {};
}

// A joint's name in the file: "hip", "knee", "hip_backward", "knee_backward".
std::string fileJointName(int joint, WalkDirection direction) {
  return std::string(jointName(joint)) + (direction == WalkDirection::Backward ? "_backward" : "");
}

std::string retrainWith(const Config& config) {
  return "retrain with tools/hexapod train --config " + config.source + " (hexapod-train)";
}

}  // namespace

void GaitLibrary::requireEveryGait(const char* caller) const {
  for (Gait g : kWalkingGaits) {
    if (!has(g)) {
      throw std::logic_error(std::string(caller) + ": not trained for " + gaitName(g) +
                             "; a library file holds every walking gait");
    }
  }
}

void GaitLibrary::write(std::ostream& out) const {
  requireEveryGait("GaitLibrary::write");
  out << "hexapod-gait-library " << kFormatVersion << "\n";
  out << "# Trained DMPs (hip and knee, shared by all legs) for tripod, ripple, wave, forward and backward.\n";
  // Who wrote the file is not the library's to know (hexapod-train, tools/hexapod learn).
  out << "# Trained from " << config_.source << "; docs/motion.md explains the fields.\n";
  out << "# Every config value the training read, by its config path:\n";
  for (const RecordedInput& r : trainingInputs(config_)) out << r.field << ' ' << text(r) << "\n";
  bool refined = false;
  for (Gait g : kWalkingGaits) {
    for (const auto& [field, value] : refinements_[static_cast<std::size_t>(g)].fields) {
      if (!refined) {
        out << "# Learned refinements (tools/hexapod learn): these values replaced the config's above\n"
               "# in the named gait's demonstration only (FootPathRefinement, gait_library.hpp).\n";
        refined = true;
      }
      out << "refine " << gaitName(g) << ' ' << field << ' ' << text(number(field, value)) << "\n";
    }
  }
  out << std::setprecision(17);
  for (const std::optional<GaitDmps>& trained : gaits_) {
    const GaitDmps& g = *trained;
    out << "gait " << gaitName(g.gait) << "\n";
    for (WalkDirection direction : {WalkDirection::Forward, WalkDirection::Backward}) {
      for (int joint : {kHip, kKnee}) {
        const RhythmicDmp& dmp = g.joint(joint, direction);
        out << "joint " << fileJointName(joint, direction) << "\n";
        out << "tau_s " << dmp.tauDemo() << "\n";
        out << "goal_rad " << dmp.goal() << "\n";
        dmp.forcingTerm().write(out);
      }
    }
  }
  out << "end\n";
}

void GaitLibrary::save(const std::string& path) const {
  requireEveryGait("GaitLibrary::save");  // before the file is opened: no empty file is left
  std::ofstream file(path);
  if (!file) throw std::runtime_error(path + ": cannot open for writing");
  write(file);
  file.close();
  if (!file) throw std::runtime_error(path + ": write failed");
}

GaitLibrary GaitLibrary::load(const std::string& path, const Config& config) {
  std::ifstream file(path);
  if (!file) throw std::runtime_error(path + ": cannot open the gait library");
  int line = 0;
  detail::TextReader reader(file, path, line);
  const auto header = reader.next("the header 'hexapod-gait-library " + std::to_string(kFormatVersion) + "'");
  if (header.size() != 2 || header[0] != "hexapod-gait-library") {
    reader.fail("not a gait library (expected the header 'hexapod-gait-library <version>')");
  }
  const int version = reader.toInteger(header[1], "format version");
  if (version < kOldestReadableVersion || version > kFormatVersion) {
    reader.fail("format version " + header[1] + " is not supported (this build reads " +
                std::to_string(kOldestReadableVersion) + " to " + std::to_string(kFormatVersion) + ")" +
                (version < kFormatVersion
                     ? ": the library was written by an older hexapod-train and does not record every input that "
                       "shaped it; "
                     : ": ") +
                retrainWith(config));
  }
  // A recorded value against the config's: the message names the field by its config path.
  auto mismatch = [&](const std::string& field, const std::string& in_file, const std::string& in_config) {
    reader.fail(field + ": library " + in_file + ", config " + in_config + "; " + retrainWith(config));
  };
  // Trained before the ramp floor, an older file holds the ramps of their
  // cycle fractions, which a floor above the period would have stretched.
  if (version < 4 && config.gait.foot_path.ramp_floor_period_s > config.gait.period_s) {
    std::ostringstream floor;
    floor << config.gait.foot_path.ramp_floor_period_s << " (above gait.period_s " << config.gait.period_s
          << ": its ramps are stretched)";
    mismatch("gait.foot_path.ramp_floor_period_s", "format " + std::to_string(version) + ", trained without it",
             floor.str());
  }

  // The recorded inputs, in the order written, up to the first gait.
  const std::vector<RecordedInput> expected = trainingInputs(config, version);
  std::vector<std::string> tokens = reader.next("the recorded inputs");
  for (const RecordedInput& want : expected) {
    if (tokens[0] != want.field) {
      reader.fail("expected the recorded input '" + want.field + "', found '" + tokens[0] +
                  "' (a library that does not record every input is refused); " + retrainWith(config));
    }
    if (tokens.size() != 2) {
      reader.fail("'" + want.field + "' needs 1 value, found " + std::to_string(tokens.size() - 1));
    }
    const std::string& value = tokens[1];
    switch (want.kind) {
      case RecordedInput::Kind::Word:
        if (value != want.word) mismatch(want.field, value, want.word);
        break;
      case RecordedInput::Kind::Integer: {
        // Not TextReader::toInteger: elanfis.seed goes up to 2^31 - 1.
        char* end = nullptr;
        errno = 0;
        const long long v = std::strtoll(value.c_str(), &end, 10);
        if (*end != '\0' || errno == ERANGE) reader.fail(want.field + ": '" + value + "' is not an integer");
        if (v != static_cast<long long>(want.number)) mismatch(want.field, value, text(want));
        break;
      }
      case RecordedInput::Kind::Number: {
        const double v = reader.toNumber(value, want.field);
        if (!sameValue(v, want.number)) {
          const auto [a, b] = shown(v, want.number);
          mismatch(want.field, a, b);
        }
        break;
      }
    }
    tokens = reader.next("'gait tripod'");
  }

  // The learned refinements, if any (after the inputs, as write() puts them).
  GaitRefinements refinements;
  while (tokens[0] == "refine") {
    if (tokens.size() != 4) reader.fail("refine needs a gait, a field and a value");
    Gait g = Gait::Stand;
    if (!parseGaitName(tokens[1], g) || g == Gait::Stand) reader.fail("refine: unknown gait '" + tokens[1] + "'");
    FootPathRefinement& r = refinements[static_cast<std::size_t>(g)];
    for (const auto& [field, value] : r.fields) {
      if (field == tokens[2]) reader.fail("refine " + tokens[1] + " " + tokens[2] + " given twice");
    }
    r.fields.emplace_back(tokens[2], reader.toNumber(tokens[3], tokens[2]));
    try {
      (void)r.applied(config, g);
    } catch (const std::invalid_argument& e) {
      reader.fail(e.what());
    }
    tokens = reader.next("'gait tripod'");
  }

  const double tau_config = tauForPeriod(config.gait.period_s);
  std::vector<std::optional<GaitDmps>> gaits;
  for (Gait expected_gait : kWalkingGaits) {
    const std::string name = gaitName(expected_gait);
    if (gaits.size() > 0) tokens = reader.next("'gait " + name + "'");
    if (tokens.size() != 2 || tokens[0] != "gait") {
      reader.fail("expected 'gait " + name + "', found '" + tokens[0] + "'");
    }
    if (tokens[1] != name) reader.fail("gait: expected " + name + ", found " + tokens[1]);
    std::vector<RhythmicDmp> joints;
    // Version 2 holds the forward DMPs only; the backward ones are trained below.
    const int directions = version >= 3 ? kNumWalkDirections : 1;
    for (int set = 0; set < 2 * directions; ++set) {
      const int joint = set % 2;
      const auto direction = static_cast<WalkDirection>(set / 2);
      const std::string want = fileJointName(joint, direction);
      const std::string jname = reader.word("joint");
      if (jname != want) reader.fail("joint: expected " + want + ", found " + jname);
      // tau and the centre derive from the recorded inputs; a file that
      // contradicts them was edited, not trained.
      const double tau = reader.number("tau_s");
      if (!sameValue(tau, tau_config)) {
        const auto [a, b] = shown(tau, tau_config);
        mismatch(name + " " + jname + " tau_s (gait.period_s / 2 pi)", a, b);
      }
      const double goal = reader.number("goal_rad");
      if (!sameValue(goal, standingAngle(config, joint))) {
        const auto [a, b] = shown(goal, standingAngle(config, joint));
        mismatch(name + " " + jname + " goal_rad (the standing pose of robot.stand_height_m)", a, b);
      }
      std::unique_ptr<FunctionApproximator> forcing = readFunctionApproximator(file, path, line);
      if (forcing->basisCount() != config.elanfis.rules) {
        mismatch(name + " " + jname + " rule count (elanfis.rules)", std::to_string(forcing->basisCount()),
                 std::to_string(config.elanfis.rules));
      }
      joints.emplace_back(DmpGains{config.dmp.alpha_z, config.dmp.beta_z}, tau, goal, std::move(forcing));
    }
    if (directions == 1) {
      // A version 2 file records every input that shapes the forward training
      // and its refinements, all checked above; the backward DMPs are trained
      // from them and the config's gait.foot_path.backward (which version 2
      // did not have), as a library trained from this config would hold them.
      auto backward = trainJointDmps(config, expected_gait, WalkDirection::Backward, nullptr,
                                     refinements[static_cast<std::size_t>(expected_gait)]);
      joints.push_back(std::move(backward.first));
      joints.push_back(std::move(backward.second));
    }
    gaits.push_back(GaitDmps{expected_gait, config.gait.duty_factor[static_cast<int>(expected_gait)],
                             std::move(joints[0]), std::move(joints[1]), std::move(joints[2]),
                             std::move(joints[3])});
  }
  reader.expect("end", 0);
  GaitLibrary library(std::move(gaits));
  library.config_ = config;
  library.refinements_ = std::move(refinements);
  return library;
}

}  // namespace hexapod::motion
