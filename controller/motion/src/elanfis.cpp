#include "hexapod/motion/elanfis.hpp"

#include <Eigen/QR>
#include <array>
#include <cmath>
#include <iomanip>
#include <limits>
#include <ostream>
#include <random>
#include <stdexcept>

#include "hexapod/motion/gait_demo.hpp"
#include "text_io.hpp"

namespace hexapod::motion {

namespace {

double uniform01(std::mt19937& generator) {
  return static_cast<double>(generator()) / 4294967296.0;  // [0, 1), portable
}

const char* membershipName(Membership m) { return m == Membership::Bell ? "bell" : "von_mises"; }

}  // namespace

ElanfisPremise drawElanfisPremise(const ElanfisParams& params, std::uint32_t seed) {
  if (params.rules < 1) throw std::invalid_argument("ELANFIS: rules must be at least 1");
  std::mt19937 generator(seed);
  ElanfisPremise premise;
  premise.membership = params.membership == "bell" ? Membership::Bell : Membership::VonMises;
  const int n = params.rules;
  premise.center_rad.resize(n);
  premise.width.resize(n);
  premise.exponent.resize(n);
  const double spacing = kTwoPi / n;
  for (int i = 0; i < n; ++i) {
    const double jitter = params.center_jitter * (2.0 * uniform01(generator) - 1.0);
    premise.center_rad[i] = wrapPhase(spacing * (i + jitter));
    premise.width[i] = params.width_min + (params.width_max - params.width_min) * uniform01(generator);
    const double e = uniform01(generator);
    premise.exponent[i] = premise.membership == Membership::Bell
                              ? params.bell_exponent_min + (params.bell_exponent_max - params.bell_exponent_min) * e
                              : 1.0;
  }
  return premise;
}

namespace {

// ---------------------------------------------------------------------------
// The real-time evaluation of von Mises rule bases (Eq 3.8, 3.9), bit for bit
// what the array expressions
//   w = (scaled_cos * x1 + scaled_sin * x2 - width).exp();
//   out = (w * (p * x1 + q * x2 + r)).sum() / w.sum();
// give, in one pass over the rules with no store of w, and with a cheaper
// last step of the exponential. The exps are most of a controller tick
// (docs/motion-benchmarks.md); a transition tick evaluates two gaits' rules.
//
// Why it is the same to the bit:
// - Each w_i goes through the same function as in Eigen's assignment loop:
//   whole packets through pexp_double (GenericPacketMathFunctions.h), the
//   rules past the last whole packet through std::exp (scalar_exp_op).
// - The sums follow Eigen's reduction order for a dynamic-size array
//   (Redux.h, LinearVectorizedTraversal; the arrays are aligned, so it starts
//   at 0): packets 0, 2, 4, ... into one accumulator and 1, 3, 5, ... into
//   another over the largest even number of packets, the two added, one more
//   packet if there is one, predux, then the leftover rules one at a time;
//   fewer rules than a packet: left to right.
// - pexp_double below is Eigen 3.4's, operation for operation, except its
//   final pldexp(x, n), which splits 2^n into four factors so that any n is
//   safe; here n is built in one step, which is exact when 2^n is a normal
//   double, |n| <= 1022. That holds when every argument has |a| < 700
//   (|n| <= 1011), and then Eigen's clamp to +-709.784 does nothing and its
//   final max(exp(a), a) is exp(a) (exp(a) - a >= 1), so both are left out.
//   The caller guarantees the bound: |x1|, |x2| <= 1 and
//   |h_i cos c_i| + |h_i sin c_i| + h_i < kExpArgumentBound for every rule
//   (the rounding of three operations adds under 1e-12 relative).
// Builds whose packet type is not covered below (no SIMD, or AVX without
// AVX2) and other Eigen versions take the array expressions themselves.
// tests/motion/approximator_test.cpp compares both paths bit for bit.
// ---------------------------------------------------------------------------
constexpr double kExpArgumentBound = 700.0;

using Packet = Eigen::internal::packet_traits<double>::type;
constexpr int kLanes = Eigen::internal::packet_traits<double>::size;

#if EIGEN_VERSION_AT_LEAST(3, 4, 0) && !EIGEN_VERSION_AT_LEAST(3, 4, 90)
#if defined(EIGEN_VECTORIZE_AVX512)
constexpr bool kOnePassCompiled = true;
// 2^n from n + 1023 in the low mantissa bits of a double: move them into the exponent field.
inline Packet exponentToPowerOfTwo(const Packet& biased) {
  return _mm512_castsi512_pd(_mm512_slli_epi64(_mm512_castpd_si512(biased), 52));
}
#elif defined(EIGEN_VECTORIZE_AVX2)
constexpr bool kOnePassCompiled = true;
inline Packet exponentToPowerOfTwo(const Packet& biased) {
  return _mm256_castsi256_pd(_mm256_slli_epi64(_mm256_castpd_si256(biased), 52));
}
#elif defined(EIGEN_VECTORIZE_SSE2) && !defined(EIGEN_VECTORIZE_AVX)
constexpr bool kOnePassCompiled = true;
inline Packet exponentToPowerOfTwo(const Packet& biased) {
  return _mm_castsi128_pd(_mm_slli_epi64(_mm_castpd_si128(biased), 52));
}
#else
constexpr bool kOnePassCompiled = false;
inline Packet exponentToPowerOfTwo(const Packet& biased) { return biased; }  // never used
#endif
#else
constexpr bool kOnePassCompiled = false;
inline Packet exponentToPowerOfTwo(const Packet& biased) { return biased; }  // never used
#endif

// Eigen 3.4's pexp_double for |a| < kExpArgumentBound (see above).
EIGEN_STRONG_INLINE Packet boundedExp(const Packet& a) {
  using namespace Eigen::internal;
  const Packet fx = pfloor(pmadd(pset1<Packet>(1.4426950408889634073599), a, pset1<Packet>(0.5)));
  Packet x = psub(a, pmul(fx, pset1<Packet>(0.693145751953125)));
  x = psub(x, pmul(fx, pset1<Packet>(1.42860682030941723212e-6)));
  const Packet x2 = pmul(x, x);
  Packet px = pset1<Packet>(1.26177193074810590878e-4);
  px = pmadd(px, x2, pset1<Packet>(3.02994407707441961300e-2));
  px = pmadd(px, x2, pset1<Packet>(9.99999999999999999910e-1));
  px = pmul(px, x);
  Packet qx = pset1<Packet>(3.00198505138664455042e-6);
  qx = pmadd(qx, x2, pset1<Packet>(2.52448340349684104192e-3));
  qx = pmadd(qx, x2, pset1<Packet>(2.27265548208155028766e-1));
  qx = pmadd(qx, x2, pset1<Packet>(2.00000000000000000009e0));
  x = pdiv(px, psub(qx, px));
  x = pmadd(pset1<Packet>(2.0), x, pset1<Packet>(1.0));
  // fx is an integer below 2^51 in magnitude: adding 1.5 * 2^52 + 1023 puts
  // fx + 1023 in the low mantissa bits.
  const Packet biased = padd(fx, pset1<Packet>(6755399441055744.0 + 1023.0));
  return pmul(x, exponentToPowerOfTwo(biased));
}

struct Consequents {
  const double *p, *q, *r;
};

// One rule base's premise (h_i cos c_i, h_i sin c_i, h_i) and Outputs
// consequent sets on it: total = sum w_i, weighted[o] = sum w_i f_oi.
template <int Outputs>
void vonMisesSums(int rules, const double* scaled_cos, const double* scaled_sin, const double* width,
                  const std::array<Consequents, Outputs>& f, double x1, double x2, double& total,
                  std::array<double, Outputs>& weighted) {
  using namespace Eigen::internal;
  const Packet px1 = pset1<Packet>(x1), px2 = pset1<Packet>(x2);
  // Firing strengths of the rules from i, and each output's w f, as packets.
  auto firing = [&](int i) {
    return boundedExp(
        psub(padd(pmul(ploadu<Packet>(scaled_cos + i), px1), pmul(ploadu<Packet>(scaled_sin + i), px2)),
             ploadu<Packet>(width + i)));
  };
  auto weightedOutput = [&](const Packet& w, int o, int i) {
    return pmul(w, padd(padd(pmul(ploadu<Packet>(f[o].p + i), px1), pmul(ploadu<Packet>(f[o].q + i), px2)),
                        ploadu<Packet>(f[o].r + i)));
  };
  const int packet_end = rules / kLanes * kLanes;
  const int pair_end = rules / (2 * kLanes) * (2 * kLanes);
  int next_scalar = 0;
  if (packet_end > 0) {
    Packet w = firing(0);
    Packet total0 = w, total1;
    Packet weighted0[Outputs], weighted1[Outputs];
    for (int o = 0; o < Outputs; ++o) weighted0[o] = weightedOutput(w, o, 0);
    if (packet_end > kLanes) {
      w = firing(kLanes);
      total1 = w;
      for (int o = 0; o < Outputs; ++o) weighted1[o] = weightedOutput(w, o, kLanes);
      for (int i = 2 * kLanes; i < pair_end; i += 2 * kLanes) {
        const Packet w0 = firing(i), w1 = firing(i + kLanes);
        total0 = padd(total0, w0);
        total1 = padd(total1, w1);
        for (int o = 0; o < Outputs; ++o) {
          weighted0[o] = padd(weighted0[o], weightedOutput(w0, o, i));
          weighted1[o] = padd(weighted1[o], weightedOutput(w1, o, i + kLanes));
        }
      }
      total0 = padd(total0, total1);
      for (int o = 0; o < Outputs; ++o) weighted0[o] = padd(weighted0[o], weighted1[o]);
      if (packet_end > pair_end) {
        w = firing(pair_end);
        total0 = padd(total0, w);
        for (int o = 0; o < Outputs; ++o) weighted0[o] = padd(weighted0[o], weightedOutput(w, o, pair_end));
      }
    }
    total = predux(total0);
    for (int o = 0; o < Outputs; ++o) weighted[o] = predux(weighted0[o]);
    next_scalar = packet_end;
  }
  for (int i = next_scalar; i < rules; ++i) {
    const double w = std::exp(scaled_cos[i] * x1 + scaled_sin[i] * x2 - width[i]);
    if (i == 0) {
      total = w;
    } else {
      total += w;
    }
    for (int o = 0; o < Outputs; ++o) {
      const double wf = w * (f[o].p[i] * x1 + f[o].q[i] * x2 + f[o].r[i]);
      weighted[o] = i == 0 ? wf : weighted[o] + wf;
    }
  }
}

}  // namespace

Elanfis::Elanfis(ElanfisPremise premise, Eigen::ArrayXd p, Eigen::ArrayXd q, Eigen::ArrayXd r)
    : premise_(std::move(premise)), p_(std::move(p)), q_(std::move(q)), r_(std::move(r)) {
  const Eigen::Index n = premise_.center_rad.size();
  if (n < 1 || premise_.width.size() != n || premise_.exponent.size() != n || p_.size() != n ||
      q_.size() != n || r_.size() != n) {
    throw std::invalid_argument("Elanfis: premise and consequent sizes differ");
  }
  if ((premise_.width <= 0).any()) throw std::invalid_argument("Elanfis: widths must be positive");
  center_cos_ = premise_.center_rad.cos();
  center_sin_ = premise_.center_rad.sin();
  scaled_cos_ = premise_.width * center_cos_;
  scaled_sin_ = premise_.width * center_sin_;
  scratch_.resize(n);
  // NaN or infinite parameters fail the comparison: those models take the array expressions.
  one_pass_evaluation_ = kOnePassCompiled && premise_.membership == Membership::VonMises &&
                     (scaled_cos_.abs() + scaled_sin_.abs() + premise_.width).maxCoeff() < kExpArgumentBound;
}

bool Elanfis::onePassApplies(double x1, double x2) const {
  return one_pass_evaluation_ && std::abs(x1) <= 1.0 && std::abs(x2) <= 1.0;  // false for NaN
}

void Elanfis::firingStrengths(double x1, double x2, Eigen::ArrayXd& w) const {
  if (premise_.membership == Membership::VonMises) {
    // Product of the two per-input memberships = Eq 3.9.
    w = (premise_.width * (center_cos_ * x1 + center_sin_ * x2 - 1.0)).exp();
    return;
  }
  // Generalised bell on each input; |d/a|^(2b) as exp(2b log|d/a|) (0 -> 0).
  const auto bell = [this](const Eigen::ArrayXd& distance) {
    return 1.0 / (1.0 + (2.0 * premise_.exponent * (distance / premise_.width).log()).exp());
  };
  w = bell((x1 - center_cos_).abs()) * bell((x2 - center_sin_).abs());
}

namespace {

// Normalised firing strengths times the consequent inputs: the linear system
// for (p, q, r), columns [p_1..p_R, q_1..q_R, r_1..r_R].
template <typename Firing>
Eigen::MatrixXd designMatrix(const Elanfis& model, const Eigen::Ref<const Eigen::VectorXd>& phases,
                             const Firing& firing) {
  const int rules = model.basisCount();
  Eigen::MatrixXd phi(phases.size(), 3 * rules);
  Eigen::ArrayXd w(rules);
  for (Eigen::Index k = 0; k < phases.size(); ++k) {
    const double x1 = std::cos(phases[k]), x2 = std::sin(phases[k]);
    firing(x1, x2, w);
    w /= w.sum();
    phi.row(k).segment(0, rules) = (w * x1).matrix().transpose();
    phi.row(k).segment(rules, rules) = (w * x2).matrix().transpose();
    phi.row(k).segment(2 * rules, rules) = w.matrix().transpose();
  }
  return phi;
}

}  // namespace

Elanfis Elanfis::fit(const ElanfisParams& params, std::uint32_t seed,
                     const Eigen::Ref<const Eigen::VectorXd>& phases,
                     const Eigen::Ref<const Eigen::VectorXd>& targets,
                     const Eigen::Ref<const Eigen::VectorXd>& validation_phases,
                     const Eigen::Ref<const Eigen::VectorXd>& validation_targets,
                     ElanfisFitReport* report) {
  std::vector<ElanfisFitReport> reports;
  std::vector<Elanfis> models =
      fitShared(params, seed, phases, targets, validation_phases, validation_targets, &reports);
  if (report) *report = reports[0];
  return std::move(models[0]);
}

std::vector<Elanfis> Elanfis::fitShared(const ElanfisParams& params, std::uint32_t seed,
                                        const Eigen::Ref<const Eigen::VectorXd>& phases,
                                        const Eigen::Ref<const Eigen::MatrixXd>& targets,
                                        const Eigen::Ref<const Eigen::VectorXd>& validation_phases,
                                        const Eigen::Ref<const Eigen::MatrixXd>& validation_targets,
                                        std::vector<ElanfisFitReport>* reports) {
  const Eigen::Index outputs = targets.cols();
  if (phases.size() != targets.rows() || phases.size() == 0 || outputs == 0 ||
      validation_phases.size() != validation_targets.rows() ||
      (validation_phases.size() > 0 && validation_targets.cols() != outputs)) {
    throw std::invalid_argument("Elanfis::fit: phases and targets must be non-empty and equal in size");
  }
  const int rules = params.rules;
  const int unknowns = 3 * rules;
  const int draws = std::max(1, params.draws);
  const bool ridge = params.ridge > 0;
  const bool validate = validation_phases.size() > 0;
  // Outputs are compared on a common scale: error relative to their spread.
  Eigen::ArrayXd spread(outputs);
  for (Eigen::Index o = 0; o < outputs; ++o) {
    const Eigen::VectorXd centred = targets.col(o).array() - targets.col(o).mean();
    spread[o] = std::max(1e-300, std::sqrt(centred.squaredNorm() / static_cast<double>(centred.size())));
  }

  std::vector<Elanfis> best;
  std::vector<ElanfisFitReport> best_reports;
  double best_score = std::numeric_limits<double>::infinity();
  for (int d = 0; d < draws; ++d) {
    const ElanfisPremise premise = drawElanfisPremise(params, seed + static_cast<std::uint32_t>(d));
    const Eigen::ArrayXd zeros = Eigen::ArrayXd::Zero(rules);
    const Elanfis shape(premise, zeros, zeros, zeros);
    auto firing = [&shape](double x1, double x2, Eigen::ArrayXd& w) { shape.firingStrengths(x1, x2, w); };
    const Eigen::MatrixXd phi = designMatrix(shape, phases, firing);

    Eigen::MatrixXd a(phi.rows() + (ridge ? unknowns : 0), unknowns);
    Eigen::MatrixXd b = Eigen::MatrixXd::Zero(a.rows(), outputs);
    a.topRows(phi.rows()) = phi;
    b.topRows(phi.rows()) = targets;
    if (ridge) a.bottomRows(unknowns) = std::sqrt(params.ridge) * Eigen::MatrixXd::Identity(unknowns, unknowns);
    // Rank-revealing: widely overlapping memberships make phi nearly rank
    // deficient. One factorisation serves every output (same premise).
    const Eigen::MatrixXd theta = a.completeOrthogonalDecomposition().solve(b);

    std::vector<Elanfis> models;
    std::vector<ElanfisFitReport> draw_reports;
    double score = 0;
    for (Eigen::Index o = 0; o < outputs; ++o) {
      models.emplace_back(premise, theta.col(o).segment(0, rules).array(), theta.col(o).segment(rules, rules).array(),
                          theta.col(o).segment(2 * rules, rules).array());
      ElanfisFitReport r;
      r.chosen_draw = d;
      r.train_rms =
          std::sqrt((phi * theta.col(o) - targets.col(o)).squaredNorm() / static_cast<double>(targets.rows()));
      r.validation_rms = validate ? std::sqrt((models.back().predict(validation_phases) - validation_targets.col(o))
                                                  .squaredNorm() /
                                              static_cast<double>(validation_targets.rows()))
                                  : r.train_rms;
      score += (r.validation_rms / spread[o]) * (r.validation_rms / spread[o]);
      draw_reports.push_back(r);
    }
    if (score < best_score) {
      best_score = score;
      best = std::move(models);
      best_reports = std::move(draw_reports);
    }
  }
  if (reports) *reports = best_reports;
  return best;
}

bool Elanfis::sharesPremiseWith(const Elanfis& other) const {
  return premise_.membership == other.premise_.membership && basisCount() == other.basisCount() &&
         (premise_.center_rad == other.premise_.center_rad).all() && (premise_.width == other.premise_.width).all() &&
         (premise_.exponent == other.premise_.exponent).all();
}

void Elanfis::predictSharedPremise(const Elanfis& first, const Elanfis& second, double x1, double x2,
                                   double& out_first, double& out_second) {
  if (!first.onePassApplies(x1, x2)) {
    predictSharedPremiseWithArrays(first, second, x1, x2, out_first, out_second);
    return;
  }
  // One set of firing strengths (Eq 3.9) for both rule bases.
  double total = 0;
  std::array<double, 2> weighted{};
  vonMisesSums<2>(first.basisCount(), first.scaled_cos_.data(), first.scaled_sin_.data(), first.premise_.width.data(),
                  {Consequents{first.p_.data(), first.q_.data(), first.r_.data()},
                   Consequents{second.p_.data(), second.q_.data(), second.r_.data()}},
                  x1, x2, total, weighted);
  out_first = weighted[0] / total;  // Eq 3.8
  out_second = weighted[1] / total;
}

void Elanfis::predictSharedPremiseWithArrays(const Elanfis& first, const Elanfis& second, double x1, double x2,
                                             double& out_first, double& out_second) {
  if (first.premise_.membership == Membership::Bell) {
    out_first = first.predictOnCircleWithArrays(x1, x2);
    out_second = second.predictOnCircleWithArrays(x1, x2);
    return;
  }
  // scratch_ is sized once: no allocation.
  Eigen::ArrayXd& w = first.scratch_;
  w = (first.scaled_cos_ * x1 + first.scaled_sin_ * x2 - first.premise_.width).exp();
  const double total = w.sum();
  out_first = (w * (first.p_ * x1 + first.q_ * x2 + first.r_)).sum() / total;     // Eq 3.8
  out_second = (w * (second.p_ * x1 + second.q_ * x2 + second.r_)).sum() / total;
}

std::unique_ptr<FunctionApproximator> Elanfis::clone() const { return std::make_unique<Elanfis>(*this); }

Eigen::VectorXd Elanfis::predict(const Eigen::Ref<const Eigen::VectorXd>& phases) const {
  Eigen::VectorXd out(phases.size());
  Eigen::ArrayXd w(basisCount());
  for (Eigen::Index k = 0; k < phases.size(); ++k) {
    const double x1 = std::cos(phases[k]), x2 = std::sin(phases[k]);
    firingStrengths(x1, x2, w);
    out[k] = (w * (p_ * x1 + q_ * x2 + r_)).sum() / w.sum();
  }
  return out;
}

double Elanfis::predictRealTime(double phase) const {
  return predictOnCircle(std::cos(phase), std::sin(phase));
}

double Elanfis::predictOnCircle(double x1, double x2) const {
  if (!onePassApplies(x1, x2)) return predictOnCircleWithArrays(x1, x2);
  double total = 0;
  std::array<double, 1> weighted{};
  vonMisesSums<1>(basisCount(), scaled_cos_.data(), scaled_sin_.data(), premise_.width.data(),
                  {Consequents{p_.data(), q_.data(), r_.data()}}, x1, x2, total, weighted);
  return weighted[0] / total;  // Eq 3.8, normalised strengths
}

double Elanfis::predictOnCircleWithArrays(double x1, double x2) const {
  if (premise_.membership == Membership::Bell) {
    firingStrengths(x1, x2, scratch_);  // same size every call: no allocation
    return (scratch_ * (p_ * x1 + q_ * x2 + r_)).sum() / scratch_.sum();  // Eq 3.8
  }
  // von Mises, one pass: w_i = exp(h_i cos c_i x1 + h_i sin c_i x2 - h_i) (Eq 3.9).
  scratch_ = (scaled_cos_ * x1 + scaled_sin_ * x2 - premise_.width).exp();
  return (scratch_ * (p_ * x1 + q_ * x2 + r_)).sum() / scratch_.sum();  // Eq 3.8, normalised strengths
}

void Elanfis::write(std::ostream& out) const {
  out << "elanfis " << kFormatVersion << "\n";
  out << "membership " << membershipName(premise_.membership) << "\n";
  out << "rules " << basisCount() << "\n";
  out << "# rule centre_rad width exponent p q r\n";
  out << std::setprecision(17);
  for (int i = 0; i < basisCount(); ++i) {
    out << "rule " << premise_.center_rad[i] << ' ' << premise_.width[i] << ' ' << premise_.exponent[i] << ' '
        << p_[i] << ' ' << q_[i] << ' ' << r_[i] << "\n";
  }
}

Elanfis Elanfis::read(std::istream& in, const std::string& context, int& line_number) {
  detail::TextReader reader(in, context, line_number);
  ElanfisPremise premise;
  const std::string membership = reader.word("membership");
  if (membership == "von_mises") {
    premise.membership = Membership::VonMises;
  } else if (membership == "bell") {
    premise.membership = Membership::Bell;
  } else {
    reader.fail("membership: '" + membership + "' is neither von_mises nor bell");
  }
  const int rules = reader.integer("rules");
  if (rules < 1 || rules > 100000) reader.fail("rules: " + std::to_string(rules) + " is not a rule count");
  premise.center_rad.resize(rules);
  premise.width.resize(rules);
  premise.exponent.resize(rules);
  Eigen::ArrayXd p(rules), q(rules), r(rules);
  for (int i = 0; i < rules; ++i) {
    const auto v = reader.expect("rule", 6);
    premise.center_rad[i] = reader.toNumber(v[0], "rule centre");
    premise.width[i] = reader.toNumber(v[1], "rule width");
    if (premise.width[i] <= 0) reader.fail("rule width: must be positive");
    premise.exponent[i] = reader.toNumber(v[2], "rule exponent");
    p[i] = reader.toNumber(v[3], "rule p");
    q[i] = reader.toNumber(v[4], "rule q");
    r[i] = reader.toNumber(v[5], "rule r");
  }
  return Elanfis(std::move(premise), p, q, r);
}

}  // namespace hexapod::motion
