// What this binary was built for: the instruction level and the flags that
// decide its arithmetic. A lock-step log replays bit for bit only on a build of
// the same commit at the same level (docs/determinism.md), so every
// executable prints this for `--build-info`, and `tools/hexapod run` records
// it beside each log.
#pragma once

#include <string>

namespace hexapod {

struct BuildInfo {
  const char* isa;         // the level asked for: x86-64-v2, x86-64-v3, x86-64-v4 or native
  const char* march;       // what -march resolved to (the CPU's name for native)
  const char* compiler;    // e.g. "GNU 12.2.0"
  const char* build_type;  // CMake's, e.g. Release
  const char* flags;       // the flags that decide the arithmetic
};

const BuildInfo& buildInfo();
// One line of JSON with the fields above.
std::string buildInfoJson();

}  // namespace hexapod
