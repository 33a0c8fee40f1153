#include "hexapod/motion/lwr.hpp"

#include <cmath>
#include <iomanip>
#include <ostream>
#include <stdexcept>

#include "hexapod/motion/gait_demo.hpp"
#include "text_io.hpp"

namespace hexapod::motion {

LocallyWeightedRegression::LocallyWeightedRegression(Eigen::ArrayXd centers_rad, Eigen::ArrayXd widths,
                                                     Eigen::ArrayXd weights)
    : centers_(std::move(centers_rad)), widths_(std::move(widths)), weights_(std::move(weights)) {
  if (centers_.size() < 1 || widths_.size() != centers_.size() || weights_.size() != centers_.size()) {
    throw std::invalid_argument("LocallyWeightedRegression: sizes differ");
  }
  center_cos_ = centers_.cos();
  center_sin_ = centers_.sin();
  scratch_.resize(centers_.size());
}

LocallyWeightedRegression LocallyWeightedRegression::fit(int bases, const Eigen::Ref<const Eigen::VectorXd>& phases,
                                                         const Eigen::Ref<const Eigen::VectorXd>& targets,
                                                         double width_per_basis) {
  if (bases < 1 || phases.size() != targets.size() || phases.size() == 0) {
    throw std::invalid_argument("LocallyWeightedRegression::fit: bad sizes");
  }
  Eigen::ArrayXd centers(bases), weights(bases);
  const Eigen::ArrayXd widths = Eigen::ArrayXd::Constant(bases, width_per_basis * bases);
  for (int i = 0; i < bases; ++i) centers[i] = kTwoPi * i / bases;
  for (int i = 0; i < bases; ++i) {
    // Per-basis weighted regression on the input s = r = 1: a weighted mean.
    const Eigen::ArrayXd psi = (widths[i] * ((phases.array() - centers[i]).cos() - 1.0)).exp();
    weights[i] = (psi * targets.array()).sum() / psi.sum();
  }
  return LocallyWeightedRegression(centers, widths, weights);
}

std::unique_ptr<FunctionApproximator> LocallyWeightedRegression::clone() const {
  return std::make_unique<LocallyWeightedRegression>(*this);
}

Eigen::VectorXd LocallyWeightedRegression::predict(const Eigen::Ref<const Eigen::VectorXd>& phases) const {
  Eigen::VectorXd out(phases.size());
  for (Eigen::Index k = 0; k < phases.size(); ++k) out[k] = predictRealTime(phases[k]);
  return out;
}

double LocallyWeightedRegression::predictRealTime(double phase) const {
  return predictOnCircle(std::cos(phase), std::sin(phase));
}

double LocallyWeightedRegression::predictOnCircle(double x1, double x2) const {
  scratch_ = (widths_ * (center_cos_ * x1 + center_sin_ * x2 - 1.0)).exp();  // Eq 3.9
  return (scratch_ * weights_).sum() / scratch_.sum();
}

void LocallyWeightedRegression::write(std::ostream& out) const {
  out << "lwr " << kFormatVersion << "\n";
  out << "bases " << basisCount() << "\n";
  out << "# basis centre_rad width weight\n" << std::setprecision(17);
  for (int i = 0; i < basisCount(); ++i) out << "basis " << centers_[i] << ' ' << widths_[i] << ' ' << weights_[i] << "\n";
}

LocallyWeightedRegression LocallyWeightedRegression::read(std::istream& in, const std::string& context,
                                                          int& line_number) {
  detail::TextReader reader(in, context, line_number);
  const int bases = reader.integer("bases");
  if (bases < 1 || bases > 100000) reader.fail("bases: " + std::to_string(bases) + " is not a basis count");
  Eigen::ArrayXd c(bases), h(bases), w(bases);
  for (int i = 0; i < bases; ++i) {
    const auto v = reader.expect("basis", 3);
    c[i] = reader.toNumber(v[0], "basis centre");
    h[i] = reader.toNumber(v[1], "basis width");
    if (h[i] <= 0) reader.fail("basis width: must be positive");
    w[i] = reader.toNumber(v[2], "basis weight");
  }
  return LocallyWeightedRegression(c, h, w);
}

}  // namespace hexapod::motion
