// The command line every executable shares, on CLI11: --help/-h, --build-info,
// and the project's exit codes (0 after --help or --build-info, 2 on bad
// input with one line naming the problem). Include it from a `main` only: it
// needs CLI11 (Debian libcli11-dev) on the include path.
#pragma once

#include <CLI/CLI.hpp>

#include <cstdio>
#include <optional>
#include <string>

#include "hexapod/build_info.hpp"

namespace hexapod {

// An app named `name` with --build-info. A repeated option takes its last
// value, as the hand-written parsers did, so a wrapper may append an override.
inline void addStandardFlags(CLI::App& app) {
  app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  app.get_formatter()->column_width(30);
  // Prints and stops while parsing, before any other option is checked, so
  // that `--build-info` answers even on a command line that would not run.
  app.add_flag_callback(
         "--build-info",
         [] {
           std::printf("%s\n", buildInfoJson().c_str());
           throw CLI::Success();
         },
         "print the instruction level and flags of this build (JSON), then exit")
      ->trigger_on_parse();
}

// Parses; returns the exit code when the program should stop now (0 after
// --help or --build-info, 2 after a bad option, with its message on stderr),
// or nothing when it should go on.
inline std::optional<int> parseOrExitCode(CLI::App& app, int argc, const char* const* argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::fputs(app.help().c_str(), stdout);
    return 0;
  } catch (const CLI::Success&) {
    return 0;
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "%s: %s\n(see --help)\n", app.get_name().c_str(), e.what());
    return 2;
  }
  return std::nullopt;
}

// Validators that name what was expected, for numbers the parsers used to check by hand.
inline CLI::Validator nonNegativeSeconds() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        try {
          std::size_t used = 0;
          const double v = std::stod(text, &used);
          if (used == text.size() && v >= 0) return {};
        } catch (const std::exception&) {
        }
        return "needs a number of seconds >= 0, got '" + text + "'";
      },
      "", "seconds");
}

inline CLI::Validator nonNegativeInteger() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        const bool digits = !text.empty() && text.find_first_not_of("0123456789") == std::string::npos;
        return digits ? std::string() : "needs a non-negative integer, got '" + text + "'";
      },
      "", "integer");
}

}  // namespace hexapod
