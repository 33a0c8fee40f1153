#include "hexapod/build_info.hpp"

#include "build_info_values.hpp"

namespace hexapod {

const BuildInfo& buildInfo() {
  static const BuildInfo info{HEXAPOD_BUILD_ISA, HEXAPOD_BUILD_MARCH, HEXAPOD_BUILD_COMPILER, HEXAPOD_BUILD_TYPE,
                              HEXAPOD_BUILD_FLAGS};
  return info;
}

std::string buildInfoJson() {
  // The values come from CMake and hold no quotes or backslashes.
  const BuildInfo& b = buildInfo();
  return std::string("{\"isa\":\"") + b.isa + "\",\"march\":\"" + b.march + "\",\"compiler\":\"" + b.compiler +
         "\",\"build_type\":\"" + b.build_type + "\",\"flags\":\"" + b.flags + "\"}";
}

}  // namespace hexapod
