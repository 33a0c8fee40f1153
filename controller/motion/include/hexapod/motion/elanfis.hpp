// ELANFIS (thesis section 3.2; Pillai, Pushpak and Nair's extreme learning
// ANFIS): an ANFIS whose premise (membership) parameters are drawn once at
// random and never trained, and whose first-order Sugeno consequents are solved
// in one shot by least squares.
//
// Inputs. The phase is periodic, so the rules see x = (cos phase, sin phase),
// never the raw phase: a consequent linear in a raw phase would jump at the wrap.
// Rule i: if x1 is A_i and x2 is B_i then f_i = p_i x1 + q_i x2 + r_i.
// Firing strength w_i = mu_Ai(x1) * mu_Bi(x2) (product T-norm, Eq 3.7); output
// sum(w_i f_i) / sum(w_i) (Eq 3.8 with normalised strengths).
//
// Memberships, with (m1, m2) = (cos c_i, sin c_i) the rule's centre on the circle:
//   von Mises:  mu_d(x) = exp(h_i m_d (x - m_d)); the product is exactly
//               exp(h_i (cos(phase - c_i) - 1)), Eq 3.9.
//   bell:       mu_d(x) = 1 / (1 + |(x - m_d) / a_i|^(2 b_i)), the generalised
//               bell ("ball shape function") on each input; a_i is about the
//               half width in radians of phase.
#pragma once

#include <cstdint>
#include <vector>

#include "hexapod/config.hpp"
#include "hexapod/motion/function_approximator.hpp"

namespace hexapod::motion {

enum class Membership { VonMises, Bell };

struct ElanfisPremise {
  Membership membership = Membership::VonMises;
  Eigen::ArrayXd center_rad;  // c_i
  Eigen::ArrayXd width;       // von Mises h_i, or bell a_i
  Eigen::ArrayXd exponent;    // bell b_i (1 for von Mises, unused)
  int rules() const { return static_cast<int>(center_rad.size()); }
};

// Centres evenly spaced around the circle, each moved by a uniform jitter of
// +-center_jitter of the spacing; widths uniform in [width_min, width_max],
// bell exponents uniform in [bell_exponent_min, bell_exponent_max]. The draw is
// a pure function of (params, seed): std::mt19937 is the same everywhere and the
// uniform mapping is ours, not the library's.
ElanfisPremise drawElanfisPremise(const ElanfisParams& params, std::uint32_t seed);

struct ElanfisFitReport {
  int chosen_draw = 0;
  double train_rms = 0;       // of the forcing term, on the training samples
  double validation_rms = 0;  // on the held-out samples (= train_rms if none)
};

class Elanfis final : public FunctionApproximator {
 public:
  Elanfis(ElanfisPremise premise, Eigen::ArrayXd p, Eigen::ArrayXd q, Eigen::ArrayXd r);

  // Best of params.draws premise draws (seeds seed, seed+1, ...), judged on the
  // validation samples; consequents by a complete orthogonal decomposition of
  // the ridge-augmented system [Phi; sqrt(ridge) I] theta = [t; 0].
  static Elanfis fit(const ElanfisParams& params, std::uint32_t seed,
                     const Eigen::Ref<const Eigen::VectorXd>& phases,
                     const Eigen::Ref<const Eigen::VectorXd>& targets,
                     const Eigen::Ref<const Eigen::VectorXd>& validation_phases,
                     const Eigen::Ref<const Eigen::VectorXd>& validation_targets,
                     ElanfisFitReport* report = nullptr);

  // Several outputs on the same inputs (a leg's hip and knee, which share the
  // leg's oscillator, section 3.3) with one premise: each draw is scored by
  // the sum over outputs of (validation RMS / target spread)^2, and one
  // factorisation solves every output's consequents. Column o of `targets` is
  // output o; the result has one model per column.
  static std::vector<Elanfis> fitShared(const ElanfisParams& params, std::uint32_t seed,
                                        const Eigen::Ref<const Eigen::VectorXd>& phases,
                                        const Eigen::Ref<const Eigen::MatrixXd>& targets,
                                        const Eigen::Ref<const Eigen::VectorXd>& validation_phases,
                                        const Eigen::Ref<const Eigen::MatrixXd>& validation_targets,
                                        std::vector<ElanfisFitReport>* reports = nullptr);

  bool sharesPremiseWith(const Elanfis& other) const;
  // Both models' outputs from one evaluation of the shared firing strengths
  // (the real-time path of the controller); requires sharesPremiseWith.
  static void predictSharedPremise(const Elanfis& first, const Elanfis& second, double cos_phase,
                                   double sin_phase, double& out_first, double& out_second);

  // predictSharedPremise and predictOnCircle take one pass over the rules
  // (elanfis.cpp) when onePassEvaluation() and |cos_phase|, |sin_phase| <= 1:
  // von Mises rules whose exponent arguments stay within +-700, in a build
  // whose SIMD packet the pass covers. Its result is, to the bit, that of the
  // Eigen array expressions below, which every other case takes; the tests
  // compare the two.
  bool onePassEvaluation() const { return one_pass_evaluation_; }
  static void predictSharedPremiseWithArrays(const Elanfis& first, const Elanfis& second, double cos_phase,
                                             double sin_phase, double& out_first, double& out_second);
  double predictOnCircleWithArrays(double cos_phase, double sin_phase) const;

  std::unique_ptr<FunctionApproximator> clone() const override;
  std::string typeName() const override { return "elanfis"; }
  int basisCount() const override { return premise_.rules(); }
  Eigen::VectorXd predict(const Eigen::Ref<const Eigen::VectorXd>& phases) const override;
  double predictRealTime(double phase) const override;
  double predictOnCircle(double cos_phase, double sin_phase) const override;
  void write(std::ostream& out) const override;
  // After the "elanfis <version>" header has been consumed.
  static Elanfis read(std::istream& in, const std::string& context, int& line_number);

  static constexpr int kFormatVersion = 1;
  const ElanfisPremise& premise() const { return premise_; }

 private:
  void firingStrengths(double x1, double x2, Eigen::ArrayXd& w) const;
  // The one-pass evaluation (elanfis.cpp) gives the array expressions' result
  // to the bit for this model and input.
  bool onePassApplies(double cos_phase, double sin_phase) const;

  ElanfisPremise premise_;
  Eigen::ArrayXd center_cos_, center_sin_;  // derived from the centres
  Eigen::ArrayXd scaled_cos_, scaled_sin_;  // h_i cos c_i, h_i sin c_i
  Eigen::ArrayXd p_, q_, r_;                 // consequents
  mutable Eigen::ArrayXd scratch_;           // firing strengths, sized once
  bool one_pass_evaluation_ = false;             // von Mises, this build, every rule's exponent bounded
};

}  // namespace hexapod::motion
