// What a harness tells the corpus runner (corpus_main.cpp) besides "no crash":
// how many inputs it accepted (a config that parsed, a library that loaded and
// ran), and how many of its saved corpus must be. A corpus whose every input
// is refused tests only the refusals: the checks a harness makes after
// acceptance (a library that loads must also run) never run, and a valid seed
// that the reader has come to refuse would pass in silence.
#pragma once

namespace hexapod::fuzz {

struct Acceptance {
  int accepted = 0;      // inputs accepted so far
  int min_accepted = 0;  // the corpus run fails below this
  const char* remedy = "";  // what to do then
};

inline Acceptance& acceptance() {
  static Acceptance a;
  return a;
}

inline void noteAccepted() { ++acceptance().accepted; }

// For a namespace-scope initializer in the harness: its saved corpus holds at
// least `n` valid inputs, and `remedy` says how to make them again.
inline bool expectAcceptedInputs(int n, const char* remedy) {
  acceptance().min_accepted = n;
  acceptance().remedy = remedy;
  return true;
}

}  // namespace hexapod::fuzz
