// Runs a computation with the heap and the stack deliberately moved, so that a
// test can show a result does not depend on where its data happens to live.
//
// Why this exists (issue 13): Eigen's vectorised loops over data of run-time
// alignment peel scalar iterations up to the next packet boundary and round
// them differently from the vectorised body, so a build for AVX-512 (64-byte
// packets) gave runs that differed in the last bit depending on the clone's
// path and the environment's size. Changing those in a test is clumsy; moving
// the heap and the stack by a few bytes reaches the same layouts directly.
#pragma once

#include <alloca.h>

#include <cstddef>
#include <cstdlib>
#include <functional>

namespace hexapod::test {

// Offsets in bytes: every 8 bytes of a 128-byte heap window (two AVX-512
// cache lines' worth of alignments, since malloc returns 16-byte multiples and
// the padding shifts the next blocks by its rounded size) and every 16 bytes
// of stack (the ABI keeps the stack 16-byte aligned).
constexpr int kHeapShiftStep = 8, kHeapShiftEnd = 128;
constexpr int kStackShiftStep = 16, kStackShiftEnd = 128;

// Calls fn(heap, stack) for each pair of offsets, with `heap` bytes of the
// heap allocated (and held) and `stack` bytes of stack in use before fn runs.
inline void forEachLayoutShift(const std::function<void(int heap, int stack)>& fn) {
  for (int heap = 0; heap < kHeapShiftEnd; heap += kHeapShiftStep) {
    for (int stack = 0; stack < kStackShiftEnd; stack += kStackShiftStep) {
      void* padding = std::malloc(static_cast<std::size_t>(heap) + 1);
      // volatile: the compiler may not drop a stack block that nothing reads.
      volatile char* frame = static_cast<volatile char*>(alloca(static_cast<std::size_t>(stack) + 1));
      frame[0] = 1;
      static_cast<volatile char*>(padding)[0] = 1;
      fn(heap, stack);
      std::free(padding);
    }
  }
}

}  // namespace hexapod::test
