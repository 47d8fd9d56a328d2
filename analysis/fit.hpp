// Least-squares fits used by the analyses.
#pragma once

#include <optional>
#include <vector>

namespace odestudy {

struct LineFit {
  double slope = 0.0;
  double intercept = 0.0;
  double r2 = 0.0;  // coefficient of determination
  std::size_t points = 0;
};

// Fits y = slope x + intercept by least squares; nullopt with fewer than two points or a
// degenerate x.
std::optional<LineFit> fit_line(const std::vector<double>& x, const std::vector<double>& y);

// Fits log(y) = p log(x) + c: the observed order p of an error y against a step x.
std::optional<LineFit> fit_loglog(const std::vector<double>& x, const std::vector<double>& y);

}  // namespace odestudy
