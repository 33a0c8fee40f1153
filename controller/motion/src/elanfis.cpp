#include "hexapod/motion/elanfis.hpp"

#include <Eigen/QR>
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
  if (first.premise_.membership == Membership::Bell) {
    out_first = first.predictOnCircle(x1, x2);
    out_second = second.predictOnCircle(x1, x2);
    return;
  }
  // One set of firing strengths (Eq 3.9) for both rule bases, as one array
  // expression so that Eigen evaluates exp two lanes at a time (the exps are
  // most of the controller step). scratch_ is sized once: no allocation.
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
