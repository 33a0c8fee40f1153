// The learned forcing term f(phase) of a rhythmic DMP (Eq 3.3), behind one
// interface so that ELANFIS (section 3.2) and the locally weighted regression
// baseline can be swapped and compared.
//
// The input is the leg phase in radians. Implementations must be periodic and
// continuous across the wrap at 2*pi.
#pragma once

#include <Eigen/Core>
#include <iosfwd>
#include <memory>
#include <string>

namespace hexapod::motion {

class FunctionApproximator {
 public:
  virtual ~FunctionApproximator() = default;

  virtual std::unique_ptr<FunctionApproximator> clone() const = 0;
  virtual std::string typeName() const = 0;
  // Rules (ELANFIS) or basis functions (LWR): the model's size, at which the
  // two are compared. It is LWR's only meta-parameter (its width follows from
  // it). Section 3.2 calls it ELANFIS's one meta-parameter, but the premise
  // draw also has ranges, a ridge and a number of draws (ElanfisParams).
  virtual int basisCount() const = 0;

  // Offline: allocates.
  virtual Eigen::VectorXd predict(const Eigen::Ref<const Eigen::VectorXd>& phases) const = 0;
  // On the real-time path: allocates nothing. It writes into scratch owned by
  // the object, so one object must not be used from two threads at once.
  virtual double predictRealTime(double phase) const = 0;
  // The same from (cos phase, sin phase), which is all a periodic approximator
  // needs: the controller computes them once per leg for both joints.
  virtual double predictOnCircle(double cos_phase, double sin_phase) const = 0;

  // Text form with a format version; read it back with readFunctionApproximator.
  virtual void write(std::ostream& out) const = 0;
};

// Reads what FunctionApproximator::write wrote. `context` (a file name) starts
// every error message; a malformed model throws std::runtime_error naming the
// line and the field.
std::unique_ptr<FunctionApproximator> readFunctionApproximator(std::istream& in,
                                                               const std::string& context);
// The same, inside a larger file: line_number counts the lines read so far.
std::unique_ptr<FunctionApproximator> readFunctionApproximator(std::istream& in, const std::string& context,
                                                               int& line_number);

}  // namespace hexapod::motion
