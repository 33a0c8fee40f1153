// Vector kernels for the ground-force integrator's short CVODE vectors.
//
// CVODE does all its vector arithmetic through the N_Vector's table of
// operations. The serial N_Vector's own kernels, as Debian builds them, are
// out-of-line scalar loops; at the integrator's lengths (6 per active foot, up
// to 36) they were over half of CVODE's instructions per physics step
// (callgrind: N_VLinearSum 9 %, N_VWrmsNorm 6 %, N_VScale 3 % of the whole
// simulator step, CVODE 36 %). These are the same operations, compiled with
// this project's flags. The results are the serial kernels' up to rounding
// (the compiler may fuse a multiply and an add).
#pragma once

#include <sundials/sundials_nvector.h>

namespace hexapod::sim {

// Replaces the hot operations of a serial N_Vector `v`. Vectors cloned from it
// afterwards (CVODE clones all its work vectors from the ones it is given)
// inherit them.
void useProjectVectorKernels(N_Vector v);

}  // namespace hexapod::sim
