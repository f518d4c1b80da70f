#include "drivepop/population/model.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "drivepop/engine/parallel.hpp"
#include "drivepop/engine/rng.hpp"
#include "drivepop/support/format.hpp"
#include "drivepop/support/percentile.hpp"

namespace drivepop::population {
namespace {

using support::shortest;  // as written in the model file

[[noreturn]] void bad_option(const std::string& name, const std::string& value,
                             const std::string& rule) {
  throw std::invalid_argument("Invalid fit option: " + name + " = " + value + " violates " + rule);
}

Interval interval(std::vector<double> v, double level) {
  if (v.empty()) return {std::nan(""), std::nan("")};
  const double a = 0.5 * (1.0 - level);
  std::sort(v.begin(), v.end());
  return {support::percentile_sorted(v, a), support::percentile_sorted(v, 1.0 - a)};
}

}  // namespace

Subjects subjects_from_table(const Table& t) {
  const std::array<std::string_view, 3> id_names = {"model", "subject", "id"};
  std::array<std::size_t, kNumFree> idx{};
  for (std::size_t j = 0; j < kNumFree; ++j) idx[j] = t.column(kFreeParameters[j]);
  long id_col = -1, tau_col = -1;
  for (std::size_t c = 0; c < t.columns.size(); ++c) {
    const std::string& name = t.columns[c];
    for (std::size_t d = 0; d < c; ++d)
      if (t.columns[d] == name)
        throw std::invalid_argument(t.source + ": column '" + name + "' appears twice");
    bool known =
        std::find(kFreeParameters.begin(), kFreeParameters.end(), name) != kFreeParameters.end();
    if (std::find(id_names.begin(), id_names.end(), name) != id_names.end()) {
      if (id_col >= 0)
        throw std::invalid_argument(t.source + ": more than one id column ('" +
                                    t.columns[static_cast<std::size_t>(id_col)] + "', '" + name +
                                    "')");
      id_col = static_cast<long>(c);
      known = true;
    }
    if (name == "tau") {
      tau_col = static_cast<long>(c);
      known = true;
    }
    if (!known)
      throw std::invalid_argument(t.source + ": unknown column '" + name +
                                  "' (a subject file has k_y,k_psi,y0,psi0,ms_delta_h,ms_y_m, "
                                  "optionally one of model|subject|id, and tau)");
  }
  Subjects s;
  s.source = t.source;
  s.values.resize(static_cast<Eigen::Index>(t.rows.size()), kNumFree);
  auto where = [&](std::size_t r) {
    return t.source + ":" + std::to_string(r < t.lines.size() ? t.lines[r] : r + 1) + ": ";
  };
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    for (std::size_t j = 0; j < kNumFree; ++j) {
      const double v = t.rows[r][idx[j]];
      if (!(std::isfinite(v) && v >= 0.0))
        throw std::invalid_argument(where(r) + "column '" + std::string(kFreeParameters[j]) +
                                    "' value " + shortest(v) + " violates " +
                                    std::string(kFreeParameters[j]) + " >= 0");
      s.values(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(j)) = v;
    }
    if (tau_col >= 0) {
      const double tau = t.rows[r][static_cast<std::size_t>(tau_col)];
      if (!(tau > 0.0))
        throw std::invalid_argument(where(r) + "column 'tau' value " + shortest(tau) +
                                    " violates tau > 0");
      if (r == 0) s.tau = tau;
      if (tau != s.tau)
        throw std::invalid_argument(where(r) + "column 'tau' value " + shortest(tau) +
                                    " violates tau equal for every subject (first row: " +
                                    shortest(s.tau) + " s; the population model keeps tau fixed)");
    }
    if (id_col >= 0) {
      std::ostringstream os;
      os << t.rows[r][static_cast<std::size_t>(id_col)];
      s.ids.push_back(os.str());
    } else {
      s.ids.push_back(std::to_string(r + 1));
    }
  }
  if (t.rows.size() < kMinSubjects)
    throw std::invalid_argument(t.source + ": " + std::to_string(t.rows.size()) +
                                " subject rows violate n >= " + std::to_string(kMinSubjects));
  return s;
}

Subjects read_subjects_csv(const std::string& path) {
  return subjects_from_table(read_csv_file(path));
}

Subjects carson1975_subjects() {
  return subjects_from_table(embedded_table(kCarsonTable4));
}

void validate(const FitOptions& o) {
  if (!(o.ci_level > 0.0 && o.ci_level < 1.0))
    bad_option("ci_level", shortest(o.ci_level), "0 < ci_level < 1");
  if (o.bootstrap_resamples > 10'000'000)
    bad_option("bootstrap_resamples", std::to_string(o.bootstrap_resamples),
               "bootstrap_resamples <= 10000000");
  if (o.marginal.candidates.empty()) bad_option("candidates", "[]", "at least one family");
  if (!(o.copula.min_eigenvalue > 0.0 && o.copula.min_eigenvalue < 1.0))
    bad_option("min_eigenvalue", shortest(o.copula.min_eigenvalue), "0 < min_eigenvalue < 1");
  if (o.copula.shrinkage == ShrinkageMethod::kFixed &&
      !(o.copula.fixed_intensity >= 0.0 && o.copula.fixed_intensity <= 1.0))
    bad_option("shrinkage_intensity", shortest(o.copula.fixed_intensity),
               "0 <= shrinkage_intensity <= 1");
}

std::vector<std::size_t> bootstrap_rows(std::size_t n, std::uint64_t seed, std::uint64_t variant,
                                        std::uint64_t index, std::uint64_t replicate) {
  auto eng = engine::make_engine(engine::RunKey{seed, variant, index, replicate},
                                 engine::Stream::kBootstrap);
  // Unbiased bounded integers by rejection (independent of any library's distribution code).
  const std::uint64_t un = n;
  const std::uint64_t limit = ~std::uint64_t{0} - (~std::uint64_t{0} % un);
  std::vector<std::size_t> rows(n);
  for (auto& r : rows) {
    std::uint64_t x;
    do x = eng();
    while (x >= limit);
    r = static_cast<std::size_t>(x % un);
  }
  return rows;
}

bool refit_population(const PopulationModel& like, const Eigen::MatrixXd& values,
                      PopulationModel& out, std::string& reason) {
  out.software_version = like.software_version;
  out.options = like.options;
  out.options.bootstrap_resamples = 0;
  out.subjects.source = like.subjects.source + " (resampled)";
  out.subjects.tau = like.subjects.tau;
  out.subjects.values = values;
  out.bootstrap = Bootstrap{};
  for (std::size_t j = 0; j < kNumFree; ++j) {
    const auto col = values.col(static_cast<Eigen::Index>(j));
    std::vector<double> v(col.data(), col.data() + col.size());
    RefitResult r = refit_marginal(like.marginals[j], v);
    if (!r.ok) {
      reason = r.reason;
      return false;
    }
    out.marginals[j] = std::move(r.marginal);
  }
  try {
    out.copula = fit_copula(values, like.options.copula);
  } catch (const std::invalid_argument& e) {
    reason = std::string("copula: ") + e.what();
    return false;
  }
  return true;
}

namespace {

// The point estimate: each marginal by AICc (or forced) and the shrunk copula.
PopulationModel fit_point(const Subjects& subjects, const FitOptions& options) {
  PopulationModel m;
  m.subjects = subjects;
  m.options = options;
  for (std::size_t j = 0; j < kNumFree; ++j) {
    const auto col = subjects.values.col(static_cast<Eigen::Index>(j));
    std::vector<double> v(col.data(), col.data() + col.size());
    MarginalOptions mo = options.marginal;
    mo.force = options.force[j];
    mo.forced = options.forced[j];
    try {
      m.marginals[j] = fit_marginal(kFreeParameters[j], v, mo);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(subjects.source + ": " + e.what());
    }
  }
  m.copula = fit_copula(subjects.values, options.copula);
  return m;
}

// The model refitted to each of the bootstrap resamples of the subjects (in parallel; the
// resample's rows depend on the seed and its index only). ok[b] = 0 where the refit failed,
// counted in m.bootstrap with the first reason.
std::vector<PopulationModel> bootstrap_fits(PopulationModel& m, std::vector<char>& ok) {
  const std::size_t B = m.options.bootstrap_resamples;
  const Eigen::MatrixXd& values = m.subjects.values;
  const std::size_t n = static_cast<std::size_t>(values.rows());
  std::vector<PopulationModel> fits(B);
  std::vector<std::string> reasons(B);
  ok.assign(B, 0);
  engine::parallel_loop(std::size_t{0}, B, [&](std::size_t b) {
    const auto rows = bootstrap_rows(n, m.options.seed, 0, b, 0);
    Eigen::MatrixXd v(static_cast<Eigen::Index>(n), kNumFree);
    for (std::size_t i = 0; i < n; ++i)
      v.row(static_cast<Eigen::Index>(i)) = values.row(static_cast<Eigen::Index>(rows[i]));
    ok[b] = refit_population(m, v, fits[b], reasons[b]) ? 1 : 0;
  });
  Bootstrap& bs = m.bootstrap;
  for (std::size_t b = 0; b < B; ++b)
    if (!ok[b]) {
      if (bs.failed == 0) bs.first_failure = "resample " + std::to_string(b) + ": " + reasons[b];
      ++bs.failed;
    }
  return fits;
}

// Percentile intervals of every marginal parameter, p_zero and correlation over the refits.
void bootstrap_intervals(const std::vector<PopulationModel>& fits, const std::vector<char>& ok,
                         PopulationModel& m) {
  Bootstrap& bs = m.bootstrap;
  const std::size_t B = fits.size();
  for (std::size_t j = 0; j < kNumFree; ++j) {
    const std::size_t k = m.marginals[j].continuous.params.size();
    bs.params[j].clear();
    for (std::size_t q = 0; q < k; ++q) {
      std::vector<double> v;
      for (std::size_t b = 0; b < B; ++b)
        if (ok[b]) v.push_back(fits[b].marginals[j].continuous.params[q]);
      bs.params[j].push_back(interval(std::move(v), bs.level));
    }
    std::vector<double> pz;
    for (std::size_t b = 0; b < B; ++b)
      if (ok[b]) pz.push_back(fits[b].marginals[j].p_zero);
    bs.p_zero[j] = interval(std::move(pz), bs.level);
  }
  const Eigen::Index p = kNumFree;
  bs.correlation_lower = Eigen::MatrixXd::Identity(p, p);
  bs.correlation_upper = Eigen::MatrixXd::Identity(p, p);
  for (Eigen::Index i = 0; i < p; ++i)
    for (Eigen::Index j = 0; j < p; ++j) {
      if (i == j) continue;
      std::vector<double> v;
      for (std::size_t b = 0; b < B; ++b)
        if (ok[b]) v.push_back(fits[b].copula.correlation(i, j));
      const Interval iv = interval(std::move(v), bs.level);
      bs.correlation_lower(i, j) = iv.lower;
      bs.correlation_upper(i, j) = iv.upper;
    }
}

}  // namespace

PopulationModel fit_population(const Subjects& subjects, const FitOptions& options) {
  validate(options);
  if (subjects.values.cols() != static_cast<Eigen::Index>(kNumFree) ||
      subjects.values.rows() < static_cast<Eigen::Index>(kMinSubjects))
    throw std::invalid_argument(subjects.source + ": need at least " +
                                std::to_string(kMinSubjects) + " subjects x 6 parameters");
  PopulationModel m = fit_point(subjects, options);
  m.bootstrap.resamples = options.bootstrap_resamples;
  m.bootstrap.level = options.ci_level;
  if (options.bootstrap_resamples == 0) return m;
  std::vector<char> ok;
  const std::vector<PopulationModel> fits = bootstrap_fits(m, ok);
  bootstrap_intervals(fits, ok, m);
  return m;
}

namespace {

using support::printf_string;

// One candidate family's row: its criteria and parameters, or why it was refused.
std::string candidate_row(const FamilyFit& c, bool chosen) {
  const std::string family(family_name(c.family));
  if (!c.ok)
    return printf_string("  %-17s %9s %9s %9s %7s %6s %7s  refused: %s\n", family.c_str(), "-", "-",
                         "-", "-", "-", "-", c.reason.c_str());
  std::string params;
  const auto names = family_parameter_names(c.family);
  for (std::size_t q = 0; q < c.params.size(); ++q)
    params +=
        printf_string("%s%s = %.4g", q ? ", " : "", std::string(names[q]).c_str(), c.params[q]);
  return printf_string("  %-17s %9.3f %9.3f %9.3f %7.4f %6.3f %7.4f  %s%s\n",
                       (family + (chosen ? " *" : "")).c_str(), c.log_likelihood, c.aicc, c.bic,
                       c.ks, c.ks_p, c.ad, params.c_str(), chosen ? "   <- chosen" : "");
}

void report_marginal(std::ostream& os, const PopulationModel& m, std::size_t j) {
  const Marginal& mg = m.marginals[j];
  os << printf_string("\n%s [%s]: %zu zeros (p_zero = %.3f), %zu positive values\n",
                      mg.name.c_str(),
                      std::string(engine::kDriverUnits[kFreeDriverColumn[j]]).c_str(), mg.n_zero,
                      mg.p_zero, mg.n_positive);
  os << printf_string("  %-17s %9s %9s %9s %7s %6s %7s  %s\n", "family", "logL", "AICc", "BIC",
                      "KS D", "KS p", "AD A2", "parameters / reason");
  for (const FamilyFit& c : mg.candidates)
    os << candidate_row(c, c.ok && c.family == mg.continuous.family);
  if (m.bootstrap.resamples == 0 || m.bootstrap.params[j].empty()) return;
  const auto names = family_parameter_names(mg.continuous.family);
  os << "  bootstrap " << 100.0 * m.bootstrap.level << "% CI:";
  for (std::size_t q = 0; q < m.bootstrap.params[j].size(); ++q)
    os << printf_string(" %s [%.4g, %.4g]", std::string(names[q]).c_str(),
                        m.bootstrap.params[j][q].lower, m.bootstrap.params[j][q].upper);
  os << printf_string("; p_zero [%.3f, %.3f]\n", m.bootstrap.p_zero[j].lower,
                      m.bootstrap.p_zero[j].upper);
}

void report_matrix(std::ostream& os, const char* title, const Eigen::MatrixXd& a) {
  os << "\n" << title << "\n" << printf_string("  %-11s", "");
  for (auto name : kFreeParameters) os << printf_string(" %10s", std::string(name).c_str());
  os << "\n";
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    os << printf_string("  %-11s", std::string(kFreeParameters[i]).c_str());
    for (Eigen::Index k = 0; k < a.cols(); ++k) os << printf_string(" %10.3f", a(i, k));
    os << "\n";
  }
}

// Each pair's sample and fitted Spearman and copula correlation with its bootstrap interval.
void report_pairs(std::ostream& os, const PopulationModel& m, const Eigen::MatrixXd& fitted) {
  const CopulaFit& c = m.copula;
  os << "\nPairs, sample vs fitted Spearman, copula r with its bootstrap "
     << 100.0 * m.bootstrap.level << "% CI:\n";
  for (Eigen::Index i = 0; i < c.correlation.rows(); ++i)
    for (Eigen::Index k = i + 1; k < c.correlation.cols(); ++k)
      os << printf_string("  %-10s %-10s  rs %6.3f  fitted %6.3f  r %6.3f [%6.3f, %6.3f]\n",
                          std::string(kFreeParameters[i]).c_str(),
                          std::string(kFreeParameters[k]).c_str(), c.sample_spearman(i, k),
                          fitted(i, k), c.correlation(i, k), m.bootstrap.correlation_lower(i, k),
                          m.bootstrap.correlation_upper(i, k));
  os << printf_string("\nBootstrap: %zu resamples (seed %llu), %zu failed%s%s\n",
                      m.bootstrap.resamples, static_cast<unsigned long long>(m.options.seed),
                      m.bootstrap.failed, m.bootstrap.failed ? "; first: " : "",
                      m.bootstrap.first_failure.c_str());
}

void report_copula(std::ostream& os, const PopulationModel& m) {
  const CopulaFit& c = m.copula;
  os << "\nCopula: " << copula_kind_name(c.kind) << " on normal scores (mid-ranks for ties).\n";
  os << printf_string(
      "Shrinkage towards independence: method %s, intensity %.4f%s "
      "(Schafer-Strimmer %.4f, leave-one-out CV %.4f); smallest eigenvalue %.4f\n",
      std::string(shrinkage_method_name(c.method)).c_str(), c.intensity,
      c.raised_for_definiteness ? " (raised for positive definiteness)" : "",
      c.intensity_schafer_strimmer, c.intensity_loo_cv, c.min_eigenvalue);
  const Eigen::MatrixXd fitted = spearman_of_gaussian(c.correlation);
  report_matrix(os, "Sample Spearman rank correlation (mid-ranks):", c.sample_spearman);
  report_matrix(os, "Fitted Spearman rank correlation of the copula, (6/pi) asin(r/2):", fitted);
  report_matrix(os, "Copula correlation (shrunk normal-score correlation):", c.correlation);
  if (m.bootstrap.resamples > 0) report_pairs(os, m, fitted);
}

}  // namespace

std::string format_fit_report(const PopulationModel& m) {
  std::ostringstream os;
  os << "Population model fitted to " << m.subjects.values.rows() << " subjects from "
     << m.subjects.source << " (tau = " << m.subjects.tau << " s fixed)\n\n";
  os << "Marginals: hurdle P(X = 0) plus a continuous family on the positive values, chosen by "
        "AICc.\n";
  os << "KS p is the asymptotic Kolmogorov value (conservative with estimated parameters).\n";
  for (std::size_t j = 0; j < kNumFree; ++j) report_marginal(os, m, j);
  report_copula(os, m);
  return os.str();
}

}  // namespace drivepop::population
