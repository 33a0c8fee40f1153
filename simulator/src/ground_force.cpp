#include "hexapod/sim/ground_force.hpp"

#include "hexapod/sim/nvector_kernels.hpp"

#include <cvodes/cvodes.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace hexapod::sim {

namespace {

// Velocities are error-tested against the position tolerance per millisecond:
// cvode_atol_m (m) times this (1/s) is their absolute tolerance (m/s).
constexpr double kVelocityAtolPerPositionAtol = 1e3;
// CVODE's limit on internal steps per call (one call is one step here).
constexpr long kMaxInternalStepsPerCall = 20000;
// Calls of CVode (one internal step each) per physics step before giving up
// (the step then falls back to the explicit force and is counted): it bounds a
// step's cost at about 3.5 ms (3.5 us a call), inside a real-time 5 ms step.
// Over the sweep's 138 runs and turning at up to 0.15 rad/s the worst step took
// 49 calls (tests/simulator/test_step_cost.cpp).
constexpr int kMaxCvodeCallsPerStep = 1000;
// CVODE stops at the stop time to rounding: an end time this far (relative)
// short of h is a failure.
constexpr double kStopTimeRelTolerance = 1e-12;

// An anchored foot lifts off when it rises this high, not at 0: the position
// tolerance, the smallest height the integrator resolves. With both crossings
// at 0 a foot whose bounces shrink (it meets the ground with a small speed,
// the overdamped contact sends it back at a smaller one, the mobility
// coupling to the other feet pulls it down again) touched down and lifted off
// without end inside one step, a Zeno cascade: 99816 roots in one 5 ms step
// of ripple turning at 0.1 rad/s, about 0.4 s of CPU, where a real-time step
// has 5 ms. Below this height the bounce is absorbed into the contact (the
// normal force is 0 above ground; clamped, it never pulls), and every root is
// at least this far of travel from the last (docs/simulator.md).
double liftoffHeight(const GroundParams& g) { return g.cvode_atol_m; }

// Force and its derivatives d f / d p and d f / d v (3 x 3, row-major).
void forceAndJacobian(const GroundParams& g, const FootContact& c, const double p[3],
                      const double v[3], double f[3], double* dfdp, double* dfdv) {
  f[0] = f[1] = f[2] = 0;
  if (dfdp) std::fill(dfdp, dfdp + 9, 0.0);
  if (dfdv) std::fill(dfdv, dfdv + 9, 0.0);
  if (!c.anchored) return;

  // Normal.
  double fn = -g.ky_n_per_m * p[2] - g.by_n_s_per_m * v[2];
  double dfn_dz = -g.ky_n_per_m, dfn_dvz = -g.by_n_s_per_m;
  if (g.clamp_normal && fn < 0) {
    fn = 0;
    dfn_dz = dfn_dvz = 0;
  }
  f[2] = fn;

  // Tangential, anchored at touchdown, damper relative to the still ground.
  double ft[2];
  for (int a = 0; a < 2; ++a) {
    ft[a] = -g.kx_n_per_m * (p[a] - c.anchor[a]) - g.bx_n_s_per_m * v[a];
  }
  const double limit = g.mu * std::max(fn, 0.0);
  const double mag = g.mu > 0 ? std::hypot(ft[0], ft[1]) : 0.0;  // without a cone, not needed
  if (g.mu > 0 && mag > limit && mag > 0) {
    // Saturated: f_t = limit * u, u = ft / |ft|.
    const double u[2] = {ft[0] / mag, ft[1] / mag};
    f[0] = limit * u[0];
    f[1] = limit * u[1];
    if (dfdp && dfdv) {
      const double dlim_dz = fn > 0 ? g.mu * dfn_dz : 0.0;
      const double dlim_dvz = fn > 0 ? g.mu * dfn_dvz : 0.0;
      for (int a = 0; a < 2; ++a) {
        for (int b = 0; b < 2; ++b) {
          // d(limit * u_a)/d ft_b = limit/|ft| (delta_ab - u_a u_b); d ft_b/d p_b = -kx.
          const double proj = (a == b ? 1.0 : 0.0) - u[a] * u[b];
          dfdp[a * 3 + b] = limit / mag * proj * (-g.kx_n_per_m);
          dfdv[a * 3 + b] = limit / mag * proj * (-g.bx_n_s_per_m);
        }
        dfdp[a * 3 + 2] = dlim_dz * u[a];
        dfdv[a * 3 + 2] = dlim_dvz * u[a];
      }
    }
  } else {
    f[0] = ft[0];
    f[1] = ft[1];
    if (dfdp && dfdv) {
      dfdp[0] = dfdp[4] = -g.kx_n_per_m;
      dfdv[0] = dfdv[4] = -g.bx_n_s_per_m;
    }
  }
  if (dfdp && dfdv) {
    dfdp[8] = dfn_dz;
    dfdv[8] = dfn_dvz;
  }
}

// What the force's Jacobian depends on when there is no friction cone: 0
// unanchored (no force), 1 anchored, 2 anchored with the normal force clamped
// at zero (forceAndJacobian's test).
int contactMode(const GroundParams& g, const FootContact& c, const double p[3], const double v[3]) {
  if (!c.anchored) return 0;
  const double fn = -g.ky_n_per_m * p[2] - g.by_n_s_per_m * v[2];
  return g.clamp_normal && fn < 0 ? 2 : 1;
}

// LU with partial pivoting of an n x n matrix, n <= 3 kMaxFeet, in place.
// Eigen's PartialPivLU on a dynamic-size matrix spent ~8.6k instructions on
// one 12 x 12 factorisation here (blocking and size logic for matrices a
// hundred times larger); this loop is the same algorithm without them.
class SmallLu {
 public:
  static constexpr int kMax = 3 * kMaxFeet;
  // Factors the leading n x n of row-major `a` (row stride kMax). False if a
  // pivot is exactly zero (singular).
  bool compute(int n, const double* a) {
    n_ = n;
    for (int r = 0; r < n; ++r) std::copy(a + r * kMax, a + r * kMax + n, lu_.data() + r * kMax);
    for (int c = 0; c < n; ++c) {
      int p = c;
      for (int r = c + 1; r < n; ++r) {
        if (std::abs(at(r, c)) > std::abs(at(p, c))) p = r;
      }
      pivot_[c] = p;
      if (p != c) std::swap_ranges(lu_.data() + c * kMax, lu_.data() + c * kMax + n, lu_.data() + p * kMax);
      const double d = at(c, c);
      if (d == 0.0) return false;
      const double inv = 1.0 / d;
      for (int r = c + 1; r < n; ++r) {
        const double l = at(r, c) *= inv;
        const double* urow = lu_.data() + c * kMax;
        double* row = lu_.data() + r * kMax;
        for (int j = c + 1; j < n; ++j) row[j] -= l * urow[j];
      }
    }
    return true;
  }
  // x = A^-1 b (x may be b).
  void solve(const double* b, double* x) const {
    if (x != b) std::copy(b, b + n_, x);
    for (int c = 0; c < n_; ++c) {
      if (pivot_[c] != c) std::swap(x[c], x[pivot_[c]]);
    }
    for (int r = 1; r < n_; ++r) {
      const double* row = lu_.data() + r * kMax;
      double acc = x[r];
      for (int j = 0; j < r; ++j) acc -= row[j] * x[j];
      x[r] = acc;
    }
    for (int r = n_ - 1; r >= 0; --r) {
      const double* row = lu_.data() + r * kMax;
      double acc = x[r];
      for (int j = r + 1; j < n_; ++j) acc -= row[j] * x[j];
      x[r] = acc / row[r];
    }
  }

 private:
  double& at(int r, int c) { return lu_[static_cast<std::size_t>(r * kMax + c)]; }
  int n_ = 0;
  std::array<double, kMax * kMax> lu_{};
  std::array<int, kMax> pivot_{};
};

void check(int flag, const char* what) {
  if (flag < 0) throw std::runtime_error(std::string("CVODE setup failed: ") + what);
}

}  // namespace

void groundForce(const GroundParams& g, const FootContact& c, const double p[3], const double v[3],
                 double f[3]) {
  forceAndJacobian(g, c, p, v, f, nullptr, nullptr);
}

// What the callbacks see: the active feet, their mobility block, their contacts.
struct GroundForceIntegrator::Work {
  const GroundParams* params = nullptr;
  int k = 0;                                   // active feet
  std::array<int, kMaxFeet> foot{};            // active index -> foot index
  std::array<double, 9 * kMaxFeet * kMaxFeet> A{};  // 3k x 3k, row-major, stride 3k
  std::array<double, 3 * kMaxFeet> accel{};
  std::array<FootContact, kMaxFeet>* contacts = nullptr;
  std::array<double, 3 * kMaxFeet> f{};        // scratch
  std::array<bool, kMaxFeet> lifted_off{};     // per active foot: a lift-off root in this step
};

struct GroundForceIntegrator::Solver {
  int k = 0;
  SUNContext ctx = nullptr;
  N_Vector y = nullptr, ytmp = nullptr, atol = nullptr, impulse = nullptr;
  SUNLinearSolver ls = nullptr;
  void* mem = nullptr;
  std::array<int, kMaxFeet> roots{};
  std::array<int, kMaxFeet> direction{};

  // The ground force on each active foot at state Y (positions, then velocities).
  static void footForces(const Work& w, const double* Y, double* F) {
    for (int i = 0; i < w.k; ++i) {
      forceAndJacobian(*w.params, (*w.contacts)[w.foot[i]], Y + 3 * i, Y + 3 * w.k + 3 * i, F + 3 * i, nullptr,
                       nullptr);
    }
  }

  static int rhs(sunrealtype, N_Vector y, N_Vector ydot, void* user) {
    auto* w = static_cast<Work*>(user);
    const double* Y = N_VGetArrayPointer(y);
    double* D = N_VGetArrayPointer(ydot);
    const int n3 = 3 * w->k;
    footForces(*w, Y, w->f.data());
    for (int r = 0; r < n3; ++r) {
      D[r] = Y[n3 + r];
      double a = w->accel[r];
      const double* row = w->A.data() + r * n3;
      for (int c = 0; c < n3; ++c) a += row[c] * w->f[c];
      D[n3 + r] = a;
    }
    return 0;
  }

  // The impulse's rate, a quadrature: Q' = F(p, v).
  static int impulseRate(sunrealtype, N_Vector y, N_Vector qdot, void* user) {
    footForces(*static_cast<const Work*>(user), N_VGetArrayPointer(y), N_VGetArrayPointer(qdot));
    return 0;
  }

  // The Newton matrix of the BDF step, N = I - gamma J with the analytic
  // Jacobian J = [[0, I], [A Kp, A Kv]] (Kp = blockdiag(dF_i/dp_i), Kv =
  // blockdiag(dF_i/dv_i), 3 x 3 per foot), solved through its Schur complement:
  //   N [x; y] = [b1; b2]  <=>  S y = b2 + gamma A Kp b1,  x = b1 + gamma y,
  //   S = I - A (gamma Kv + gamma^2 Kp)   (3k x 3k, dense LU with partial pivoting).
  // A 3k x 3k factorisation instead of 6k x 6k: 8x fewer flops, and no 6k x 6k
  // matrix is formed, copied or scaled. A SUNDIALS "matrix-embedded" solver:
  // CVODE hands over gamma and the state, the solver owns its matrix.
  std::array<double, SmallLu::kMax * SmallLu::kMax> S{};  // row-major, stride kMax
  SmallLu lu;
  std::array<double, SmallLu::kMax> rhs_y{}, kpb{};
  std::array<double, 9 * kMaxFeet> kp{}, kv{};  // the Jacobian's force blocks at the last setup
  std::array<int, kMaxFeet> modes{};             // the feet's contact modes at the last setup (mu = 0)
  double gamma = 0;
  double h_next = 0;           // CVODE's step size at the end of the last physics step (0: let CVODE estimate)
  bool factored = false;       // false: the mobility or the contacts changed, refactor at the next solve
  int64_t factorisations = 0;  // LU factorisations of S, for the stats
  long counted_steps = 0, counted_rhs_evals = 0;  // CVODE's counts already in the stats
  Work* work = nullptr;

  // CVODE calls no setup for a matrix-embedded solver: each solve reads the
  // current gamma and state and refactors only when gamma or the force's
  // Jacobian (clamp or Coulomb mode) changed since the last factorisation, so
  // the Newton iteration always uses the exact Newton matrix.
  int refactorIfNeeded() {
    Work& w = *work;
    const int n3 = 3 * k;
    double g = 0;
    N_Vector ycur = nullptr;
    if (CVodeGetCurrentGamma(mem, &g) < 0 || CVodeGetCurrentState(mem, &ycur) < 0) return -1;
    const double* Y = N_VGetArrayPointer(ycur);
    const GroundParams& gp = *w.params;
    if (gp.mu <= 0) {
      // Without a friction cone each foot's Jacobian blocks are constants of
      // its mode (unanchored, anchored, anchored with the normal force
      // clamped): the same modes give the same blocks.
      bool same = factored && g == gamma;
      for (int i = 0; i < k; ++i) {
        const int m = contactMode(gp, (*w.contacts)[w.foot[i]], Y + 3 * i, Y + n3 + 3 * i);
        same = same && m == modes[i];
        modes[i] = m;
      }
      if (same) return 0;
      double f[3];
      for (int i = 0; i < k; ++i) {
        forceAndJacobian(gp, (*w.contacts)[w.foot[i]], Y + 3 * i, Y + n3 + 3 * i, f, &kp[9 * i], &kv[9 * i]);
      }
    } else {
      std::array<double, 9 * kMaxFeet> np, nv;
      double f[3];
      for (int i = 0; i < k; ++i) {
        forceAndJacobian(gp, (*w.contacts)[w.foot[i]], Y + 3 * i, Y + n3 + 3 * i, f, &np[9 * i], &nv[9 * i]);
      }
      if (factored && g == gamma && std::equal(np.begin(), np.begin() + 9 * k, kp.begin()) &&
          std::equal(nv.begin(), nv.begin() + 9 * k, kv.begin())) {
        return 0;
      }
      std::copy(np.begin(), np.begin() + 9 * k, kp.begin());
      std::copy(nv.begin(), nv.begin() + 9 * k, kv.begin());
    }
    gamma = g;
    const double g2 = g * g;
    // S = I - A D, D block-diagonal: D_j = gamma Kv_j + gamma^2 Kp_j.
    constexpr int kStride = SmallLu::kMax;
    for (int r = 0; r < n3; ++r) {
      std::fill(S.begin() + r * kStride, S.begin() + r * kStride + n3, 0.0);
      S[static_cast<std::size_t>(r * kStride + r)] = 1.0;
    }
    for (int j = 0; j < k; ++j) {
      double D[9];
      for (int e = 0; e < 9; ++e) D[e] = g * kv[9 * j + e] + g2 * kp[9 * j + e];
      for (int r = 0; r < n3; ++r) {
        const double* row = w.A.data() + r * n3 + 3 * j;
        double* out = S.data() + r * kStride + 3 * j;
        for (int c = 0; c < 3; ++c) out[c] -= row[0] * D[c] + row[1] * D[3 + c] + row[2] * D[6 + c];
      }
    }
    // A singular Newton matrix: recoverable, CVODE retries with a smaller step.
    if (!lu.compute(n3, S.data())) return 1;
    factored = true;
    ++factorisations;
    return 0;
  }

  static int lsSolve(SUNLinearSolver ls, SUNMatrix, N_Vector x, N_Vector b, sunrealtype) {
    auto* self = static_cast<Solver*>(ls->content);
    if (const int status = self->refactorIfNeeded(); status != 0) return status;
    Work& w = *self->work;
    const int k = self->k, n3 = 3 * k;
    const double* B = N_VGetArrayPointer(b);
    double* X = N_VGetArrayPointer(x);
    const double g = self->gamma;
    // kpb = Kp b1 (blockwise), rhs = b2 + gamma A kpb.
    for (int j = 0; j < k; ++j) {
      const double* K = &self->kp[9 * j];
      for (int a = 0; a < 3; ++a) {
        self->kpb[3 * j + a] = K[3 * a] * B[3 * j] + K[3 * a + 1] * B[3 * j + 1] + K[3 * a + 2] * B[3 * j + 2];
      }
    }
    for (int r = 0; r < n3; ++r) {
      const double* row = w.A.data() + r * n3;
      double acc = 0;
      for (int c = 0; c < n3; ++c) acc += row[c] * self->kpb[c];
      self->rhs_y[r] = B[n3 + r] + g * acc;
    }
    self->lu.solve(self->rhs_y.data(), self->kpb.data());  // y, reusing the buffer
    for (int r = 0; r < n3; ++r) {
      X[n3 + r] = self->kpb[r];
      X[r] = B[r] + g * self->kpb[r];
    }
    return 0;
  }

  static SUNLinearSolver_Type lsType(SUNLinearSolver) { return SUNLINEARSOLVER_MATRIX_EMBEDDED; }
  static SUNLinearSolver_ID lsId(SUNLinearSolver) { return SUNLINEARSOLVER_CUSTOM; }

  static int root(sunrealtype, N_Vector y, sunrealtype* g, void* user) {
    auto* w = static_cast<Work*>(user);
    const double* Y = N_VGetArrayPointer(y);
    for (int i = 0; i < w->k; ++i) {
      // Touchdown at height 0, lift-off at liftoffHeight(): foot height against its crossing height.
      const bool anchored = (*w->contacts)[w->foot[i]].anchored;
      g[i] = Y[3 * i + 2] - (anchored ? liftoffHeight(*w->params) : 0.0);
    }
    return 0;
  }

  Solver(int k_, SUNContext c, Work* work_, const GroundParams& p, VectorKernels kernels)
      : k(k_), ctx(c), work(work_) {
    // State: positions (3k) and velocities (3k). The step's impulse (3k) is a
    // quadrature: integrated by the same BDF steps from the converged states,
    // but outside the Newton iteration and the error test (it must not shrink
    // the steps). So v(h) - v(0) = a h + A Q(h) holds to the Newton
    // tolerance, and ODE, given Q / h, ends the step with the sub-model's foot
    // velocity. (Q cannot be recovered from the velocity change instead: A is
    // singular, as every hinge axis is parallel to the body's y axis, so
    // lateral forces that cancel between the feet move nothing.)
    const int n = 6 * k;
    y = N_VNew_Serial(n, ctx);
    ytmp = N_VNew_Serial(n, ctx);
    atol = N_VNew_Serial(n, ctx);
    impulse = N_VNew_Serial(3 * k, ctx);
    // CVODE clones its work vectors from these, with their operations.
    for (N_Vector v : {y, ytmp, atol, impulse}) {
      if (kernels == VectorKernels::Project) {
        useProjectVectorKernels(v);
      } else if (kernels == VectorKernels::SundialsFused) {
        N_VEnableFusedOps_Serial(v, SUNTRUE);
      }
    }
    N_VConst(0.0, y);
    N_VConst(0.0, ytmp);
    N_VConst(0.0, impulse);
    // m on positions; on velocities the same figure per millisecond (m/s).
    double* at = N_VGetArrayPointer(atol);
    for (int i = 0; i < n; ++i) at[i] = i < 3 * k ? p.cvode_atol_m : kVelocityAtolPerPositionAtol * p.cvode_atol_m;
    mem = CVodeCreate(CV_BDF, ctx);
    if (!mem) throw std::runtime_error("CVodeCreate failed");
    check(CVodeInit(mem, rhs, 0.0, y), "CVodeInit");
    check(CVodeSVtolerances(mem, p.cvode_rtol, atol), "tolerances");
    check(CVodeSetUserData(mem, work), "user data");
    check(CVodeQuadInit(mem, impulseRate, impulse), "impulse quadrature");
    ls = SUNLinSolNewEmpty(ctx);
    if (!ls) throw std::runtime_error("SUNLinSolNewEmpty failed");
    ls->content = this;
    ls->ops->gettype = lsType;
    ls->ops->getid = lsId;
    ls->ops->solve = lsSolve;
    check(CVodeSetLinearSolver(mem, ls, nullptr), "linear solver");
    check(CVodeRootInit(mem, k, root), "root finding");
    check(CVodeSetMaxNumSteps(mem, kMaxInternalStepsPerCall), "max steps");
    check(CVodeSetNoInactiveRootWarn(mem), "root warning");
  }
  ~Solver() {
    CVodeFree(&mem);
    SUNLinSolFreeEmpty(ls);
    N_VDestroy(impulse);
    N_VDestroy(atol);
    N_VDestroy(ytmp);
    N_VDestroy(y);
  }
};

GroundForceIntegrator::GroundForceIntegrator(const GroundParams& params, int num_feet, VectorKernels kernels)
    : params_(params), num_feet_(num_feet), work_(std::make_unique<Work>()) {
  if (num_feet < 1 || num_feet > kMaxFeet) throw std::invalid_argument("GroundForceIntegrator: num_feet");
  SUNContext ctx = nullptr;
  if (SUNContext_Create(nullptr, &ctx) != 0) throw std::runtime_error("SUNContext_Create failed");
  sundials_context_ = ctx;
  work_->params = &params_;
  for (int k = 1; k <= num_feet; ++k) solvers_[k] = std::make_unique<Solver>(k, ctx, work_.get(), params_, kernels);
}

GroundForceIntegrator::~GroundForceIntegrator() {
  for (auto& s : solvers_) s.reset();
  SUNContext ctx = static_cast<SUNContext>(sundials_context_);
  SUNContext_Free(&ctx);
}

void GroundForceIntegrator::saveState(GroundIntegratorState& out) const {
  out.first_step.fill(0.0);
  for (int k = 1; k <= num_feet_; ++k) out.first_step[k] = solvers_[k]->h_next;
  out.stats = stats_;
}

void GroundForceIntegrator::restore(const GroundIntegratorState& state) {
  for (int k = 1; k <= num_feet_; ++k) solvers_[k]->h_next = state.first_step[k];
  stats_ = state.stats;
}

void GroundForceIntegrator::integrate(const GroundProblem& problem, double h,
                                      std::array<FootContact, kMaxFeet>& contacts, GroundResult& result) {
  ++stats_.steps;
  const int n = std::min(problem.num_feet, num_feet_);
  catchCrossingsOfTheRigidBodyStep(problem, n, contacts);
  selectActiveFeet(problem, h, n, contacts);
  setBallisticResult(problem, h, n, result);
  if (work_->k == 0) {
    setHeightOffsets(problem, h, n, false, contacts, result);
    return;
  }
  ++stats_.cvode_calls;
  loadActiveFeet(problem, contacts);
  Solver& sv = *solvers_[work_->k];
  bool ok = integrateActiveFeet(sv, h, contacts);
  addSolverStats(sv);
  if (ok) ok = storeImpulseAndEndState(sv, h, result);
  if (!ok) {
    // Never silently: counted, and the step falls back to the explicit force.
    ++stats_.cvode_failures;
    for (int i = 0; i < work_->k; ++i) {
      const int f = work_->foot[i];
      groundForce(params_, contacts[f], problem.feet[f].p, problem.feet[f].v, &result.mean_force[3 * f]);
    }
  }
  reanchorSlipsAndSetEndForces(contacts, result);
  setHeightOffsets(problem, h, n, ok, contacts, result);
}

void GroundForceIntegrator::setHeightOffsets(const GroundProblem& problem, double h, int n, bool integrated,
                                             const std::array<FootContact, kMaxFeet>& contacts,
                                             GroundResult& result) const {
  result.height_offset_m.fill(0.0);
  if (!integrated) return;
  const Work& w = *work_;
  for (int i = 0; i < w.k; ++i) {
    const int f = w.foot[i];
    if (!contacts[f].anchored && !w.lifted_off[i]) continue;
    const FootPointState& e = result.end_state[f];
    result.height_offset_m[f] = e.p[2] - (problem.feet[f].p[2] + h * e.v[2]);
  }
}

void GroundForceIntegrator::catchCrossingsOfTheRigidBodyStep(const GroundProblem& problem, int n,
                                                             std::array<FootContact, kMaxFeet>& contacts) {
  for (int i = 0; i < n; ++i) {
    const FootPointState& s = problem.feet[i];
    FootContact& c = contacts[i];
    const double z = s.p[2] + c.height_offset_m;  // the ground model's height
    if (!c.anchored && z < 0) {
      // Went below ground during the rigid-body step without the sub-model
      // predicting it: anchor where it is found.
      c.anchored = true;
      c.anchor[0] = s.p[0];
      c.anchor[1] = s.p[1];
      c.height_offset_m = 0;
      ++stats_.late_touchdowns;
    } else if (c.anchored && z > liftoffHeight(params_)) {
      // The mirror case: the rigid-body step lifted an anchored foot above
      // ground (its first-order position update differs from the sub-model's
      // by up to h dv / 2), so no upward crossing is left for the root
      // finder. Without this the foot stayed anchored in the air, its
      // tangential spring holding the robot back.
      c.anchored = false;
      c.height_offset_m = 0;
      ++stats_.late_liftoffs;
    }
  }
}

void GroundForceIntegrator::selectActiveFeet(const GroundProblem& problem, double h, int n,
                                             const std::array<FootContact, kMaxFeet>& contacts) {
  // An unanchored foot moves ballistically in the sub-model; it needs CVODE
  // only if it can reach the ground within the step (falling at least as
  // fast as it does now, under the step's downward acceleration).
  Work& w = *work_;
  w.k = 0;
  for (int i = 0; i < n; ++i) {
    const FootPointState& s = problem.feet[i];
    const double az = std::min(problem.accel_ext[3 * i + 2], 0.0);
    const double z_end = s.p[2] + std::min(s.v[2], 0.0) * h + 0.5 * az * h * h;
    if (contacts[i].anchored || z_end < 0) w.foot[w.k++] = i;
  }
}

void GroundForceIntegrator::setBallisticResult(const GroundProblem& problem, double h, int n, GroundResult& result) {
  for (int i = 0; i < 3 * kMaxFeet; ++i) result.mean_force[i] = result.end_force[i] = 0;
  for (int i = 0; i < n; ++i) {
    const FootPointState& s = problem.feet[i];
    for (int a = 0; a < 3; ++a) {
      const double acc = problem.accel_ext[3 * i + a];
      result.end_state[i].p[a] = s.p[a] + s.v[a] * h + 0.5 * acc * h * h;
      result.end_state[i].v[a] = s.v[a] + acc * h;
    }
  }
}

void GroundForceIntegrator::loadActiveFeet(const GroundProblem& problem, std::array<FootContact, kMaxFeet>& contacts) {
  // The active feet's block of the mobility and free acceleration, and their
  // states as CVODE's initial state: positions (3k), then velocities (3k).
  Work& w = *work_;
  const int k = w.k, n3 = 3 * k;
  for (int r = 0; r < n3; ++r) {
    const int fr = 3 * w.foot[r / 3] + r % 3;
    w.accel[r] = problem.accel_ext[fr];
    for (int c = 0; c < n3; ++c) w.A[r * n3 + c] = problem.A(fr, 3 * w.foot[c / 3] + c % 3);
  }
  w.contacts = &contacts;
  double* Y = N_VGetArrayPointer(solvers_[k]->y);
  for (int i = 0; i < k; ++i) {
    const FootPointState& s = problem.feet[w.foot[i]];
    for (int a = 0; a < 3; ++a) {
      Y[3 * i + a] = s.p[a];
      Y[n3 + 3 * i + a] = s.v[a];
    }
    Y[3 * i + 2] += contacts[w.foot[i]].height_offset_m;
    w.lifted_off[i] = false;
  }
}

// CVODE restarted at t0 from the state in sv.y and the impulse in sv.impulse
// (its BDF history dropped), to stop at t_stop, looking for the roots in the
// directions the contacts give: an unanchored foot's height crossing zero
// downwards, an anchored foot's upwards.
bool GroundForceIntegrator::restartSolver(Solver& sv, double t0, double t_stop, double first_step,
                                          const std::array<FootContact, kMaxFeet>& contacts) {
  ++stats_.reinits;
  addSolverStats(sv);
  for (int i = 0; i < sv.k; ++i) sv.direction[i] = contacts[work_->foot[i]].anchored ? +1 : -1;
  const bool ok = CVodeSetInitStep(sv.mem, first_step) >= 0 && CVodeReInit(sv.mem, t0, sv.y) >= 0 &&
                  CVodeQuadReInit(sv.mem, sv.impulse) >= 0 && CVodeSetStopTime(sv.mem, t_stop) >= 0;
  sv.counted_steps = sv.counted_rhs_evals = 0;  // CVodeReInit resets CVODE's counts
  CVodeSetRootDirection(sv.mem, sv.direction.data());
  return ok;
}

bool GroundForceIntegrator::integrateActiveFeet(Solver& sv, double h, std::array<FootContact, kMaxFeet>& contacts) {
  sv.factored = false;  // a new mobility
  N_VConst(0.0, sv.impulse);
  // Start with the step size CVODE had reached at the end of the last
  // physics step on this system (the dynamics change little from one step to
  // the next) instead of its estimate from scratch; CVODE shrinks it if the
  // error test fails.
  bool ok = restartSolver(sv, 0.0, h, std::min(sv.h_next, h), contacts);
  bool rooted = false;
  double t = 0;
  int calls = 0, roots = 0;
  // One internal BDF step at a time (roots are handled as they come); CVODE
  // stops exactly at h.
  for (; ok && t < h && calls < kMaxCvodeCallsPerStep; ++calls) {
    const int flag = CVode(sv.mem, h, sv.y, &t, CV_ONE_STEP);
    if (flag < 0) {
      ok = false;
    } else if (flag == CV_ROOT_RETURN) {
      rooted = true;
      ++roots;
      double t_quad = 0;
      ok = toggleContactsAtRoots(sv, contacts) && CVodeGetQuad(sv.mem, &t_quad, sv.impulse) >= 0 &&
           // The force law changed: the BDF history restarts from here (the
           // impulse so far carries over), its first step estimated afresh.
           restartSolver(sv, t, h, 0.0, contacts);
    }
  }
  stats_.max_solver_calls_in_a_step = std::max<int64_t>(stats_.max_solver_calls_in_a_step, calls);
  stats_.max_roots_in_a_step = std::max<int64_t>(stats_.max_roots_in_a_step, roots);
  if (ok && calls >= kMaxCvodeCallsPerStep && t < h) ++stats_.call_limit_fallbacks;
  ok = ok && t >= h * (1 - kStopTimeRelTolerance);
  double h_last = 0;
  sv.h_next = ok && !rooted && CVodeGetCurrentStep(sv.mem, &h_last) >= 0 ? h_last : 0.0;
  return ok;
}

bool GroundForceIntegrator::toggleContactsAtRoots(Solver& sv, std::array<FootContact, kMaxFeet>& contacts) {
  if (CVodeGetRootInfo(sv.mem, sv.roots.data()) < 0) return false;
  const double* Y = N_VGetArrayPointer(sv.y);
  for (int i = 0; i < sv.k; ++i) {
    if (sv.roots[i] == 0) continue;
    FootContact& c = contacts[work_->foot[i]];
    if (!c.anchored && sv.roots[i] < 0) {
      c.anchored = true;  // touchdown: anchored at the root's (x, y)
      c.anchor[0] = Y[3 * i];
      c.anchor[1] = Y[3 * i + 1];
      ++stats_.touchdowns;
    } else if (c.anchored && sv.roots[i] > 0) {
      c.anchored = false;
      work_->lifted_off[i] = true;
      ++stats_.liftoffs;
    }
  }
  return true;
}

void GroundForceIntegrator::addSolverStats(Solver& sv) {
  // CVODE counts from its last (re)initialisation: this adds what it counted
  // since the last call, before each CVodeReInit (which resets the counts)
  // and at the end of the step.
  long steps = 0, rhs = 0;
  CVodeGetNumSteps(sv.mem, &steps);
  CVodeGetNumRhsEvals(sv.mem, &rhs);
  stats_.internal_steps += steps - sv.counted_steps;
  stats_.rhs_evals += rhs - sv.counted_rhs_evals;
  sv.counted_steps = steps;
  sv.counted_rhs_evals = rhs;
  stats_.lu_setups += sv.factorisations;
  sv.factorisations = 0;
}

bool GroundForceIntegrator::storeImpulseAndEndState(Solver& sv, double h, GroundResult& result) {
  double t_quad = 0;
  if (CVodeGetQuad(sv.mem, &t_quad, sv.impulse) < 0) return false;
  const Work& w = *work_;
  const int n3 = 3 * w.k;
  const double* Q = N_VGetArrayPointer(sv.impulse);
  const double* Y = N_VGetArrayPointer(sv.y);
  for (int i = 0; i < w.k; ++i) {
    const int f = w.foot[i];
    for (int a = 0; a < 3; ++a) {
      result.mean_force[3 * f + a] = Q[3 * i + a] / h;
      result.end_state[f].p[a] = Y[3 * i + a];
      result.end_state[f].v[a] = Y[n3 + 3 * i + a];
    }
  }
  return true;
}

void GroundForceIntegrator::reanchorSlipsAndSetEndForces(std::array<FootContact, kMaxFeet>& contacts,
                                                         GroundResult& result) {
  for (int i = 0; i < work_->k; ++i) {
    const int f = work_->foot[i];
    FootContact& c = contacts[f];
    const FootPointState& e = result.end_state[f];
    if (c.anchored && params_.mu > 0 && params_.kx_n_per_m > 0) {
      double fn = -params_.ky_n_per_m * e.p[2] - params_.by_n_s_per_m * e.v[2];
      fn = std::max(fn, 0.0);
      const double limit = params_.mu * fn;
      const double sx = -params_.kx_n_per_m * (e.p[0] - c.anchor[0]);
      const double sy = -params_.kx_n_per_m * (e.p[1] - c.anchor[1]);
      const double mag = std::hypot(sx, sy);
      if (mag > limit) {
        // Move the anchor so that the spring alone sits on the friction cone.
        const double scale = mag > 0 ? limit / (params_.kx_n_per_m * mag) : 0.0;
        c.anchor[0] = e.p[0] + sx * scale;
        c.anchor[1] = e.p[1] + sy * scale;
        ++stats_.slips;
      }
    }
    groundForce(params_, c, e.p, e.v, &result.end_force[3 * f]);
  }
}

void explicitGroundForce(const GroundParams& params, const GroundProblem& problem,
                         std::array<FootContact, kMaxFeet>& contacts, GroundResult& result) {
  for (int i = 0; i < 3 * kMaxFeet; ++i) result.mean_force[i] = result.end_force[i] = 0;
  for (int i = 0; i < problem.num_feet; ++i) {
    const FootPointState& s = problem.feet[i];
    FootContact& c = contacts[i];
    if (s.p[2] < 0 && !c.anchored) {
      c.anchored = true;
      c.anchor[0] = s.p[0];
      c.anchor[1] = s.p[1];
    } else if (s.p[2] >= 0) {
      c.anchored = false;
    }
    groundForce(params, c, s.p, s.v, &result.mean_force[3 * i]);
    for (int a = 0; a < 3; ++a) result.end_force[3 * i + a] = result.mean_force[3 * i + a];
    result.end_state[i] = s;
  }
}

}  // namespace hexapod::sim
