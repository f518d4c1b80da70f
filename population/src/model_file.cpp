#include "drivepop/population/model_file.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <toml++/toml.h>

#include "drivepop/support/format.hpp"

namespace drivepop::population {
namespace {

// ---------- writing ----------

std::string fnum(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  std::string s = support::shortest(v);
  if (s.find_first_of(".en") == std::string::npos) s += ".0";
  return s;
}

std::string fstr(std::string_view s) {
  std::string o = "\"";
  for (char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      o += '\\';
      o += ch;
    } else if (c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      o += buf;
    } else {
      o += ch;
    }
  }
  return o + "\"";
}

template <class V, class F>
std::string farray(const V& v, F f) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + f(v[i]);
  return s + "]";
}

std::string fmatrix(const Eigen::MatrixXd& a) {
  std::string s = "[\n";
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    s += "  [";
    for (Eigen::Index j = 0; j < a.cols(); ++j) s += (j ? ", " : "") + fnum(a(i, j));
    s += "],\n";
  }
  return s + "]";
}

std::string fbool(bool b) {
  return b ? "true" : "false";
}

// ---------- reading ----------

// "a.b" for key b in table a; "b" at the top level.
std::string join(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

struct Reader {
  std::string source;

  [[noreturn]] void fail(const toml::node* n, const std::string& key,
                         const std::string& why) const {
    std::ostringstream os;
    os << source;
    if (n && n->source().begin.line > 0) os << ":" << n->source().begin.line;
    os << ": " << key << ": " << why;
    throw std::invalid_argument(os.str());
  }

  void check_keys(const toml::table& t, const std::string& path,
                  std::initializer_list<std::string_view> allowed) const {
    for (auto&& [k, v] : t) {
      bool ok = false;
      for (auto a : allowed) ok = ok || (k.str() == a);
      if (!ok) {
        std::string list;
        for (auto a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
        fail(&v, (path.empty() ? "" : path + ".") + std::string(k.str()),
             "unknown key (allowed here: " + list + ")");
      }
    }
  }

  const toml::node& node(const toml::table& t, const std::string& path,
                         std::string_view key) const {
    const toml::node* n = t.get(key);
    if (!n) fail(&t, join(path, key), "missing key");
    return *n;
  }
  const toml::table& table(const toml::table& t, const std::string& path,
                           std::string_view key) const {
    const toml::node& n = node(t, path, key);
    if (!n.is_table()) fail(&n, join(path, key), "must be a table");
    return *n.as_table();
  }
  double number(const toml::node& n, const std::string& key) const {
    if (n.is_floating_point()) return n.as_floating_point()->get();
    if (n.is_integer()) return static_cast<double>(n.as_integer()->get());
    fail(&n, key, "must be a number");
  }
  double num(const toml::table& t, const std::string& path, std::string_view key) const {
    return number(node(t, path, key), join(path, key));
  }
  long long integer(const toml::table& t, const std::string& path, std::string_view key) const {
    const toml::node& n = node(t, path, key);
    if (!n.is_integer()) fail(&n, join(path, key), "must be an integer");
    return n.as_integer()->get();
  }
  std::size_t count(const toml::table& t, const std::string& path, std::string_view key) const {
    const long long v = integer(t, path, key);
    if (v < 0) fail(t.get(key), join(path, key), "value " + std::to_string(v) + " violates >= 0");
    return static_cast<std::size_t>(v);
  }
  std::string str(const toml::table& t, const std::string& path, std::string_view key) const {
    const toml::node& n = node(t, path, key);
    if (!n.is_string()) fail(&n, join(path, key), "must be a string");
    return n.as_string()->get();
  }
  bool boolean(const toml::table& t, const std::string& path, std::string_view key) const {
    const toml::node& n = node(t, path, key);
    if (!n.is_boolean()) fail(&n, join(path, key), "must be true or false");
    return n.as_boolean()->get();
  }
  const toml::array& array(const toml::table& t, const std::string& path,
                           std::string_view key) const {
    const toml::node& n = node(t, path, key);
    if (!n.is_array()) fail(&n, join(path, key), "must be an array");
    return *n.as_array();
  }
  std::vector<double> numbers(const toml::table& t, const std::string& path, std::string_view key,
                              std::size_t expect) const {
    const toml::array& a = array(t, path, key);
    const std::string full = join(path, key);
    if (expect != 0 && a.size() != expect)
      fail(&a, full,
           "has " + std::to_string(a.size()) + " elements, expected " + std::to_string(expect));
    std::vector<double> v;
    for (const auto& e : a) v.push_back(number(e, full));
    return v;
  }
  std::vector<std::string> strings(const toml::table& t, const std::string& path,
                                   std::string_view key) const {
    const toml::array& a = array(t, path, key);
    std::vector<std::string> v;
    for (const auto& e : a) {
      if (!e.is_string()) fail(&e, join(path, key), "elements must be strings");
      v.push_back(e.as_string()->get());
    }
    return v;
  }
  Eigen::MatrixXd matrix(const toml::table& t, const std::string& path,
                         std::string_view key) const {
    const toml::array& a = array(t, path, key);
    const std::string full = join(path, key);
    const auto p = static_cast<Eigen::Index>(kNumFree);
    if (a.size() != kNumFree) fail(&a, full, "must have 6 rows");
    Eigen::MatrixXd m(p, p);
    for (Eigen::Index i = 0; i < p; ++i) {
      const toml::node& row = a[static_cast<std::size_t>(i)];
      if (!row.is_array() || row.as_array()->size() != kNumFree)
        fail(&row, full, "row " + std::to_string(i + 1) + " must be an array of 6 numbers");
      for (Eigen::Index j = 0; j < p; ++j)
        m(i, j) = number((*row.as_array())[static_cast<std::size_t>(j)], full);
    }
    return m;
  }
  Interval interval(const toml::table& t, const std::string& path, std::string_view key) const {
    const auto v = numbers(t, path, key, 2);
    return {v[0], v[1]};
  }
};

void check_correlation(const Reader& r, const toml::table& t, const std::string& path,
                       std::string_view key, const Eigen::MatrixXd& c, bool need_pd) {
  const std::string full = join(path, key);
  for (Eigen::Index i = 0; i < c.rows(); ++i)
    for (Eigen::Index j = 0; j < c.cols(); ++j) {
      const double v = c(i, j);
      if (i == j && v != 1.0)
        r.fail(t.get(key), full, "diagonal element " + fnum(v) + " violates = 1");
      if (!(std::abs(v) <= 1.0) || c(j, i) != v)
        r.fail(t.get(key), full,
               "element (" + std::to_string(i + 1) + "," + std::to_string(j + 1) +
                   ") = " + fnum(v) + " violates symmetric with |r| <= 1");
    }
  if (need_pd) {
    Eigen::LLT<Eigen::MatrixXd> llt(c);
    if (llt.info() != Eigen::Success) r.fail(t.get(key), full, "is not positive definite");
  }
}

// Runs fn; an std::invalid_argument it throws (a bad family name, a failed validation) becomes a
// refusal naming the file, line and key.
template <class Fn>
auto guarded(const Reader& r, const toml::table& t, const std::string& key, Fn fn)
    -> decltype(fn()) {
  try {
    return fn();
  } catch (const std::invalid_argument& e) {
    const auto dot = key.rfind('.');
    r.fail(t.get(key.substr(dot + 1)), key, e.what());
  }
}

toml::table parse_toml(std::string_view text, std::string_view source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << source << ":" << e.source().begin.line << ":" << e.source().begin.column
       << ": TOML syntax error: " << e.description();
    throw std::invalid_argument(os.str());
  }
}

void read_header(const Reader& r, const toml::table& root, PopulationModel& m) {
  r.check_keys(root, "",
               {"format", "format_version", "software_version", "provenance", "fit", "subjects",
                "parameters", "copula", "bootstrap"});
  const std::string format = r.str(root, "", "format");
  if (format != kModelFormat)
    r.fail(root.get("format"), "format",
           "'" + format + "' is not a population model ('" + std::string(kModelFormat) + "')");
  const long long version = r.integer(root, "", "format_version");
  if (version != kModelFormatVersion)
    r.fail(root.get("format_version"), "format_version",
           std::to_string(version) + " is not supported (this drivepop reads version " +
               std::to_string(kModelFormatVersion) + ")");
  m.software_version = r.str(root, "", "software_version");
}

// [provenance]; returns n_subjects.
std::size_t read_provenance(const Reader& r, const toml::table& root, PopulationModel& m) {
  const toml::table& prov = r.table(root, "", "provenance");
  r.check_keys(prov, "provenance", {"source", "n_subjects", "tau_s"});
  m.subjects.source = r.str(prov, "provenance", "source");
  const std::size_t n = r.count(prov, "provenance", "n_subjects");
  m.subjects.tau = r.num(prov, "provenance", "tau_s");
  if (!(m.subjects.tau > 0.0))
    r.fail(prov.get("tau_s"), "provenance.tau_s", fnum(m.subjects.tau) + " violates tau_s > 0");
  if (n < kMinSubjects)
    r.fail(prov.get("n_subjects"), "provenance.n_subjects",
           std::to_string(n) + " violates n_subjects >= " + std::to_string(kMinSubjects));
  return n;
}

void read_fit_options(const Reader& r, const toml::table& root, FitOptions& f) {
  const toml::table& fit = r.table(root, "", "fit");
  r.check_keys(fit, "fit",
               {"seed", "bootstrap_resamples", "ci_level", "candidates", "forced", "copula",
                "shrinkage_method", "shrinkage_fixed_intensity", "min_eigenvalue"});
  f.seed = static_cast<std::uint64_t>(r.count(fit, "fit", "seed"));
  f.bootstrap_resamples = r.count(fit, "fit", "bootstrap_resamples");
  f.ci_level = r.num(fit, "fit", "ci_level");
  f.marginal.candidates.clear();
  for (const auto& s : r.strings(fit, "fit", "candidates"))
    f.marginal.candidates.push_back(
        guarded(r, fit, "fit.candidates", [&] { return family_from_name(s); }));
  const auto forced = r.strings(fit, "fit", "forced");
  if (forced.size() != kNumFree) r.fail(fit.get("forced"), "fit.forced", "must have 6 elements");
  for (std::size_t j = 0; j < kNumFree; ++j) {
    f.force[j] = !forced[j].empty();
    if (f.force[j])
      f.forced[j] = guarded(r, fit, "fit.forced", [&] { return family_from_name(forced[j]); });
  }
  f.copula.kind = guarded(r, fit, "fit.copula",
                          [&] { return copula_kind_from_name(r.str(fit, "fit", "copula")); });
  f.copula.shrinkage = guarded(r, fit, "fit.shrinkage_method", [&] {
    return shrinkage_method_from_name(r.str(fit, "fit", "shrinkage_method"));
  });
  f.copula.fixed_intensity = r.num(fit, "fit", "shrinkage_fixed_intensity");
  f.copula.min_eigenvalue = r.num(fit, "fit", "min_eigenvalue");
  guarded(r, fit, "fit.ci_level", [&] {
    validate(f);
    return 0;
  });
}

// Refuses a key of `t` outside `allowed`, naming it and `what` is allowed.
void check_names(const Reader& r, const toml::table& t, const std::string& path,
                 const std::vector<std::string>& allowed, const std::string& why) {
  for (auto&& [k, v] : t)
    if (std::find(allowed.begin(), allowed.end(), std::string(k.str())) == allowed.end())
      r.fail(&v, path + "." + std::string(k.str()), why);
}

std::vector<std::string> free_parameter_names() {
  return {kFreeParameters.begin(), kFreeParameters.end()};
}

void read_subjects(const Reader& r, const toml::table& root, std::size_t n, PopulationModel& m) {
  const toml::table& subj = r.table(root, "", "subjects");
  std::vector<std::string> allowed = free_parameter_names();
  allowed.insert(allowed.begin(), "id");
  check_names(r, subj, "subjects", allowed,
              "unknown key (allowed: id, k_y, k_psi, y0, psi0, ms_delta_h, ms_y_m)");
  m.subjects.ids = r.strings(subj, "subjects", "id");
  if (m.subjects.ids.size() != n)
    r.fail(subj.get("id"), "subjects.id",
           "has " + std::to_string(m.subjects.ids.size()) +
               " elements, provenance.n_subjects = " + std::to_string(n));
  m.subjects.values.resize(static_cast<Eigen::Index>(n), kNumFree);
  for (std::size_t j = 0; j < kNumFree; ++j) {
    const std::string key(kFreeParameters[j]);
    const auto v = r.numbers(subj, "subjects", key, n);
    for (std::size_t i = 0; i < n; ++i) {
      if (!(std::isfinite(v[i]) && v[i] >= 0.0))
        r.fail(subj.get(key), "subjects." + key,
               "element " + std::to_string(i + 1) + " = " + fnum(v[i]) + " violates >= 0");
      m.subjects.values(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = v[i];
    }
  }
}

// [bootstrap]'s scalars (its correlation intervals come after the copula); returns the table.
const toml::table& read_bootstrap_header(const Reader& r, const toml::table& root, Bootstrap& b) {
  const toml::table& bs = r.table(root, "", "bootstrap");
  r.check_keys(
      bs, "bootstrap",
      {"resamples", "failed", "level", "first_failure", "correlation_lower", "correlation_upper"});
  b.resamples = r.count(bs, "bootstrap", "resamples");
  b.failed = r.count(bs, "bootstrap", "failed");
  b.level = r.num(bs, "bootstrap", "level");
  b.first_failure = r.str(bs, "bootstrap", "first_failure");
  return bs;
}

// One [[parameters.<name>.candidates]] table: a family that failed (with its reason) or its fit.
FamilyFit read_candidate(const Reader& r, const toml::table& ct, const std::string& cp) {
  FamilyFit c;
  c.family =
      guarded(r, ct, cp + ".family", [&] { return family_from_name(r.str(ct, cp, "family")); });
  c.ok = r.boolean(ct, cp, "ok");
  if (!c.ok) {
    r.check_keys(ct, cp, {"family", "ok", "reason"});
    c.reason = r.str(ct, cp, "reason");
    return c;
  }
  r.check_keys(ct, cp,
               {"family", "ok", "params", "log_likelihood", "aicc", "bic", "ks", "ks_p", "ad"});
  c.params = r.numbers(ct, cp, "params", family_parameter_names(c.family).size());
  c.log_likelihood = r.num(ct, cp, "log_likelihood");
  c.aicc = r.num(ct, cp, "aicc");
  c.bic = r.num(ct, cp, "bic");
  c.ks = r.num(ct, cp, "ks");
  c.ks_p = r.num(ct, cp, "ks_p");
  c.ad = r.num(ct, cp, "ad");
  return c;
}

// [parameters.<name>] for free parameter j: family and its parameters, the hurdle at zero,
// bootstrap intervals when the model has them, the candidate fits.
void read_marginal(const Reader& r, const toml::table& params, std::size_t j, PopulationModel& m) {
  const bool has_ci = m.bootstrap.resamples > 0;
  const std::string name(kFreeParameters[j]);
  const std::string p = "parameters." + name;
  const toml::table& t = r.table(params, "parameters", name);
  Marginal& mg = m.marginals[j];
  mg.name = name;
  const Family fam =
      guarded(r, t, p + ".family", [&] { return family_from_name(r.str(t, p, "family")); });
  const auto names = family_parameter_names(fam);
  std::vector<std::string> allowed = {"units",  "family",     "p_zero",
                                      "n_zero", "n_positive", "candidates"};
  for (auto q : names) {
    allowed.push_back(std::string(q));
    if (has_ci) allowed.push_back("ci_" + std::string(q));
  }
  if (has_ci) allowed.push_back("ci_p_zero");
  check_names(r, t, p, allowed, "unknown key for family " + std::string(family_name(fam)));
  const std::string units = r.str(t, p, "units");
  if (units != engine::kDriverUnits[kFreeDriverColumn[j]])
    r.fail(t.get("units"), p + ".units",
           "'" + units + "' violates units = '" +
               std::string(engine::kDriverUnits[kFreeDriverColumn[j]]) + "'");
  mg.continuous.family = fam;
  for (auto q : names) mg.continuous.params.push_back(r.num(t, p, q));
  guarded(r, t, p + ".family", [&] {
    validate(mg.continuous);
    return 0;
  });
  mg.p_zero = r.num(t, p, "p_zero");
  if (!(mg.p_zero >= 0.0 && mg.p_zero < 1.0))
    r.fail(t.get("p_zero"), p + ".p_zero", fnum(mg.p_zero) + " violates 0 <= p_zero < 1");
  mg.n_zero = r.count(t, p, "n_zero");
  mg.n_positive = r.count(t, p, "n_positive");
  if (has_ci) {
    for (auto q : names) m.bootstrap.params[j].push_back(r.interval(t, p, "ci_" + std::string(q)));
    m.bootstrap.p_zero[j] = r.interval(t, p, "ci_p_zero");
  }
  if (const toml::node* cn = t.get("candidates")) {
    if (!cn->is_array_of_tables())
      r.fail(cn, p + ".candidates", "must be an array of tables ([[" + p + ".candidates]])");
    for (const auto& e : *cn->as_array())
      mg.candidates.push_back(read_candidate(r, *e.as_table(), p + ".candidates"));
  }
}

void read_copula(const Reader& r, const toml::table& root, CopulaFit& c) {
  const toml::table& cop = r.table(root, "", "copula");
  r.check_keys(
      cop, "copula",
      {"kind", "order", "shrinkage_method", "shrinkage_intensity", "intensity_schafer_strimmer",
       "intensity_loo_cv", "raised_for_definiteness", "min_eigenvalue", "correlation",
       "sample_normal_score_correlation", "sample_spearman", "fitted_spearman"});
  c.kind = guarded(r, cop, "copula.kind",
                   [&] { return copula_kind_from_name(r.str(cop, "copula", "kind")); });
  const auto order = r.strings(cop, "copula", "order");
  bool order_ok = order.size() == kNumFree;
  for (std::size_t j = 0; order_ok && j < kNumFree; ++j) order_ok = order[j] == kFreeParameters[j];
  if (!order_ok)
    r.fail(cop.get("order"), "copula.order",
           "must be [\"k_y\", \"k_psi\", \"y0\", \"psi0\", \"ms_delta_h\", \"ms_y_m\"]");
  c.method = guarded(r, cop, "copula.shrinkage_method", [&] {
    return shrinkage_method_from_name(r.str(cop, "copula", "shrinkage_method"));
  });
  c.intensity = r.num(cop, "copula", "shrinkage_intensity");
  if (!(c.intensity >= 0.0 && c.intensity <= 1.0))
    r.fail(cop.get("shrinkage_intensity"), "copula.shrinkage_intensity",
           fnum(c.intensity) + " violates 0 <= intensity <= 1");
  c.intensity_schafer_strimmer = r.num(cop, "copula", "intensity_schafer_strimmer");
  c.intensity_loo_cv = r.num(cop, "copula", "intensity_loo_cv");
  c.raised_for_definiteness = r.boolean(cop, "copula", "raised_for_definiteness");
  c.min_eigenvalue = r.num(cop, "copula", "min_eigenvalue");
  c.correlation = r.matrix(cop, "copula", "correlation");
  check_correlation(r, cop, "copula", "correlation", c.correlation, true);
  if (c.kind == CopulaKind::kIndependence && !c.correlation.isIdentity(0.0))
    r.fail(cop.get("correlation"), "copula.correlation",
           "must be the identity for the independence copula");
  c.sample_normal_score = r.matrix(cop, "copula", "sample_normal_score_correlation");
  c.sample_spearman = r.matrix(cop, "copula", "sample_spearman");
  check_correlation(r, cop, "copula", "sample_normal_score_correlation", c.sample_normal_score,
                    false);
  check_correlation(r, cop, "copula", "sample_spearman", c.sample_spearman, false);
  r.matrix(cop, "copula", "fitted_spearman");  // derived, informational
}

void read_bootstrap_correlations(const Reader& r, const toml::table& bs, Bootstrap& b) {
  if (b.resamples > 0) {
    b.correlation_lower = r.matrix(bs, "bootstrap", "correlation_lower");
    b.correlation_upper = r.matrix(bs, "bootstrap", "correlation_upper");
  } else if (bs.get("correlation_lower") || bs.get("correlation_upper")) {
    r.fail(&bs, "bootstrap", "correlation intervals given with resamples = 0");
  }
}

}  // namespace

namespace {

void write_fit(std::ostream& o, const FitOptions& f) {
  if (f.seed > static_cast<std::uint64_t>(std::numeric_limits<long long>::max()))
    throw std::invalid_argument("model file: fit seed " + std::to_string(f.seed) +
                                " violates seed < 2^63 (TOML integers are 64-bit signed)");
  o << "[fit]\n";
  o << "seed = " << f.seed << "\n";
  o << "bootstrap_resamples = " << f.bootstrap_resamples << "\n";
  o << "ci_level = " << fnum(f.ci_level) << "\n";
  o << "candidates = "
    << farray(f.marginal.candidates, [](Family x) { return fstr(family_name(x)); }) << "\n";
  std::vector<std::string> forced;
  for (std::size_t j = 0; j < kNumFree; ++j)
    forced.push_back(f.force[j] ? std::string(family_name(f.forced[j])) : std::string());
  o << "forced = " << farray(forced, [](const std::string& s) { return fstr(s); })
    << "  # per parameter; \"\" = chosen by AICc\n";
  o << "copula = " << fstr(copula_kind_name(f.copula.kind)) << "\n";
  o << "shrinkage_method = " << fstr(shrinkage_method_name(f.copula.shrinkage)) << "\n";
  o << "shrinkage_fixed_intensity = " << fnum(f.copula.fixed_intensity) << "\n";
  o << "min_eigenvalue = " << fnum(f.copula.min_eigenvalue) << "\n\n";
}

void write_subjects(std::ostream& o, const PopulationModel& m) {
  o << "[subjects]  # the data the model was fitted to (for parameter-uncertainty sampling)\n";
  o << "id = " << farray(m.subjects.ids, [](const std::string& s) { return fstr(s); }) << "\n";
  for (std::size_t j = 0; j < kNumFree; ++j) {
    std::vector<double> col;
    for (Eigen::Index i = 0; i < m.subjects.values.rows(); ++i)
      col.push_back(m.subjects.values(i, static_cast<Eigen::Index>(j)));
    o << kFreeParameters[j] << " = " << farray(col, fnum) << "\n";
  }
}

void write_candidate(std::ostream& o, const std::string& p, const FamilyFit& c) {
  o << "\n[[" << p << ".candidates]]\n";
  o << "family = " << fstr(family_name(c.family)) << "\n";
  o << "ok = " << fbool(c.ok) << "\n";
  if (!c.ok) {
    o << "reason = " << fstr(c.reason) << "\n";
    return;
  }
  o << "params = " << farray(c.params, fnum) << "\n";
  o << "log_likelihood = " << fnum(c.log_likelihood) << "\n";
  o << "aicc = " << fnum(c.aicc) << "\n";
  o << "bic = " << fnum(c.bic) << "\n";
  o << "ks = " << fnum(c.ks) << "\n";
  o << "ks_p = " << fnum(c.ks_p) << "\n";
  o << "ad = " << fnum(c.ad) << "\n";
}

// [parameters.<name>] of free parameter j, its intervals and candidate fits.
void write_marginal(std::ostream& o, const PopulationModel& m, std::size_t j) {
  const Marginal& mg = m.marginals[j];
  const std::string p = "parameters." + std::string(kFreeParameters[j]);
  o << "\n[" << p << "]\n";
  o << "units = " << fstr(engine::kDriverUnits[kFreeDriverColumn[j]]) << "\n";
  o << "family = " << fstr(family_name(mg.continuous.family)) << "\n";
  const auto names = family_parameter_names(mg.continuous.family);
  for (std::size_t q = 0; q < names.size(); ++q)
    o << names[q] << " = " << fnum(mg.continuous.params[q]) << "\n";
  o << "p_zero = " << fnum(mg.p_zero) << "\n";
  o << "n_zero = " << mg.n_zero << "\n";
  o << "n_positive = " << mg.n_positive << "\n";
  if (m.bootstrap.resamples > 0) {
    for (std::size_t q = 0; q < names.size(); ++q)
      o << "ci_" << names[q] << " = "
        << farray(
               std::vector<double>{m.bootstrap.params[j][q].lower, m.bootstrap.params[j][q].upper},
               fnum)
        << "\n";
    o << "ci_p_zero = "
      << farray(std::vector<double>{m.bootstrap.p_zero[j].lower, m.bootstrap.p_zero[j].upper}, fnum)
      << "\n";
  }
  for (const FamilyFit& c : mg.candidates) write_candidate(o, p, c);
}

void write_copula(std::ostream& o, const CopulaFit& c) {
  o << "\n[copula]\n";
  o << "kind = " << fstr(copula_kind_name(c.kind)) << "\n";
  o << "order = " << farray(kFreeParameters, [](std::string_view s) { return fstr(s); }) << "\n";
  o << "shrinkage_method = " << fstr(shrinkage_method_name(c.method)) << "\n";
  o << "shrinkage_intensity = " << fnum(c.intensity) << "\n";
  o << "intensity_schafer_strimmer = " << fnum(c.intensity_schafer_strimmer) << "\n";
  o << "intensity_loo_cv = " << fnum(c.intensity_loo_cv) << "\n";
  o << "raised_for_definiteness = " << fbool(c.raised_for_definiteness) << "\n";
  o << "min_eigenvalue = " << fnum(c.min_eigenvalue) << "\n";
  o << "correlation = " << fmatrix(c.correlation) << "\n";
  o << "sample_normal_score_correlation = " << fmatrix(c.sample_normal_score) << "\n";
  o << "sample_spearman = " << fmatrix(c.sample_spearman) << "\n";
  o << "fitted_spearman = " << fmatrix(spearman_of_gaussian(c.correlation)) << "\n";
}

void write_bootstrap(std::ostream& o, const Bootstrap& b) {
  o << "\n[bootstrap]  # percentile intervals; families fixed at the full-sample choice\n";
  o << "resamples = " << b.resamples << "\n";
  o << "failed = " << b.failed << "\n";
  o << "level = " << fnum(b.level) << "\n";
  o << "first_failure = " << fstr(b.first_failure) << "\n";
  if (b.resamples > 0) {
    o << "correlation_lower = " << fmatrix(b.correlation_lower) << "\n";
    o << "correlation_upper = " << fmatrix(b.correlation_upper) << "\n";
  }
}

}  // namespace

std::string model_to_toml(const PopulationModel& m) {
  std::ostringstream o;
  o << "# drivepop population model (docs/population.md lists every key).\n"
       "# Units: k_y deg/ft, k_psi deg/deg, y0 ft, psi0 deg, ms_delta_h deg^2, ms_y_m ft^2, tau "
       "s.\n"
       "# Each parameter: P(X = 0) = p_zero, X | X > 0 from `family`; a Gaussian copula joins\n"
       "# them. Numbers are written in their shortest exact form: the file reads back bit for "
       "bit.\n";
  o << "format = " << fstr(kModelFormat) << "\n";
  o << "format_version = " << kModelFormatVersion << "\n";
  o << "software_version = " << fstr(m.software_version) << "\n\n";

  o << "[provenance]\n";
  o << "source = " << fstr(m.subjects.source) << "\n";
  o << "n_subjects = " << m.subjects.values.rows() << "\n";
  o << "tau_s = " << fnum(m.subjects.tau) << "\n\n";

  write_fit(o, m.options);
  write_subjects(o, m);
  for (std::size_t j = 0; j < kNumFree; ++j) write_marginal(o, m, j);
  write_copula(o, m.copula);
  write_bootstrap(o, m.bootstrap);
  return o.str();
}

void write_model_file(const std::string& path, const PopulationModel& m) {
  const std::string text = model_to_toml(m);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error(path + ": cannot open file for writing");
  out << text;
  if (!out) throw std::runtime_error(path + ": write failed");
}

PopulationModel parse_model_toml(std::string_view text, std::string_view source) {
  const Reader r{std::string(source)};
  const toml::table root = parse_toml(text, source);
  PopulationModel m;
  read_header(r, root, m);
  const std::size_t n = read_provenance(r, root, m);
  read_fit_options(r, root, m.options);
  read_subjects(r, root, n, m);
  const toml::table& params = r.table(root, "", "parameters");
  check_names(r, params, "parameters", free_parameter_names(),
              "unknown parameter (allowed: k_y, k_psi, y0, psi0, ms_delta_h, ms_y_m)");
  const toml::table& bs = read_bootstrap_header(r, root, m.bootstrap);
  for (std::size_t j = 0; j < kNumFree; ++j) read_marginal(r, params, j, m);
  read_copula(r, root, m.copula);
  read_bootstrap_correlations(r, bs, m.bootstrap);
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
