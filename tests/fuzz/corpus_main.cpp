// Runs a fuzz harness over its saved corpus as an ordinary test: every input
// that ever mattered to the fuzzer stays a regression test in the normal build.
// A harness that expects valid inputs in its corpus (fuzz_accepted.hpp) fails
// the run when fewer are accepted: then a seed meant to be valid has gone
// stale, and the harness's checks after acceptance went untested.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "fuzz_accepted.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR\n", argv[0]);
    return 2;
  }
  hexapod::fuzz::Acceptance& acceptance = hexapod::fuzz::acceptance();
  int inputs = 0;
  for (const auto& entry : std::filesystem::directory_iterator(argv[1])) {
    if (!entry.is_regular_file()) continue;
    std::ifstream in(entry.path(), std::ios::binary);
    const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const int accepted_before = acceptance.accepted;
    LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    if (acceptance.accepted > accepted_before) std::printf("accepted: %s\n", entry.path().filename().c_str());
    ++inputs;
  }
  std::printf("%d corpus inputs ran clean, %d accepted\n", inputs, acceptance.accepted);
  if (inputs == 0) return 1;
  if (acceptance.accepted < acceptance.min_accepted) {
    std::fprintf(stderr,
                 "%s: %d of the %d inputs in %s accepted, expected at least %d: a seed meant to be valid is "
                 "refused (stale?). %s\n",
                 argv[0], acceptance.accepted, inputs, argv[1], acceptance.min_accepted, acceptance.remedy);
    return 1;
  }
  return 0;
}
