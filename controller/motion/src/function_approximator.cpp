#include "hexapod/motion/function_approximator.hpp"

#include "hexapod/motion/elanfis.hpp"
#include "hexapod/motion/lwr.hpp"
#include "text_io.hpp"

namespace hexapod::motion {

std::unique_ptr<FunctionApproximator> readFunctionApproximator(std::istream& in, const std::string& context) {
  int line = 0;
  return readFunctionApproximator(in, context, line);
}

std::unique_ptr<FunctionApproximator> readFunctionApproximator(std::istream& in, const std::string& context,
                                                               int& line_number) {
  detail::TextReader reader(in, context, line_number);
  const auto header = reader.next("a model header ('elanfis 1' or 'lwr 1')");
  if (header.size() != 2) reader.fail("expected a model header '<type> <format version>'");
  const int version = reader.toInteger(header[1], header[0] + " format version");
  if (header[0] == "elanfis") {
    if (version != Elanfis::kFormatVersion) {
      reader.fail("elanfis format version " + header[1] + " is not supported (this build reads " +
                  std::to_string(Elanfis::kFormatVersion) + ")");
    }
    return std::make_unique<Elanfis>(Elanfis::read(in, context, line_number));
  }
  if (header[0] == "lwr") {
    if (version != LocallyWeightedRegression::kFormatVersion) {
      reader.fail("lwr format version " + header[1] + " is not supported");
    }
    return std::make_unique<LocallyWeightedRegression>(LocallyWeightedRegression::read(in, context, line_number));
  }
  reader.fail("unknown model type '" + header[0] + "' (expected elanfis or lwr)");
}

}  // namespace hexapod::motion
