// hexapod-train: trains the gait library (tripod, ripple, wave DMPs) from the
// config and writes it for the controller's --gait-library.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <string>

#include "hexapod/command_line.hpp"
#include "hexapod/motion/gait_library.hpp"

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

}  // namespace

int main(int argc, char** argv) {
  std::string config_path = hexapod::defaultConfigPath();
  std::string out_path;
  CLI::App app(
      "Trains the hip and knee DMPs (ELANFIS forcing terms) of tripod, ripple and\n"
      "wave from the config and writes the gait library text file. The file records\n"
      "every config value the training read (format " +
          std::to_string(hexapod::motion::GaitLibrary::kFormatVersion) +
          "); hexapod-controller\n"
          "--gait-library refuses it, naming the field, against a config that differs.",
      "hexapod-train");
  app.footer("\nPrints the fit RMS per gait and joint. Exit codes: 0 written, 2 bad input or training failed.");
  hexapod::addStandardFlags(app);
  app.add_option("--config", config_path, "config file (default: " + config_path + ")")->type_name("FILE");
  // Required, but checked after parsing, so that --build-info alone still answers.
  app.add_option("--out", out_path, "where to write the gait library (required)")->type_name("FILE");
  if (const auto code = hexapod::parseOrExitCode(app, argc, argv)) return *code;
  if (out_path.empty()) {
    std::fprintf(stderr, "hexapod-train: --out FILE is required\n(see --help)\n");
    return 2;
  }

  hexapod::Config config;
  try {
    config = hexapod::loadConfig(config_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hexapod-train: %s\n", e.what());
    return 2;
  }
  try {
    const auto start = std::chrono::steady_clock::now();
    const hexapod::motion::GaitLibrary library = hexapod::motion::GaitLibrary::train(config);
    const double train_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    library.save(out_path);
    std::printf("trained %d-rule ELANFIS DMPs in %.1f ms from %s\n", config.elanfis.rules, train_ms,
                config_path.c_str());
    std::printf("%-7s %-13s %16s %16s %16s\n", "gait", "joint", "forcing_rms", "reproduce_rms_deg",
                "reproduce_max_deg");
    for (const auto& fit : library.evaluate(config)) {
      // The backward DMPs' joints as the library file names them (hip_backward, knee_backward).
      const std::string joint = std::string(hexapod::motion::jointName(fit.joint)) +
                                (fit.direction == hexapod::motion::WalkDirection::Backward ? "_backward" : "");
      std::printf("%-7s %-13s %16.6g %16.5f %16.5f\n", hexapod::gaitName(fit.gait), joint.c_str(),
                  fit.forcing_validation_rms, fit.reproduction_rms_rad * kRadToDeg,
                  fit.reproduction_max_rad * kRadToDeg);
    }
    std::printf("wrote %s\n", out_path.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hexapod-train: %s\n", e.what());
    return 2;
  }
  return 0;
}
