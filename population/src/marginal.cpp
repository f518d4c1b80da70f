#include "drivepop/population/marginal.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include <boost/math/special_functions/digamma.hpp>
#include <boost/math/special_functions/gamma.hpp>
#include <boost/math/special_functions/trigamma.hpp>

#include "drivepop/support/format.hpp"
#include "drivepop/support/log_gamma.hpp"
#include "drivepop/support/nelder_mead.hpp"
#include "drivepop/support/normal.hpp"

namespace drivepop::population {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kLog2Pi = 1.8378770664093454836;

using support::log_gamma;
using support::normal_cdf;
using support::normal_quantile;
using support::normal_sf;

double norm_log_cdf(double z) {
  if (z > -30.0) return std::log(support::normal_cdf(z));
  // Mills-ratio asymptotics far in the lower tail.
  return -0.5 * z * z - std::log(-z) - 0.5 * kLog2Pi;
}

std::string fmt(double v) {
  return support::digits(v, 6);
}

std::size_t n_params(Family f) {
  return f == Family::kLognormal3 ? 3 : 2;
}

// Nelder-Mead with the simplex held in rank order, restarted twice from its result (a
// degenerate simplex can stall). Returns the best point.
std::vector<double> nelder_mead(const support::Objective& f, std::vector<double> x0,
                                const std::vector<double>& step, int max_evals) {
  support::NelderMeadOptions o;
  o.max_evaluations = static_cast<std::size_t>(max_evals);
  o.f_tolerance = 1e-13;
  o.x_tolerance = 1e-10;
  o.simplex = support::NelderMeadOptions::Simplex::kRanked;
  for (int restart = 0; restart < 3; ++restart) x0 = support::nelder_mead(f, x0, step, o).x;
  return x0;
}

FamilyFit refuse(FamilyFit r, std::string why) {
  r.ok = false;
  r.reason = std::move(why);
  r.params.clear();
  return r;
}

}  // namespace

std::string_view family_name(Family f) {
  switch (f) {
    case Family::kLognormal:
      return "lognormal";
    case Family::kGamma:
      return "gamma";
    case Family::kWeibull:
      return "weibull";
    case Family::kTruncatedNormal:
      return "truncated_normal";
    case Family::kLognormal3:
      return "lognormal3";
  }
  return "?";
}

Family family_from_name(std::string_view name) {
  for (Family f : kAllFamilies)
    if (family_name(f) == name) return f;
  throw std::invalid_argument("unknown distribution family '" + std::string(name) +
                              "' (known: lognormal, gamma, weibull, truncated_normal, lognormal3)");
}

std::vector<std::string_view> family_parameter_names(Family f) {
  switch (f) {
    case Family::kLognormal:
      return {"mu", "sigma"};
    case Family::kGamma:
    case Family::kWeibull:
      return {"shape", "scale"};
    case Family::kTruncatedNormal:
      return {"mu", "sigma"};
    case Family::kLognormal3:
      return {"mu", "sigma", "location"};
  }
  return {};
}

void validate(const Continuous& c) {
  const auto names = family_parameter_names(c.family);
  if (c.params.size() != names.size())
    throw std::invalid_argument(std::string(family_name(c.family)) + " needs " +
                                std::to_string(names.size()) + " parameters, got " +
                                std::to_string(c.params.size()));
  for (std::size_t i = 0; i < names.size(); ++i)
    if (!std::isfinite(c.params[i]))
      throw std::invalid_argument(std::string(family_name(c.family)) + " " + std::string(names[i]) +
                                  " = " + fmt(c.params[i]) + " violates finite value");
  auto positive = [&](std::size_t i) {
    if (!(c.params[i] > 0.0))
      throw std::invalid_argument(std::string(family_name(c.family)) + " " + std::string(names[i]) +
                                  " = " + fmt(c.params[i]) + " violates " + std::string(names[i]) +
                                  " > 0");
  };
  switch (c.family) {
    case Family::kLognormal:
    case Family::kTruncatedNormal:
      positive(1);
      break;
    case Family::kGamma:
    case Family::kWeibull:
      positive(0);
      positive(1);
      break;
    case Family::kLognormal3:
      positive(1);
      if (!(c.params[2] >= 0.0))
        throw std::invalid_argument("lognormal3 location = " + fmt(c.params[2]) +
                                    " violates location >= 0");
      break;
  }
}

double Continuous::cdf(double x) const {
  const auto& p = params;
  switch (family) {
    case Family::kLognormal:
      return x <= 0.0 ? 0.0 : normal_cdf((std::log(x) - p[0]) / p[1]);
    case Family::kGamma:
      return x <= 0.0 ? 0.0 : boost::math::gamma_p(p[0], x / p[1]);
    case Family::kWeibull:
      return x <= 0.0 ? 0.0 : -std::expm1(-std::pow(x / p[1], p[0]));
    case Family::kTruncatedNormal: {
      if (x <= 0.0) return 0.0;
      const double a = -p[0] / p[1], z = (x - p[0]) / p[1];
      return a < 0.0 ? (normal_cdf(z) - normal_cdf(a)) / normal_sf(a)
                     : 1.0 - normal_sf(z) / normal_sf(a);
    }
    case Family::kLognormal3:
      return x <= p[2] ? 0.0 : normal_cdf((std::log(x - p[2]) - p[0]) / p[1]);
  }
  return 0.0;
}

double Continuous::quantile(double q) const {
  if (!(q > 0.0 && q < 1.0))
    throw std::invalid_argument("quantile: probability " + fmt(q) + " violates 0 < p < 1");
  const auto& p = params;
  switch (family) {
    case Family::kLognormal:
      return std::exp(p[0] + p[1] * normal_quantile(q));
    case Family::kGamma:
      return p[1] * boost::math::gamma_p_inv(p[0], q);
    case Family::kWeibull:
      return p[1] * std::pow(-std::log1p(-q), 1.0 / p[0]);
    case Family::kTruncatedNormal: {
      const double a = -p[0] / p[1];
      const double z = a < 0.0 ? normal_quantile(normal_cdf(a) + q * normal_sf(a))
                               : -normal_quantile((1.0 - q) * normal_sf(a));
      return std::max(p[0] + p[1] * z, std::numeric_limits<double>::min());
    }
    case Family::kLognormal3:
      return p[2] + std::exp(p[0] + p[1] * normal_quantile(q));
  }
  return 0.0;
}

double Continuous::log_pdf(double x) const {
  const auto& p = params;
  switch (family) {
    case Family::kLognormal: {
      if (x <= 0.0) return -kInf;
      const double z = (std::log(x) - p[0]) / p[1];
      return -0.5 * z * z - std::log(x) - std::log(p[1]) - 0.5 * kLog2Pi;
    }
    case Family::kGamma:
      if (x <= 0.0) return -kInf;
      return (p[0] - 1.0) * std::log(x) - x / p[1] - log_gamma(p[0]) - p[0] * std::log(p[1]);
    case Family::kWeibull: {
      if (x <= 0.0) return -kInf;
      const double r = x / p[1];
      return std::log(p[0] / p[1]) + (p[0] - 1.0) * std::log(r) - std::pow(r, p[0]);
    }
    case Family::kTruncatedNormal: {
      if (x <= 0.0) return -kInf;
      const double z = (x - p[0]) / p[1];
      return -0.5 * z * z - std::log(p[1]) - 0.5 * kLog2Pi - norm_log_cdf(p[0] / p[1]);
    }
    case Family::kLognormal3: {
      if (x <= p[2]) return -kInf;
      const double w = std::log(x - p[2]), z = (w - p[0]) / p[1];
      return -0.5 * z * z - w - std::log(p[1]) - 0.5 * kLog2Pi;
    }
  }
  return -kInf;
}

double ks_statistic(std::span<const double> sorted, const Continuous& c) {
  const double n = static_cast<double>(sorted.size());
  double d = 0.0;
  for (std::size_t i = 0; i < sorted.size(); ++i) {
    const double f = c.cdf(sorted[i]);
    d = std::max({d, static_cast<double>(i + 1) / n - f, f - static_cast<double>(i) / n});
  }
  return d;
}

double ks_p_value(double d, std::size_t n) {
  const double sn = std::sqrt(static_cast<double>(n));
  const double lambda = (sn + 0.12 + 0.11 / sn) * d;
  if (lambda < 0.3) return 1.0;
  double p = 0.0;
  for (int k = 1; k <= 100; ++k) {
    const double term = std::exp(-2.0 * k * k * lambda * lambda);
    p += (k % 2 ? 2.0 : -2.0) * term;
    if (term < 1e-16) break;
  }
  return std::clamp(p, 0.0, 1.0);
}

double anderson_darling_statistic(std::span<const double> sorted, const Continuous& c) {
  const std::size_t n = sorted.size();
  double s = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double lo = std::clamp(c.cdf(sorted[i]), 1e-300, 1.0 - 1e-16);
    const double hi = std::clamp(c.cdf(sorted[n - 1 - i]), 1e-300, 1.0 - 1e-16);
    s += static_cast<double>(2 * i + 1) * (std::log(lo) + std::log1p(-hi));
  }
  return -static_cast<double>(n) - s / static_cast<double>(n);
}

namespace {

// The sorted sample and the moments the estimators share (1/n normalisation, as the MLEs use).
struct Sample {
  std::vector<double> x;  // sorted ascending
  double n = 0, mean = 0, mean_log = 0, var = 0, var_log = 0;
};

Sample describe_sample(std::span<const double> positive) {
  Sample s;
  s.x.assign(positive.begin(), positive.end());
  std::sort(s.x.begin(), s.x.end());
  s.n = static_cast<double>(s.x.size());
  for (double v : s.x) {
    s.mean += v / s.n;
    s.mean_log += std::log(v) / s.n;
  }
  for (double v : s.x) {
    s.var += (v - s.mean) * (v - s.mean) / s.n;
    s.var_log += (std::log(v) - s.mean_log) * (std::log(v) - s.mean_log) / s.n;
  }
  return s;
}

// A maximum-likelihood estimate, or (params empty) why there is none.
struct Estimate {
  std::vector<double> params;
  std::string refusal;
};

Estimate refused(std::string why) {
  return {{}, std::move(why)};
}

Estimate mle_lognormal(const Sample& s) {
  return {{s.mean_log, std::sqrt(s.var_log)}, {}};
}

// Shape from log(mean) - mean(log) by Newton's method from Minka's starting point.
Estimate mle_gamma(const Sample& s) {
  const double d = std::log(s.mean) - s.mean_log;
  if (!(d > 1e-12)) return refused("log(mean) - mean(log) = " + fmt(d) + " <= 0");
  double shape = (3.0 - d + std::sqrt((d - 3.0) * (d - 3.0) + 24.0 * d)) / (12.0 * d);
  for (int it = 0; it < 100; ++it) {
    const double g = std::log(shape) - boost::math::digamma(shape) - d;
    const double dg = 1.0 / shape - boost::math::trigamma(shape);
    double next = shape - g / dg;
    if (!(next > 0.0)) next = 0.5 * shape;
    const bool done = std::abs(next - shape) <= 1e-15 * shape;
    shape = next;
    if (done) break;
  }
  if (!(shape < 1e6))
    return refused("shape " + fmt(shape) + " at its bound 1e6 (values nearly equal)");
  return {{shape, s.mean / shape}, {}};
}

// Shape by bisection (in log shape) on the profile score, scale in closed form.
Estimate mle_weibull(const Sample& s) {
  const double xmax = s.x.back();
  auto score = [&](double shape) {
    double s0 = 0.0, s1 = 0.0, ml = 0.0;
    for (double v : s.x) {
      const double y = v / xmax, ly = std::log(y), yk = std::pow(y, shape);
      s0 += yk;
      s1 += yk * ly;
      ml += ly / s.n;
    }
    return s1 / s0 - 1.0 / shape - ml;
  };
  double lo = std::log(1e-2), hi = std::log(1e3);
  if (score(std::exp(hi)) < 0.0)
    return refused("shape at its upper bound 1000 (values nearly equal)");
  if (score(std::exp(lo)) > 0.0) return refused("shape at its lower bound 0.01");
  for (int it = 0; it < 200 && hi - lo > 1e-15; ++it) {
    const double mid = 0.5 * (lo + hi);
    (score(std::exp(mid)) < 0.0 ? lo : hi) = mid;
  }
  const double shape = std::exp(0.5 * (lo + hi));
  double m = 0.0;
  for (double v : s.x) m += std::pow(v / xmax, shape) / s.n;
  return {{shape, xmax * std::pow(m, 1.0 / shape)}, {}};
}

// Nelder-Mead on (mu/sd, log(sigma/sd)), sd the sample's standard deviation.
Estimate mle_truncated_normal(const Sample& s) {
  const double sd = std::sqrt(s.var);
  auto nll = [&](const std::vector<double>& q) {
    const double mu = q[0] * sd, sigma = std::exp(q[1]) * sd;
    if (mu / sigma < -30.0 || !std::isfinite(sigma)) return kInf;
    double l = 0.0;
    for (double v : s.x) {
      const double z = (v - mu) / sigma;
      l += 0.5 * z * z;
    }
    return l + s.n * (std::log(sigma) + norm_log_cdf(mu / sigma));
  };
  const auto q = nelder_mead(nll, {s.mean / sd, 0.0}, {0.5, 0.3}, 4000);
  const double mu = q[0] * sd, sigma = std::exp(q[1]) * sd;
  if (mu / sigma < -6.0)
    return refused("mu/sigma = " + fmt(mu / sigma) +
                   " runs away below 0: no interior maximum (the data are as skewed as an "
                   "exponential)");
  return {{mu, sigma}, {}};
}

// Maximum of f on [a, b] by golden-section search, to |b - a| <= 1e-13.
template <class F>
double golden_section_max(F f, double a, double b) {
  const double gr = 0.6180339887498949;
  double c1 = b - gr * (b - a), c2 = a + gr * (b - a);
  double f1 = f(c1), f2 = f(c2);
  for (int it = 0; it < 200 && b - a > 1e-13; ++it) {
    if (f1 > f2) {
      b = c2, c2 = c1, f2 = f1;
      c1 = b - gr * (b - a), f1 = f(c1);
    } else {
      a = c1, c1 = c2, f1 = f2;
      c2 = a + gr * (b - a), f2 = f(c2);
    }
  }
  return 0.5 * (a + b);
}

// Profile likelihood over the location theta = xmin (1 - e^t), t < 0: a grid finds the interior
// maximum (refused if there is none), golden-section search refines it; mu and sigma are then
// the lognormal MLEs of x - theta.
Estimate mle_lognormal3(const Sample& s) {
  const double xmin = s.x.front();
  auto profile = [&](double t) {
    const double theta = xmin * (1.0 - std::exp(t));
    double m = 0.0, v = 0.0, sw = 0.0;
    for (double xi : s.x) m += std::log(xi - theta) / s.n;
    for (double xi : s.x) {
      const double w = std::log(xi - theta);
      v += (w - m) * (w - m) / s.n;
      sw += w;
    }
    return -sw - 0.5 * s.n * std::log(v);
  };
  const int grid = 400;
  const double t_lo = std::log(1e-10);
  std::vector<double> t(grid + 1), l(grid + 1);
  for (int i = 0; i <= grid; ++i) {
    t[i] = t_lo * (1.0 - static_cast<double>(i) / grid);
    l[i] = profile(t[i]);
  }
  int best = -1;
  for (int i = 1; i < grid; ++i)
    if (l[i] >= l[i - 1] && l[i] >= l[i + 1] && (best < 0 || l[i] > l[best])) best = i;
  if (best < 0 || l[best] <= l[grid] + 1e-9) {
    if (l[0] > l[grid])
      return refused(
          "no interior maximum: the likelihood grows without bound as the location runs into the "
          "smallest value " +
          fmt(xmin));
    return refused("location at its bound 0 (reduces to the 2-parameter lognormal)");
  }
  const double ts = golden_section_max(profile, t[best - 1], t[best + 1]);
  const double theta = xmin * (1.0 - std::exp(ts));
  if (xmin - theta < 1e-6 * xmin)
    return refused("location " + fmt(theta) + " runs into the smallest value " + fmt(xmin));
  double m = 0.0, v = 0.0;
  for (double xi : s.x) m += std::log(xi - theta) / s.n;
  for (double xi : s.x) v += (std::log(xi - theta) - m) * (std::log(xi - theta) - m) / s.n;
  return {{m, std::sqrt(v), theta}, {}};
}

Estimate estimate(Family f, const Sample& s) {
  switch (f) {
    case Family::kLognormal:
      return mle_lognormal(s);
    case Family::kGamma:
      return mle_gamma(s);
    case Family::kWeibull:
      return mle_weibull(s);
    case Family::kTruncatedNormal:
      return mle_truncated_normal(s);
    case Family::kLognormal3:
      return mle_lognormal3(s);
  }
  throw std::logic_error("fit_family: unknown family");
}

}  // namespace

FamilyFit fit_family(Family f, std::span<const double> positive) {
  FamilyFit r;
  r.family = f;
  for (double x : positive)
    if (!(std::isfinite(x) && x > 0.0))
      throw std::invalid_argument("fit_family: value " + fmt(x) + " violates finite and > 0");
  const std::size_t n = positive.size();
  const std::size_t k = n_params(f);
  if (n < k + 2)
    return refuse(r, std::to_string(n) + " positive values are too few for a " + std::to_string(k) +
                         "-parameter family (AICc needs n > k + 1)");
  const Sample s = describe_sample(positive);
  if (!(s.x.back() > s.x.front() * (1.0 + 1e-12)))
    return refuse(r, "all " + std::to_string(n) + " positive values are equal (" + fmt(s.x[0]) +
                         "): no spread to fit");
  Estimate e = estimate(f, s);
  if (e.params.empty()) return refuse(r, std::move(e.refusal));
  r.params = std::move(e.params);
  const Continuous c{f, r.params};
  try {
    validate(c);
  } catch (const std::invalid_argument& err) {
    return refuse(r, std::string("degenerate optimum: ") + err.what());
  }
  double ll = 0.0;
  for (double v : s.x) ll += c.log_pdf(v);
  if (!std::isfinite(ll)) return refuse(r, "log-likelihood is not finite at the optimum");
  const double dk = static_cast<double>(k);
  r.ok = true;
  r.log_likelihood = ll;
  r.aicc = 2.0 * dk - 2.0 * ll + 2.0 * dk * (dk + 1.0) / (s.n - dk - 1.0);
  r.bic = dk * std::log(s.n) - 2.0 * ll;
  r.ks = ks_statistic(s.x, c);
  r.ks_p = ks_p_value(r.ks, n);
  r.ad = anderson_darling_statistic(s.x, c);
  return r;
}

double Marginal::cdf(double x) const {
  if (x < 0.0) return 0.0;
  return p_zero + (1.0 - p_zero) * continuous.cdf(x);
}

double Marginal::quantile(double u) const {
  if (!(u > 0.0 && u < 1.0))
    throw std::invalid_argument(name + ": quantile probability " + fmt(u) + " violates 0 < u < 1");
  if (u <= p_zero) return 0.0;
  const double q = (u - p_zero) / (1.0 - p_zero);
  if (!(q > 0.0)) return 0.0;
  return continuous.quantile(std::min(q, 1.0 - 0x1p-53));
}

namespace {
void split_values(std::string_view name, std::span<const double> values, std::size_t& n_zero,
                  std::vector<double>& positive) {
  n_zero = 0;
  positive.clear();
  for (std::size_t i = 0; i < values.size(); ++i) {
    const double v = values[i];
    if (!std::isfinite(v) || v < 0.0)
      throw std::invalid_argument(std::string(name) + ": value " + fmt(v) + " (row " +
                                  std::to_string(i + 1) + ") violates finite and >= 0");
    if (v == 0.0)
      ++n_zero;
    else
      positive.push_back(v);
  }
}
}  // namespace

Marginal fit_marginal(std::string_view name, std::span<const double> values,
                      const MarginalOptions& options) {
  Marginal m;
  m.name = std::string(name);
  std::vector<double> positive;
  split_values(name, values, m.n_zero, positive);
  if (values.empty()) throw std::invalid_argument(m.name + ": no values to fit");
  m.n_positive = positive.size();
  m.p_zero = static_cast<double>(m.n_zero) / static_cast<double>(values.size());
  std::vector<Family> fams = options.candidates;
  if (options.force && std::find(fams.begin(), fams.end(), options.forced) == fams.end())
    fams.push_back(options.forced);
  if (fams.empty()) throw std::invalid_argument(m.name + ": no candidate families");
  int chosen = -1;
  for (Family f : fams) {
    m.candidates.push_back(fit_family(f, positive));
    const auto& c = m.candidates.back();
    const int idx = static_cast<int>(m.candidates.size()) - 1;
    if (!c.ok) continue;
    if (options.force) {
      if (f == options.forced) chosen = idx;
    } else if (chosen < 0 || c.aicc < m.candidates[chosen].aicc) {
      chosen = idx;
    }
  }
  if (chosen < 0) {
    std::string why = m.name + ": no candidate family fits the " + std::to_string(m.n_positive) +
                      " positive values:";
    for (const auto& c : m.candidates)
      if (!options.force || c.family == options.forced)
        why += " " + std::string(family_name(c.family)) + ": " + c.reason + ";";
    throw std::invalid_argument(why);
  }
  m.continuous = Continuous{m.candidates[chosen].family, m.candidates[chosen].params};
  return m;
}

RefitResult refit_marginal(const Marginal& like, std::span<const double> values) {
  RefitResult r;
  r.marginal.name = like.name;
  std::vector<double> positive;
  split_values(like.name, values, r.marginal.n_zero, positive);
  r.marginal.n_positive = positive.size();
  r.marginal.p_zero = static_cast<double>(r.marginal.n_zero) / static_cast<double>(values.size());
  FamilyFit f = fit_family(like.continuous.family, positive);
  if (!f.ok) {
    r.reason = like.name + ": " + std::string(family_name(f.family)) + ": " + f.reason;
    return r;
  }
  r.ok = true;
  r.marginal.continuous = Continuous{f.family, f.params};
  r.marginal.candidates.push_back(std::move(f));
  return r;
}

}  // namespace drivepop::population
