#include "drivepop/population/model_file.hpp"

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "drivepop/support/toml_reader.hpp"
#include "drivepop/support/toml_writer.hpp"

namespace drivepop::population {
namespace {

using support::toml_float;
using support::TomlReader;
using support::TomlTable;

std::vector<std::string> free_parameter_names() {
  return {kFreeParameters.begin(), kFreeParameters.end()};
}

std::size_t count(const TomlTable& t, std::string_view key) {
  return static_cast<std::size_t>(t.integer(key, 0));
}

// A 6 x 6 matrix: an array of 6 rows of 6 numbers.
Eigen::MatrixXd matrix(const TomlTable& t, std::string_view key) {
  const TomlReader& r = t.reader();
  const std::string full = t.key(key);
  const toml::array& a = r.array(t.node(key), full);
  const auto p = static_cast<Eigen::Index>(kNumFree);
  if (a.size() != kNumFree) t.fail(key, "must have 6 rows");
  Eigen::MatrixXd m(p, p);
  for (Eigen::Index i = 0; i < p; ++i) {
    const toml::node& row = a[static_cast<std::size_t>(i)];
    if (!row.is_array() || row.as_array()->size() != kNumFree)
      r.fail(row, full + ": row " + std::to_string(i + 1) + " must be an array of 6 numbers");
    for (Eigen::Index j = 0; j < p; ++j)
      m(i, j) = r.number((*row.as_array())[static_cast<std::size_t>(j)], full);
  }
  return m;
}

Interval interval(const TomlTable& t, std::string_view key) {
  const auto v = t.numbers(key, 2);
  return {v[0], v[1]};
}

void check_correlation(const TomlTable& t, std::string_view key, const Eigen::MatrixXd& c,
                       bool need_pd) {
  for (Eigen::Index i = 0; i < c.rows(); ++i)
    for (Eigen::Index j = 0; j < c.cols(); ++j) {
      const double v = c(i, j);
      if (i == j && v != 1.0) t.fail(key, "diagonal element " + toml_float(v) + " violates = 1");
      if (!(std::abs(v) <= 1.0) || c(j, i) != v)
        t.fail(key, "element (" + std::to_string(i + 1) + "," + std::to_string(j + 1) +
                        ") = " + toml_float(v) + " violates symmetric with |r| <= 1");
    }
  if (need_pd) {
    Eigen::LLT<Eigen::MatrixXd> llt(c);
    if (llt.info() != Eigen::Success) t.fail(key, "is not positive definite");
  }
}

// Runs fn; an std::invalid_argument it throws (a bad family name, a failed validation) becomes a
// refusal naming the file, line and key `key` of table t.
template <class Fn>
auto guarded(const TomlTable& t, std::string_view key, Fn fn) -> decltype(fn()) {
  try {
    return fn();
  } catch (const std::invalid_argument& e) {
    t.fail(key, e.what());
  }
}

Family family(const TomlTable& t, std::string_view key) {
  const std::string name = t.string(key);
  return guarded(t, key, [&] { return family_from_name(name); });
}

void read_header(const TomlTable& root, PopulationModel& m) {
  root.only_keys({"format", "format_version", "software_version", "provenance", "fit", "subjects",
                  "parameters", "copula", "bootstrap"});
  const std::string format = root.string("format");
  if (format != kModelFormat)
    root.fail("format",
              "'" + format + "' is not a population model ('" + std::string(kModelFormat) + "')");
  const long long version = root.integer("format_version");
  if (version != kModelFormatVersion)
    root.fail("format_version", std::to_string(version) +
                                    " is not supported (this drivepop reads version " +
                                    std::to_string(kModelFormatVersion) + ")");
  m.software_version = root.string("software_version");
}

// [provenance]; returns n_subjects.
std::size_t read_provenance(const TomlTable& root, PopulationModel& m) {
  const TomlTable prov = root.table("provenance");
  prov.only_keys({"source", "n_subjects", "tau_s"});
  m.subjects.source = prov.string("source");
  const std::size_t n = count(prov, "n_subjects");
  m.subjects.tau = prov.number("tau_s");
  if (!(m.subjects.tau > 0.0))
    prov.fail("tau_s", toml_float(m.subjects.tau) + " violates tau_s > 0");
  if (n < kMinSubjects)
    prov.fail("n_subjects",
              std::to_string(n) + " violates n_subjects >= " + std::to_string(kMinSubjects));
  return n;
}

void read_fit_options(const TomlTable& root, FitOptions& f) {
  const TomlTable fit = root.table("fit");
  fit.only_keys({"seed", "bootstrap_resamples", "ci_level", "candidates", "forced", "copula",
                 "shrinkage_method", "shrinkage_fixed_intensity", "min_eigenvalue"});
  f.seed = static_cast<std::uint64_t>(count(fit, "seed"));
  f.bootstrap_resamples = count(fit, "bootstrap_resamples");
  f.ci_level = fit.number("ci_level");
  f.marginal.candidates.clear();
  for (const auto& s : fit.strings("candidates"))
    f.marginal.candidates.push_back(
        guarded(fit, "candidates", [&] { return family_from_name(s); }));
  const auto forced = fit.strings("forced");
  if (forced.size() != kNumFree) fit.fail("forced", "must have 6 elements");
  for (std::size_t j = 0; j < kNumFree; ++j) {
    f.force[j] = !forced[j].empty();
    if (f.force[j])
      f.forced[j] = guarded(fit, "forced", [&] { return family_from_name(forced[j]); });
  }
  const std::string copula = fit.string("copula");
  f.copula.kind = guarded(fit, "copula", [&] { return copula_kind_from_name(copula); });
  const std::string shrinkage = fit.string("shrinkage_method");
  f.copula.shrinkage =
      guarded(fit, "shrinkage_method", [&] { return shrinkage_method_from_name(shrinkage); });
  f.copula.fixed_intensity = fit.number("shrinkage_fixed_intensity");
  f.copula.min_eigenvalue = fit.number("min_eigenvalue");
  guarded(fit, "ci_level", [&] {
    validate(f);
    return 0;
  });
}

void read_subjects(const TomlTable& root, std::size_t n, PopulationModel& m) {
  const TomlTable subj = root.table("subjects");
  std::vector<std::string> allowed = free_parameter_names();
  allowed.insert(allowed.begin(), "id");
  subj.only_keys(allowed);
  m.subjects.ids = subj.strings("id");
  if (m.subjects.ids.size() != n)
    subj.fail("id", "has " + std::to_string(m.subjects.ids.size()) +
                        " elements, provenance.n_subjects = " + std::to_string(n));
  m.subjects.values.resize(static_cast<Eigen::Index>(n), kNumFree);
  for (std::size_t j = 0; j < kNumFree; ++j) {
    const std::string key(kFreeParameters[j]);
    const auto v = subj.numbers(key, n);
    for (std::size_t i = 0; i < n; ++i) {
      if (!(std::isfinite(v[i]) && v[i] >= 0.0))
        subj.fail(key,
                  "element " + std::to_string(i + 1) + " = " + toml_float(v[i]) + " violates >= 0");
      m.subjects.values(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = v[i];
    }
  }
}

// [bootstrap]'s scalars (its correlation intervals come after the copula); returns the table.
TomlTable read_bootstrap_header(const TomlTable& root, Bootstrap& b) {
  TomlTable bs = root.table("bootstrap");
  bs.only_keys(
      {"resamples", "failed", "level", "first_failure", "correlation_lower", "correlation_upper"});
  b.resamples = count(bs, "resamples");
  b.failed = count(bs, "failed");
  b.level = bs.number("level");
  b.first_failure = bs.string("first_failure");
  return bs;
}

// One [[parameters.<name>.candidates]] table: a family that failed (with its reason) or its fit.
FamilyFit read_candidate(const TomlTable& ct) {
  FamilyFit c;
  c.family = family(ct, "family");
  c.ok = ct.boolean("ok");
  if (!c.ok) {
    ct.only_keys({"family", "ok", "reason"});
    c.reason = ct.string("reason");
    return c;
  }
  ct.only_keys({"family", "ok", "params", "log_likelihood", "aicc", "bic", "ks", "ks_p", "ad"});
  c.params = ct.numbers("params", family_parameter_names(c.family).size());
  c.log_likelihood = ct.number("log_likelihood");
  c.aicc = ct.number("aicc");
  c.bic = ct.number("bic");
  c.ks = ct.number("ks");
  c.ks_p = ct.number("ks_p");
  c.ad = ct.number("ad");
  return c;
}

// The keys [parameters.<name>] may hold for family `fam`.
std::vector<std::string> marginal_keys(Family fam, bool has_ci) {
  std::vector<std::string> allowed = {"units",  "family",     "p_zero",
                                      "n_zero", "n_positive", "candidates"};
  for (auto q : family_parameter_names(fam)) {
    allowed.push_back(std::string(q));
    if (has_ci) allowed.push_back("ci_" + std::string(q));
  }
  if (has_ci) allowed.push_back("ci_p_zero");
  return allowed;
}

// [parameters.<name>] for free parameter j: family and its parameters, the hurdle at zero,
// bootstrap intervals when the model has them, the candidate fits.
void read_marginal(const TomlTable& params, std::size_t j, PopulationModel& m) {
  const bool has_ci = m.bootstrap.resamples > 0;
  const std::string name(kFreeParameters[j]);
  const TomlTable t = params.table(name);
  Marginal& mg = m.marginals[j];
  mg.name = name;
  const Family fam = family(t, "family");
  const auto names = family_parameter_names(fam);
  const std::vector<std::string> keys = marginal_keys(fam, has_ci);
  std::string why = "unknown key for family " + std::string(family_name(fam)) + " (allowed here: ";
  for (std::size_t i = 0; i < keys.size(); ++i) why += (i ? ", " : "") + keys[i];
  t.only_keys(keys, why + ")");
  const std::string units = t.string("units");
  const std::string_view want = engine::kDriverUnits[kFreeDriverColumn[j]];
  if (units != want)
    t.fail("units", "'" + units + "' violates units = '" + std::string(want) + "'");
  mg.continuous.family = fam;
  for (auto q : names) mg.continuous.params.push_back(t.number(q));
  guarded(t, "family", [&] {
    validate(mg.continuous);
    return 0;
  });
  mg.p_zero = t.number("p_zero");
  if (!(mg.p_zero >= 0.0 && mg.p_zero < 1.0))
    t.fail("p_zero", toml_float(mg.p_zero) + " violates 0 <= p_zero < 1");
  mg.n_zero = count(t, "n_zero");
  mg.n_positive = count(t, "n_positive");
  if (has_ci) {
    for (auto q : names) m.bootstrap.params[j].push_back(interval(t, "ci_" + std::string(q)));
    m.bootstrap.p_zero[j] = interval(t, "ci_p_zero");
  }
  if (const toml::node* cn = t.find("candidates")) {
    if (!cn->is_array_of_tables())
      t.fail("candidates", "must be an array of tables ([[" + t.path() + ".candidates]])");
    for (const auto& e : *cn->as_array())
      mg.candidates.push_back(
          read_candidate(TomlTable(t.reader(), *e.as_table(), t.key("candidates"))));
  }
}

void read_copula(const TomlTable& root, CopulaFit& c) {
  const TomlTable cop = root.table("copula");
  cop.only_keys({"kind", "order", "shrinkage_method", "shrinkage_intensity",
                 "intensity_schafer_strimmer", "intensity_loo_cv", "raised_for_definiteness",
                 "min_eigenvalue", "correlation", "sample_normal_score_correlation",
                 "sample_spearman", "fitted_spearman"});
  const std::string kind = cop.string("kind");
  c.kind = guarded(cop, "kind", [&] { return copula_kind_from_name(kind); });
  if (cop.strings("order") != free_parameter_names())
    cop.fail("order", "must be [\"k_y\", \"k_psi\", \"y0\", \"psi0\", \"ms_delta_h\", \"ms_y_m\"]");
  const std::string method = cop.string("shrinkage_method");
  c.method = guarded(cop, "shrinkage_method", [&] { return shrinkage_method_from_name(method); });
  c.intensity = cop.number("shrinkage_intensity");
  if (!(c.intensity >= 0.0 && c.intensity <= 1.0))
    cop.fail("shrinkage_intensity", toml_float(c.intensity) + " violates 0 <= intensity <= 1");
  c.intensity_schafer_strimmer = cop.number("intensity_schafer_strimmer");
  c.intensity_loo_cv = cop.number("intensity_loo_cv");
  c.raised_for_definiteness = cop.boolean("raised_for_definiteness");
  c.min_eigenvalue = cop.number("min_eigenvalue");
  c.correlation = matrix(cop, "correlation");
  check_correlation(cop, "correlation", c.correlation, true);
  if (c.kind == CopulaKind::kIndependence && !c.correlation.isIdentity(0.0))
    cop.fail("correlation", "must be the identity for the independence copula");
  c.sample_normal_score = matrix(cop, "sample_normal_score_correlation");
  c.sample_spearman = matrix(cop, "sample_spearman");
  check_correlation(cop, "sample_normal_score_correlation", c.sample_normal_score, false);
  check_correlation(cop, "sample_spearman", c.sample_spearman, false);
  matrix(cop, "fitted_spearman");  // derived, informational
}

void read_bootstrap_correlations(const TomlTable& bs, Bootstrap& b) {
  if (b.resamples > 0) {
    b.correlation_lower = matrix(bs, "correlation_lower");
    b.correlation_upper = matrix(bs, "correlation_upper");
  } else if (bs.find("correlation_lower") || bs.find("correlation_upper")) {
    bs.fail_table("correlation intervals given with resamples = 0");
  }
}

}  // namespace

namespace {

using support::TomlWriter;

std::vector<std::vector<double>> rows_of(const Eigen::MatrixXd& a) {
  std::vector<std::vector<double>> rows(static_cast<std::size_t>(a.rows()));
  for (Eigen::Index i = 0; i < a.rows(); ++i)
    for (Eigen::Index j = 0; j < a.cols(); ++j)
      rows[static_cast<std::size_t>(i)].push_back(a(i, j));
  return rows;
}

void write_fit(TomlWriter& w, const FitOptions& f) {
  if (f.seed > static_cast<std::uint64_t>(std::numeric_limits<long long>::max()))
    throw std::invalid_argument("model file: fit seed " + std::to_string(f.seed) +
                                " violates seed < 2^63 (TOML integers are 64-bit signed)");
  std::vector<std::string> candidates, forced;
  for (Family x : f.marginal.candidates) candidates.emplace_back(family_name(x));
  for (std::size_t j = 0; j < kNumFree; ++j)
    forced.push_back(f.force[j] ? std::string(family_name(f.forced[j])) : std::string());
  w.table("fit")
      .integer("seed", f.seed)
      .integer("bootstrap_resamples", f.bootstrap_resamples)
      .number("ci_level", f.ci_level)
      .strings("candidates", candidates)
      .strings("forced", forced, "per parameter; \"\" = chosen by AICc")
      .string("copula", copula_kind_name(f.copula.kind))
      .string("shrinkage_method", shrinkage_method_name(f.copula.shrinkage))
      .number("shrinkage_fixed_intensity", f.copula.fixed_intensity)
      .number("min_eigenvalue", f.copula.min_eigenvalue);
}

void write_subjects(TomlWriter& w, const PopulationModel& m) {
  w.table("subjects", "the data the model was fitted to (for parameter-uncertainty sampling)");
  w.strings("id", m.subjects.ids);
  for (std::size_t j = 0; j < kNumFree; ++j) {
    std::vector<double> col;
    for (Eigen::Index i = 0; i < m.subjects.values.rows(); ++i)
      col.push_back(m.subjects.values(i, static_cast<Eigen::Index>(j)));
    w.numbers(kFreeParameters[j], col);
  }
}

void write_candidate(TomlWriter& w, const std::string& p, const FamilyFit& c) {
  w.array_table(p + ".candidates").string("family", family_name(c.family)).boolean("ok", c.ok);
  if (!c.ok) {
    w.string("reason", c.reason);
    return;
  }
  w.numbers("params", c.params)
      .number("log_likelihood", c.log_likelihood)
      .number("aicc", c.aicc)
      .number("bic", c.bic)
      .number("ks", c.ks)
      .number("ks_p", c.ks_p)
      .number("ad", c.ad);
}

// [parameters.<name>] of free parameter j, its intervals and candidate fits.
void write_marginal(TomlWriter& w, const PopulationModel& m, std::size_t j) {
  const Marginal& mg = m.marginals[j];
  const std::string p = "parameters." + std::string(kFreeParameters[j]);
  w.table(p)
      .string("units", engine::kDriverUnits[kFreeDriverColumn[j]])
      .string("family", family_name(mg.continuous.family));
  const auto names = family_parameter_names(mg.continuous.family);
  for (std::size_t q = 0; q < names.size(); ++q) w.number(names[q], mg.continuous.params[q]);
  w.number("p_zero", mg.p_zero).integer("n_zero", mg.n_zero).integer("n_positive", mg.n_positive);
  if (m.bootstrap.resamples > 0) {
    for (std::size_t q = 0; q < names.size(); ++q)
      w.numbers("ci_" + std::string(names[q]),
                {m.bootstrap.params[j][q].lower, m.bootstrap.params[j][q].upper});
    w.numbers("ci_p_zero", {m.bootstrap.p_zero[j].lower, m.bootstrap.p_zero[j].upper});
  }
  for (const FamilyFit& c : mg.candidates) write_candidate(w, p, c);
}

void write_copula(TomlWriter& w, const CopulaFit& c) {
  w.table("copula")
      .string("kind", copula_kind_name(c.kind))
      .strings("order", free_parameter_names())
      .string("shrinkage_method", shrinkage_method_name(c.method))
      .number("shrinkage_intensity", c.intensity)
      .number("intensity_schafer_strimmer", c.intensity_schafer_strimmer)
      .number("intensity_loo_cv", c.intensity_loo_cv)
      .boolean("raised_for_definiteness", c.raised_for_definiteness)
      .number("min_eigenvalue", c.min_eigenvalue)
      .rows("correlation", rows_of(c.correlation))
      .rows("sample_normal_score_correlation", rows_of(c.sample_normal_score))
      .rows("sample_spearman", rows_of(c.sample_spearman))
      .rows("fitted_spearman", rows_of(spearman_of_gaussian(c.correlation)));
}

void write_bootstrap(TomlWriter& w, const Bootstrap& b) {
  w.table("bootstrap", "percentile intervals; families fixed at the full-sample choice")
      .integer("resamples", b.resamples)
      .integer("failed", b.failed)
      .number("level", b.level)
      .string("first_failure", b.first_failure);
  if (b.resamples > 0)
    w.rows("correlation_lower", rows_of(b.correlation_lower))
        .rows("correlation_upper", rows_of(b.correlation_upper));
}

}  // namespace

std::string model_to_toml(const PopulationModel& m) {
  TomlWriter w;
  w.comment(
      "drivepop population model (docs/population.md lists every key).\n"
      "Units: k_y deg/ft, k_psi deg/deg, y0 ft, psi0 deg, ms_delta_h deg^2, ms_y_m ft^2, tau s.\n"
      "Each parameter: P(X = 0) = p_zero, X | X > 0 from `family`; a Gaussian copula joins\n"
      "them. Numbers are written in their shortest exact form: the file reads back bit for bit.");
  w.string("format", kModelFormat)
      .integer("format_version", kModelFormatVersion)
      .string("software_version", m.software_version);
  w.table("provenance")
      .string("source", m.subjects.source)
      .integer("n_subjects", m.subjects.values.rows())
      .number("tau_s", m.subjects.tau);
  write_fit(w, m.options);
  write_subjects(w, m);
  for (std::size_t j = 0; j < kNumFree; ++j) write_marginal(w, m, j);
  write_copula(w, m.copula);
  write_bootstrap(w, m.bootstrap);
  return w.text();
}

void write_model_file(const std::string& path, const PopulationModel& m) {
  const std::string text = model_to_toml(m);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error(path + ": cannot open file for writing");
  out << text;
  if (!out) throw std::runtime_error(path + ": write failed");
}

PopulationModel parse_model_toml(std::string_view text, std::string_view source) {
  const TomlReader r(source);
  const toml::table doc = support::parse_toml(text, source);
  const TomlTable root(r, doc, "");
  PopulationModel m;
  read_header(root, m);
  const std::size_t n = read_provenance(root, m);
  read_fit_options(root, m.options);
  read_subjects(root, n, m);
  const TomlTable params = root.table("parameters");
  params.only_keys(free_parameter_names());
  const TomlTable bs = read_bootstrap_header(root, m.bootstrap);
  for (std::size_t j = 0; j < kNumFree; ++j) read_marginal(params, j, m);
  read_copula(root, m.copula);
  read_bootstrap_correlations(bs, m.bootstrap);
  return m;
}

PopulationModel read_model_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument(path + ": cannot open model file for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_model_toml(ss.str(), path);
}

}  // namespace drivepop::population
