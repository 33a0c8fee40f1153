// Counts heap allocations while armed: operator new in every build, and malloc
// itself where no sanitizer owns it (Eigen and C libraries call malloc).
#pragma once

namespace hexapod::test {
void armAllocationCounter();
long disarmAllocationCounter();  // returns the allocations seen while armed
bool countsMalloc();             // false under ASan/TSan: only operator new is counted
}  // namespace hexapod::test
