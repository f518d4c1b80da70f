// The "drivepop.sensitivity" file (docs/guide/results-format.md): labelled arrays (output, input)
// and (output, sobol_input) with dimension scales, a description on every dataset.

#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/analysis/io/labelled_array.hpp"
#include "drivepop/analysis/io/results.hpp"
#include "drivepop/analysis/sensitivity/study.hpp"

namespace drivepop::analysis::sensitivity {
namespace {

// A labelled array along the given scales, with its description (and units when not empty).
void put(h5::Group& g, std::string_view name, const std::vector<double>& data,
         const std::vector<const h5::Dataset*>& scales, std::string_view units,
         std::string_view description) {
  write_array(g, name, data, {}, {units, description, scales});
}

void put_strings(h5::Group& g, std::string_view name, const std::vector<std::string>& data,
                 const h5::Dataset& scale, std::string_view description) {
  write_array(g, name, data, {{}, description, {&scale}});
}

// (outputs x inputs) of one field of an IndexEstimate, row-major.
template <class Get>
std::vector<double> table(const StudyResult& r, std::size_t inputs, Get get) {
  std::vector<double> out;
  out.reserve(r.outputs.size() * inputs);
  for (const auto& o : r.outputs)
    for (std::size_t j = 0; j < inputs; ++j) out.push_back(get(o, static_cast<Eigen::Index>(j)));
  return out;
}

void write_estimate(h5::Group& g, const StudyResult& r, std::size_t inputs,
                    const std::vector<const h5::Dataset*>& scales, std::string_view prefix,
                    std::string_view units, std::string_view what,
                    const IndexEstimate& (*field)(const OutputIndices&)) {
  const std::string p(prefix), w(what);
  put(g, p,
      table(r, inputs, [&](const OutputIndices& o, Eigen::Index j) { return field(o).value(j); }),
      scales, units, w);
  put(g, p + "_lower",
      table(r, inputs, [&](const OutputIndices& o, Eigen::Index j) { return field(o).lower(j); }),
      scales, units, "2.5 % bootstrap percentile of " + p);
  put(g, p + "_upper",
      table(r, inputs, [&](const OutputIndices& o, Eigen::Index j) { return field(o).upper(j); }),
      scales, units, "97.5 % bootstrap percentile of " + p);
  put(g, p + "_se",
      table(r, inputs,
            [&](const OutputIndices& o, Eigen::Index j) { return field(o).standard_error(j); }),
      scales, units, "bootstrap standard error of " + p);
}

// The estimator, the stopping rule's outcome and the design's sizes, as root attributes.
void write_study_attributes(h5::Group& root, const Config& cfg, const StudyResult& r) {
  root.set_attribute("estimator",
                     "shapley: Song-Nelson-Staum random permutations, exact Gaussian-copula "
                     "conditional sampling, noise as the cost of the empty set; sobol: Saltelli "
                     "2010 first order, Jansen total; percentile bootstrap intervals");
  root.set_attribute("stop_reason", r.stop_reason);
  root.set_attribute("converged", std::int64_t{r.converged ? 1 : 0});
  root.set_attribute("target_width", cfg.sensitivity.target_width);
  root.set_attribute("max_runs", static_cast<std::int64_t>(cfg.sensitivity.max_runs));
  root.set_attribute("widest_interval", r.widest);
  root.set_attribute("widest_interval_of", r.widest_what);
  root.set_attribute("confidence", 0.95);
  root.set_attribute("bootstrap", static_cast<std::int64_t>(cfg.sensitivity.bootstrap));
  root.set_attribute("batches", static_cast<std::int64_t>(r.batches));
  root.set_attribute("runs", static_cast<std::int64_t>(r.runs));
  root.set_attribute("replicates", static_cast<std::int64_t>(r.replicates));
  root.set_attribute("shapley_evaluations", static_cast<std::int64_t>(r.shapley_evaluations));
  root.set_attribute("permutations", static_cast<std::int64_t>(r.permutations));
  root.set_attribute("outer", static_cast<std::int64_t>(cfg.sensitivity.outer));
  root.set_attribute("inner", static_cast<std::int64_t>(cfg.sensitivity.inner));
  root.set_attribute("variance_points", static_cast<std::int64_t>(r.variance_points));
  root.set_attribute("sobol_evaluations", static_cast<std::int64_t>(r.sobol_evaluations));
  root.set_attribute("sobol_rows", static_cast<std::int64_t>(r.sobol_rows));
}

// The inputs along the "input" scale: names, units, kind and range.
void write_inputs(h5::Group& root, const StudyResult& r, const h5::Dataset& in_scale) {
  std::vector<std::string> in_names, in_units, in_kind;
  std::vector<double> low, high;
  for (const auto& in : r.inputs) {
    in_names.push_back(in.name);
    in_units.push_back(in.units);
    in_kind.emplace_back(in.driver ? "driver" : "vehicle");
    low.push_back(in.low);
    high.push_back(in.high);
  }
  put_strings(root, "input_name", in_names, in_scale,
              "input: a driver parameter of the population model or a configuration key");
  put_strings(root, "input_units", in_units, in_scale, "units of the input");
  put_strings(root, "input_kind", in_kind, in_scale,
              "driver: drawn from the fitted population model (marginals + Gaussian copula); "
              "vehicle: uniform on [input_low, input_high], independent of the drivers");
  put(root, "input_low", low, {&in_scale}, "",
      "vehicle inputs: lower end of the uniform range; driver inputs: the marginal's 0.5 % "
      "quantile (for reading only: the input is not truncated)");
  put(root, "input_high", high, {&in_scale}, "",
      "vehicle inputs: upper end of the uniform range; driver inputs: the marginal's 99.5 % "
      "quantile");
}

// The outputs along the "output" scale: names, units and the variance decomposition's parts.
void write_outputs(h5::Group& root, const StudyResult& r, const h5::Dataset& out_scale) {
  std::vector<std::string> out_names, out_units;
  std::vector<double> variance, noise, explained, explained_low, explained_high, resolved, constant;
  for (const auto& o : r.outputs) {
    out_names.push_back(o.name);
    out_units.push_back(o.units);
    variance.push_back(o.shapley.variance);
    noise.push_back(o.noise_variance);
    explained.push_back(o.shapley.explained_variance);
    explained_low.push_back(o.shapley.explained_lower);
    explained_high.push_back(o.shapley.explained_upper);
    resolved.push_back(o.shapley.resolved ? 1.0 : 0.0);
    constant.push_back(o.constant ? 1.0 : 0.0);
  }
  put_strings(root, "output_name", out_names, out_scale,
              "output: a /runs measure (mean of the replicates of one evaluation) or a "
              "/stability column of the linear loop");
  put_strings(root, "output_units", out_units, out_scale, "units of the output");
  put(root, "variance", variance, {&out_scale}, "",
      "variance of the output over the inputs' joint law, Monte Carlo noise included (units: "
      "output_units squared)");
  put(root, "noise_variance", noise, {&out_scale}, "",
      "mean over the variance points of the evaluation's Monte Carlo noise (replicates' sample "
      "variance / replicates): the cost of the empty set, attributed to no input");
  put(root, "explained_variance", explained, {&out_scale}, "",
      "variance - noise_variance: what the Shapley effects sum to");
  put(root, "explained_variance_ci_low", explained_low, {&out_scale}, "",
      "lower end of the explained variance's bootstrap interval (the normalised effects' level)");
  put(root, "explained_variance_ci_high", explained_high, {&out_scale}, "",
      "upper end of the explained variance's bootstrap interval");
  put(root, "resolved", resolved, {&out_scale}, "1",
      "1 if the explained variance's interval lies above 0; 0: the output is not resolved above "
      "its Monte Carlo noise and its normalised effects (a ratio to explained_variance) are "
      "noise");
  put(root, "constant", constant, {&out_scale}, "1",
      "1 if the output did not vary (no indices; normalised effects meaningless)");
}

// (output, input): the Shapley effects and their normalised shares.
void write_shapley(h5::Group& root, const StudyResult& r, const h5::Dataset& out_scale,
                   const h5::Dataset& in_scale) {
  const std::size_t I = r.inputs.size();
  const std::vector<const h5::Dataset*> sh{&out_scale, &in_scale};
  write_estimate(root, r, I, sh, "shapley", "",
                 "Shapley effect of the input on the output (variance units: output_units "
                 "squared); sums over inputs to explained_variance",
                 [](const OutputIndices& o) -> const IndexEstimate& { return o.shapley.effects; });
  write_estimate(
      root, r, I, sh, "shapley_normalised", "1",
      "Shapley effect / explained_variance: the share of the output's explained "
      "variance the input carries (sums to 1)",
      [](const OutputIndices& o) -> const IndexEstimate& { return o.shapley.normalised; });
}

// (output, sobol_input): first-order and total Sobol indices, when the study has them.
void write_sobol(h5::Group& root, const StudyResult& r, const h5::Dataset& out_scale) {
  if (r.sobol_inputs.empty()) return;
  const std::size_t S = r.sobol_inputs.size();
  const h5::Dataset sobol_scale = root.write_index_scale("sobol_input", S, "Sobol input index");
  put_strings(root, "sobol_input_name", r.sobol_inputs, sobol_scale,
              "Sobol input: a vehicle input, or 'drivers' (every driver input as one group)");
  const std::vector<const h5::Dataset*> so{&out_scale, &sobol_scale};
  write_estimate(
      root, r, S, so, "sobol_first", "1",
      "first-order Sobol index Var(E[y | x_i]) / variance (Saltelli 2010)",
      [](const OutputIndices& o) -> const IndexEstimate& { return o.sobol->first_order; });
  write_estimate(root, r, S, so, "sobol_total", "1",
                 "total Sobol index E[Var(y | x_-i)] / explained variance (Jansen) of the "
                 "noise-free output: the noise, which the two runs of a pair carry "
                 "independently, taken off",
                 [](const OutputIndices& o) -> const IndexEstimate& { return o.sobol->total; });
  std::vector<double> sv;
  for (const auto& o : r.outputs) sv.push_back(o.sobol->variance);
  put(root, "sobol_variance", sv, {&out_scale}, "",
      "variance of the output over the Sobol design's points (units: output_units squared)");
}

void write_content(h5::File& file, const Config& cfg, const StudyResult& r) {
  h5::Group root = file.root();
  write_study_attributes(root, cfg, r);
  const h5::Dataset in_scale =
      root.write_index_scale("input", r.inputs.size(), "Shapley input index");
  const h5::Dataset out_scale = root.write_index_scale("output", r.outputs.size(), "output index");
  write_inputs(root, r, in_scale);
  write_outputs(root, r, out_scale);
  write_shapley(root, r, out_scale, in_scale);
  write_sobol(root, r, out_scale);
}

}  // namespace

void write_study(const std::string& path, const Config& cfg, const StudyResult& result,
                 const std::string& command) {
  write_atomically(path, [&](const std::string& part) {
    h5::File file = h5::File::create(part);
    write_root_attributes(file, kSensitivityFormat, kSensitivityFormatVersion,
                          ResultsHeader{cfg.seed, to_toml(cfg), command});
    write_content(file, cfg, result);
    file.root().set_attribute("complete", std::int64_t{1});
    file.flush();
    file.close();
  });
}

}  // namespace drivepop::analysis::sensitivity
