// hexapod-train: trains the gait library (tripod, ripple, wave DMPs) from the
// config and writes it for the controller's --gait-library.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "hexapod/build_info.hpp"
#include "hexapod/motion/gait_library.hpp"

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

void printUsage(std::FILE* out) {
  std::fprintf(out,
               "usage: hexapod-train [--config FILE] --out FILE\n"
               "  Trains the hip and knee DMPs (ELANFIS forcing terms) of tripod, ripple and\n"
               "  wave from the config and writes the gait library text file. The file records\n"
               "  every config value the training read (format %d); hexapod-controller\n"
               "  --gait-library refuses it, naming the field, against a config that differs.\n"
               "  --config FILE  config file (default: %s)\n"
               "  --out FILE     where to write the gait library\n"
               "  --build-info   print the instruction level and flags of this build (JSON)\n"
               "  --help         this text\n"
               "Prints the fit RMS per gait and joint. Exit 0 on success, 2 on bad input.\n",
               hexapod::motion::GaitLibrary::kFormatVersion, hexapod::defaultConfigPath().c_str());
}

int usageError(const std::string& message) {
  std::fprintf(stderr, "hexapod-train: %s\n", message.c_str());
  printUsage(stderr);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string config_path = hexapod::defaultConfigPath();
  std::string out_path;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      printUsage(stdout);
      return 0;
    }
    if (arg == "--build-info") {
      std::printf("%s\n", hexapod::buildInfoJson().c_str());
      return 0;
    }
    if (arg == "--config" || arg == "--out") {
      if (i + 1 >= argc) return usageError(arg + " needs a file name");
      (arg == "--config" ? config_path : out_path) = argv[++i];
      continue;
    }
    return usageError("unknown argument '" + arg + "'");
  }
  if (out_path.empty()) return usageError("--out FILE is required");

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
    std::printf("%-7s %-5s %16s %16s %16s\n", "gait", "joint", "forcing_rms", "reproduce_rms_deg",
                "reproduce_max_deg");
    for (const auto& fit : library.evaluate(config)) {
      std::printf("%-7s %-5s %16.6g %16.5f %16.5f\n", hexapod::gaitName(fit.gait),
                  hexapod::motion::jointName(fit.joint), fit.forcing_validation_rms,
                  fit.reproduction_rms_rad * kRadToDeg, fit.reproduction_max_rad * kRadToDeg);
    }
    std::printf("wrote %s\n", out_path.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hexapod-train: %s\n", e.what());
    return 2;
  }
  return 0;
}
