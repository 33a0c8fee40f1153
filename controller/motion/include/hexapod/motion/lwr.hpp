// Baseline forcing-term approximator: locally weighted regression with von
// Mises bases, as in the rhythmic-DMP literature (Ijspeert et al. 2013; Gams et
// al. 2009): psi_i = exp(h (cos(phase - c_i) - 1)) (Eq 3.9), centres evenly
// spaced, one width h = width_per_basis * N for all, and each weight found by
// its own weighted regression, w_i = sum(psi_i f) / sum(psi_i) (amplitude r = 1).
// f = sum(psi_i w_i) / sum(psi_i).
#pragma once

#include "hexapod/motion/function_approximator.hpp"

namespace hexapod::motion {

class LocallyWeightedRegression final : public FunctionApproximator {
 public:
  // The literature's usual width: h = 2.5 N.
  static constexpr double kDefaultWidthPerBasis = 2.5;

  LocallyWeightedRegression(Eigen::ArrayXd centers_rad, Eigen::ArrayXd widths, Eigen::ArrayXd weights);

  static LocallyWeightedRegression fit(int bases, const Eigen::Ref<const Eigen::VectorXd>& phases,
                                       const Eigen::Ref<const Eigen::VectorXd>& targets,
                                       double width_per_basis = kDefaultWidthPerBasis);

  std::unique_ptr<FunctionApproximator> clone() const override;
  std::string typeName() const override { return "lwr"; }
  int basisCount() const override { return static_cast<int>(centers_.size()); }
  Eigen::VectorXd predict(const Eigen::Ref<const Eigen::VectorXd>& phases) const override;
  double predictRealTime(double phase) const override;
  double predictOnCircle(double cos_phase, double sin_phase) const override;
  void write(std::ostream& out) const override;
  static LocallyWeightedRegression read(std::istream& in, const std::string& context, int& line_number);

  static constexpr int kFormatVersion = 1;

 private:
  Eigen::ArrayXd centers_, widths_, weights_;
  Eigen::ArrayXd center_cos_, center_sin_;
  mutable Eigen::ArrayXd scratch_;
};

}  // namespace hexapod::motion
