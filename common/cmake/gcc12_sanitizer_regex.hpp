// Force-included by CMakeLists.txt in sanitizer builds with GCC 12 only: under
// -fsanitize=address GCC 12's -Wmaybe-uninitialized fires inside libstdc++'s
// own <regex> (std::function's move in regex_automaton.h), reached through
// GoogleTest and the config tests. As with the AVX-512 header, the header is
// read once here with that warning off for its own lines only; the project's
// code after the pop keeps it.
#pragma once
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <functional>
#include <regex>
#pragma GCC diagnostic pop
#endif
