// Force-included by CMakeLists.txt for GCC 12.1-12.2 only (GCC PR 105593):
// the x86 intrinsics headers, read once here with the uninitialised-value
// warnings off for their own lines. The pragmas are position-based, so the
// warnings stay on for all code after the pop; the headers' include guards
// make every later #include of them (Eigen's) a no-op.
#pragma once
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop
#endif
