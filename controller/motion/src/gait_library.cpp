#include "hexapod/motion/gait_library.hpp"

#include <cmath>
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

void checkJointLimits(const Config& config, Gait gait, int joint, const Eigen::VectorXd& q) {
  const double lo = joint == kHip ? config.robot.hip_min_rad : config.robot.knee_min_rad;
  const double hi = joint == kHip ? config.robot.hip_max_rad : config.robot.knee_max_rad;
  if (q.minCoeff() < lo || q.maxCoeff() > hi) {
    std::ostringstream msg;
    msg << config.source << ": the " << gaitName(gait) << " demonstration's " << jointName(joint) << " angle spans ["
        << q.minCoeff() << ", " << q.maxCoeff() << "] rad, outside robot." << jointName(joint) << "_limits_rad [" << lo
        << ", " << hi << "]; reduce gait.stride_a_m or gait.swing_height_b_m";
    throw std::runtime_error(msg.str());
  }
}

}  // namespace

const char* jointName(int joint) { return joint == kHip ? "hip" : "knee"; }

ForcingTrainingData forcingTrainingData(const Config& config, Gait gait, int joint) {
  const FootPathParams path = FootPathParams::fromConfig(config, gait);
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
      checkJointLimits(config, gait, joint, j.q);
      phases.segment(i * n, n) = j.phase;
      targets.segment(i * n, n) = forcingTarget(gains, data.tau, data.goal, demos[i].dt_s, j.q);
      data.dt = demos[i].dt_s;
    }
  };
  collect(kTrainingOffsetsTicks, 2, data.phase, data.target);
  collect(kValidationOffsetsTicks, 2, data.validation_phase, data.validation_target);
  return data;
}

double demonstratedJointAngle(const Config& config, Gait gait, int joint, double phase) {
  const LegAngles q =
      legAnglesAt(FootPathParams::fromConfig(config, gait), LegGeometry::fromConfig(config.robot), phase);
  return joint == kHip ? q.hip : q.knee;
}

std::uint32_t elanfisSeed(const Config& config, Gait gait) {
  // Draws use seed, seed+1, ...: keep the gaits' ranges apart.
  return config.elanfis.seed + 1000u * static_cast<std::uint32_t>(gait);
}

GaitDmps trainGaitDmps(const Config& config, Gait gait, std::vector<ElanfisFitReport>* reports) {
  const ForcingTrainingData hip = forcingTrainingData(config, gait, kHip);
  const ForcingTrainingData knee = forcingTrainingData(config, gait, kKnee);
  // Hip and knee run on the same phase samples, so they can share one premise.
  Eigen::MatrixXd targets(hip.target.size(), 2), validation(hip.validation_target.size(), 2);
  targets << hip.target, knee.target;
  validation << hip.validation_target, knee.validation_target;
  std::vector<Elanfis> models = Elanfis::fitShared(config.elanfis, elanfisSeed(config, gait), hip.phase, targets,
                                                   hip.validation_phase, validation, reports);
  const DmpGains gains{config.dmp.alpha_z, config.dmp.beta_z};
  return {gait, config.gait.duty_factor[static_cast<int>(gait)],
          RhythmicDmp(gains, hip.tau, hip.goal, std::make_unique<Elanfis>(std::move(models[0]))),
          RhythmicDmp(gains, knee.tau, knee.goal, std::make_unique<Elanfis>(std::move(models[1])))};
}

GaitLibrary GaitLibrary::train(const Config& config) {
  std::vector<GaitDmps> gaits;
  for (Gait g : kWalkingGaits) {
    gaits.push_back(trainGaitDmps(config, g));
  }
  GaitLibrary library(std::move(gaits));
  library.config_ = config;
  return library;
}

const GaitDmps& GaitLibrary::dmps(Gait gait) const {
  if (gait == Gait::Stand) throw std::invalid_argument("GaitLibrary::dmps: Stand has no DMPs");
  return gaits_.at(static_cast<std::size_t>(gait));
}

std::vector<FitSummary> GaitLibrary::evaluate(const Config& config) const {
  std::vector<FitSummary> out;
  const double dt = 1.0 / config.controller.rate_hz;
  for (const GaitDmps& g : gaits_) {
    for (int joint : {kHip, kKnee}) {
      const RhythmicDmp& dmp = g.joint(joint);
      const Gait gait = g.gait;
      auto demo = [&](double phase) { return demonstratedJointAngle(config, gait, joint, phase); };
      // Start on the demonstrated cycle at a phase that is no training sample.
      const double start_phase = 0.37;
      const double tau = dmp.tauDemo();
      const double eps = 1e-6;
      const DmpState start{demo(start_phase), tau * (demo(start_phase + eps) - demo(start_phase - eps)) / (2 * eps)};
      const ReproductionError e = measureReproduction(dmp, demo, tau, dt, start_phase, start, 6, 2);
      const ForcingTrainingData data = forcingTrainingData(config, gait, joint);
      const double f_rms = std::sqrt((dmp.forcingTerm().predict(data.validation_phase) - data.validation_target)
                                         .squaredNorm() /
                                     static_cast<double>(data.validation_target.size()));
      out.push_back({gait, joint, f_rms, e.rms_rad, e.max_abs_rad});
    }
  }
  return out;
}

// ---- File form ----------------------------------------------------------------

namespace {

const char* profileName(StanceProfile p) { return p == StanceProfile::Ellipse ? "ellipse" : "constant_speed"; }

struct NumericKey {
  const char* name;
  double value;
};

std::vector<NumericKey> numericKeys(const Config& c) {
  return {{"rate_hz", c.controller.rate_hz},         {"period_s", c.gait.period_s},
          {"thigh_m", c.robot.thigh.length_m},       {"shank_m", c.robot.shank.length_m},
          {"stand_height_m", c.robot.stand_height_m}, {"stride_a_m", c.gait.stride_a_m},
          {"swing_height_b_m", c.gait.swing_height_b_m}, {"stance_depth_b2_m", c.gait.stance_depth_b2_m},
          {"alpha_z", c.dmp.alpha_z},                {"beta_z", c.dmp.beta_z}};
}

bool sameValue(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(b)); }

}  // namespace

void GaitLibrary::write(std::ostream& out) const {
  out << "hexapod-gait-library " << kFormatVersion << "\n";
  out << "# Trained DMPs (hip and knee, shared by all legs) for tripod, ripple, wave.\n";
  out << "# Written by hexapod-train from " << config_.source << "; docs/motion.md explains the fields.\n";
  out << std::setprecision(17);
  for (const NumericKey& k : numericKeys(config_)) out << k.name << ' ' << k.value << "\n";
  out << "stance_profile " << profileName(config_.gait.stance_profile) << "\n";
  out << "rules " << config_.elanfis.rules << "\n";
  for (const GaitDmps& g : gaits_) {
    out << "gait " << gaitName(g.gait) << "\n";
    out << "duty_factor " << g.duty_factor << "\n";
    for (int joint : {kHip, kKnee}) {
      const RhythmicDmp& dmp = g.joint(joint);
      out << "joint " << jointName(joint) << "\n";
      out << "tau_s " << dmp.tauDemo() << "\n";
      out << "goal_rad " << dmp.goal() << "\n";
      dmp.forcingTerm().write(out);
    }
  }
  out << "end\n";
}

void GaitLibrary::save(const std::string& path) const {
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
  const auto header = reader.next("the header 'hexapod-gait-library 1'");
  if (header.size() != 2 || header[0] != "hexapod-gait-library") {
    reader.fail("not a gait library (expected the header 'hexapod-gait-library <version>')");
  }
  if (reader.toInteger(header[1], "format version") != kFormatVersion) {
    reader.fail("format version " + header[1] + " is not supported (this build reads " +
                std::to_string(kFormatVersion) + ")");
  }
  const std::string retrain = " in the config " + config.source + "; retrain with hexapod-train";
  auto mismatch = [&](const std::string& field, const std::string& in_file, const std::string& in_config) {
    reader.fail(field + " is " + in_file + " in the library but " + in_config + retrain);
  };
  auto str = [](double v) {
    std::ostringstream s;
    s << std::setprecision(10) << v;
    return s.str();
  };
  for (const NumericKey& k : numericKeys(config)) {
    const double v = reader.number(k.name);
    if (!sameValue(v, k.value)) mismatch(k.name, str(v), str(k.value));
  }
  const std::string profile = reader.word("stance_profile");
  if (profile != profileName(config.gait.stance_profile)) {
    mismatch("stance_profile", profile, profileName(config.gait.stance_profile));
  }
  const int rules = reader.integer("rules");
  if (rules != config.elanfis.rules) mismatch("rules", std::to_string(rules), std::to_string(config.elanfis.rules));

  std::vector<GaitDmps> gaits;
  for (Gait expected : kWalkingGaits) {
    const std::string name = reader.word("gait");
    if (name != gaitName(expected)) reader.fail("gait: expected " + std::string(gaitName(expected)) + ", found " + name);
    const double duty = reader.number("duty_factor");
    const double config_duty = config.gait.duty_factor[static_cast<int>(expected)];
    if (!sameValue(duty, config_duty)) mismatch(name + " duty_factor", str(duty), str(config_duty));
    std::vector<RhythmicDmp> joints;
    for (int joint : {kHip, kKnee}) {
      const std::string jname = reader.word("joint");
      if (jname != jointName(joint)) reader.fail("joint: expected " + std::string(jointName(joint)) + ", found " + jname);
      const double tau = reader.number("tau_s");
      if (!sameValue(tau, tauForPeriod(config.gait.period_s))) mismatch("tau_s", str(tau), str(tauForPeriod(config.gait.period_s)));
      const double goal = reader.number("goal_rad");
      if (!sameValue(goal, standingAngle(config, joint))) {
        mismatch(jname + " goal_rad (the standing pose)", str(goal), str(standingAngle(config, joint)));
      }
      std::unique_ptr<FunctionApproximator> forcing = readFunctionApproximator(file, path, line);
      if (forcing->basisCount() != config.elanfis.rules) {
        mismatch(name + " " + jname + " rule count", std::to_string(forcing->basisCount()),
                 std::to_string(config.elanfis.rules));
      }
      joints.emplace_back(DmpGains{config.dmp.alpha_z, config.dmp.beta_z}, tau, goal, std::move(forcing));
    }
    gaits.push_back({expected, duty, std::move(joints[0]), std::move(joints[1])});
  }
  reader.expect("end", 0);
  GaitLibrary library(std::move(gaits));
  library.config_ = config;
  return library;
}

}  // namespace hexapod::motion
