#include "drivepop/analysis/sensitivity/study.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <span>
#include <sstream>
#include <stdexcept>

#include "drivepop/engine/margins.hpp"
#include "drivepop/engine/measure_catalogue.hpp"
#include "drivepop/engine/parallel.hpp"
#include "drivepop/engine/rng.hpp"
#include "drivepop/engine/stability.hpp"
#include "drivepop/support/format.hpp"
#include "drivepop/support/normal.hpp"

namespace drivepop::analysis::sensitivity {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

double normal_cdf(double z) {
  return std::clamp(support::normal_cdf(z), 0x1p-1000, 1.0 - 0x1p-53);
}

// ---- outputs ------------------------------------------------------------------------------

// The outputs offered: the engine's catalogue of measures (run measures, the linear loop's
// stability and margins).
using OutputSpec = engine::SensitivityOutput;

const OutputSpec& output_spec(std::string_view name) {
  for (const auto& o : engine::kSensitivityOutputs)
    if (o.name == name) return o;
  throw std::invalid_argument("sensitivity.outputs = \"" + std::string(name) +
                              "\" violates: not an output");
}

bool has_run_output(const Config& cfg) {
  return std::any_of(cfg.sensitivity.outputs.begin(), cfg.sensitivity.outputs.end(),
                     [](const std::string& n) { return output_spec(n).run != nullptr; });
}

bool needs_margins(const Config& cfg) {
  return std::any_of(cfg.sensitivity.outputs.begin(), cfg.sensitivity.outputs.end(),
                     [](const std::string& n) { return output_spec(n).margin != nullptr; });
}

// ---- the model of one evaluation ----------------------------------------------------------

// Where the columns of an input point go: driver inputs (index into kFreeParameters) first,
// then vehicle inputs. Points are physical values.
class Evaluator {
 public:
  Evaluator(const Config& cfg, const population::PopulationModel& model,
            const engine::Kernel& kernel)
      : cfg_(cfg),
        model_(model),
        kernel_(kernel),
        runs_(has_run_output(cfg)),
        margins_(needs_margins(cfg)) {
    for (const auto& name : cfg.sensitivity.drivers)
      for (std::size_t j = 0; j < population::kNumFree; ++j)
        if (population::kFreeParameters[j] == name) driver_inputs_.push_back(j);
    base_.tau = model.subjects.tau;
    for (std::size_t j = 0; j < population::kNumFree; ++j)
      engine::driver_field(base_, population::kFreeDriverColumn[j]) =
          model.marginals[j].quantile(0.5);
    for (const auto& o : cfg.sensitivity.outputs) specs_.push_back(&output_spec(o));
  }

  std::size_t driver_inputs() const { return driver_inputs_.size(); }
  std::size_t columns() const { return 2 * specs_.size(); }  // outputs, then their noise

  // Latent z of the chosen driver parameters -> their values (physical).
  double driver_value(std::size_t input, double z) const {
    return model_.marginals[driver_inputs_[input]].quantile(normal_cdf(z));
  }

  // y (rows x columns()): the outputs of each point (a row of physical input values), then
  // each output's noise (the replicates' variance of their mean; 0 for stability outputs).
  void operator()(const MatrixXd& x, MatrixXd& y) const {
    // Rows sharing the vehicle inputs share one vehicle and environment (a plant); the runs of
    // every row go into one RunBatch, whose lanes take runs on different plants.
    std::map<std::vector<double>, std::vector<Index>> groups;
    const std::size_t nd = driver_inputs_.size();
    for (Index i = 0; i < x.rows(); ++i) {
      std::vector<double> v(static_cast<std::size_t>(x.cols()) - nd);
      for (std::size_t k = 0; k < v.size(); ++k) v[k] = x(i, static_cast<Index>(nd + k));
      groups[v].push_back(i);
    }
    std::vector<engine::Vehicle> vehicles;
    std::vector<engine::Environment> environments;
    vehicles.reserve(groups.size());
    environments.reserve(groups.size());
    for (const auto& [values, rows] : groups) {
      Config c = cfg_;
      for (std::size_t k = 0; k < values.size(); ++k)
        cfg_.sensitivity.inputs[k].parameter.set(c, values[k]);
      vehicles.push_back(make_vehicle(c.vehicle));
      environments.push_back(make_environment(c));
    }
    const std::vector<engine::RunMeasures> measures = run_all(x, groups, vehicles, environments);
    std::size_t g = 0, first = 0;
    const auto R = static_cast<std::size_t>(cfg_.sensitivity.replicates);
    for (const auto& [values, rows] : groups) {
      evaluate_group(x, vehicles[g++], rows,
                     std::span<const engine::RunMeasures>(measures).subspan(
                         runs_ ? first : 0, runs_ ? rows.size() * R : 0),
                     y);
      first += rows.size() * R;
    }
  }

 private:
  engine::Driver driver_of(const MatrixXd& x, Index i) const {
    engine::Driver d = base_;
    for (std::size_t k = 0; k < driver_inputs_.size(); ++k)
      engine::driver_field(d, population::kFreeDriverColumn[driver_inputs_[k]]) =
          x(i, static_cast<Index>(k));
    return d;
  }

  static std::uint64_t point_hash(const MatrixXd& x, Index i) {
    std::uint64_t h = 0x5EB5171717ULL;
    for (Index j = 0; j < x.cols(); ++j)
      h = engine::mix64(h ^ std::bit_cast<std::uint64_t>(x(i, j)));
    return h;
  }

  [[noreturn]] void refuse(const MatrixXd& x, Index i, std::string_view output,
                           const std::string& why) const {
    std::ostringstream os;
    os << "sensitivity: output " << output << " " << why << " at";
    const std::size_t nd = driver_inputs_.size();
    for (Index j = 0; j < x.cols(); ++j) {
      const auto k = static_cast<std::size_t>(j);
      os << (j ? ", " : " ")
         << (k < nd ? std::string(population::kFreeParameters[driver_inputs_[k]])
                    : std::string(cfg_.sensitivity.inputs[k - nd].parameter.key()))
         << " = " << x(i, j);
    }
    os << "; narrow the [[sensitivity.input]] ranges or drop the output";
    throw std::invalid_argument(os.str());
  }

  // The replicates of every row, row by row in the groups' order (none without run outputs).
  std::vector<engine::RunMeasures> run_all(
      const MatrixXd& x, const std::map<std::vector<double>, std::vector<Index>>& groups,
      const std::vector<engine::Vehicle>& vehicles,
      const std::vector<engine::Environment>& environments) const {
    if (!runs_ || groups.empty()) return {};
    const auto R = static_cast<std::size_t>(cfg_.sensitivity.replicates);
    std::vector<engine::Plant> plants;
    std::vector<engine::Driver> run_drivers;
    std::vector<engine::RunKey> keys;
    std::vector<std::uint32_t> plant_of;
    for (const auto& [values, rows] : groups) {
      const auto p = static_cast<std::uint32_t>(plants.size());
      plants.push_back({&vehicles[p], &environments[p]});
      for (const Index row : rows) {
        const engine::Driver d = driver_of(x, row);
        for (std::size_t r = 0; r < R; ++r) {
          run_drivers.push_back(d);
          keys.push_back({cfg_.seed, kVariant, point_hash(x, row), r});
          plant_of.push_back(p);
        }
      }
    }
    std::vector<engine::RunMeasures> measures(run_drivers.size());
    kernel_.run(
        {vehicles[0], environments[0], cfg_.simulation, run_drivers, keys, plants, plant_of},
        measures);
    return measures;
  }

  // The outputs of the rows of one group (on `vehicle`; `measures`: their replicates, row by
  // row, if there are run outputs).
  void evaluate_group(const MatrixXd& x, const engine::Vehicle& vehicle,
                      const std::vector<Index>& rows, std::span<const engine::RunMeasures> measures,
                      MatrixXd& y) const {
    const auto R = static_cast<std::size_t>(cfg_.sensitivity.replicates);
    std::vector<engine::Driver> drivers(rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i) drivers[i] = driver_of(x, rows[i]);
    std::optional<engine::LoopResponse> response;
    if (margins_) response.emplace(vehicle);
    const auto K = static_cast<Index>(specs_.size());
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const Index row = rows[i];
      const engine::LinearStability ls = engine::linear_stability(vehicle, drivers[i]);
      engine::Margins m;
      if (margins_)
        m = engine::loop_margins(*response, drivers[i].k_y, drivers[i].k_psi, drivers[i].tau,
                                 ls.max_real < 0.0);
      for (Index k = 0; k < K; ++k) {
        const OutputSpec& s = *specs_[static_cast<std::size_t>(k)];
        double value = 0.0, noise = 0.0;
        if (s.run) {
          double sum = 0.0, sum2 = 0.0;
          for (std::size_t r = 0; r < R; ++r) {
            const engine::RunMeasures& rm = measures[i * R + r];
            if (rm.diverged)
              refuse(x, row, s.name, "diverged (replicate " + std::to_string(r) + ")");
            sum += rm.*s.run;
          }
          value = sum / static_cast<double>(R);
          for (std::size_t r = 0; r < R; ++r) {
            const double e = measures[i * R + r].*s.run - value;
            sum2 += e * e;
          }
          noise = sum2 / static_cast<double>(R - 1) / static_cast<double>(R);
        } else {
          value = s.margin ? m.*s.margin : ls.*s.linear;
        }
        if (!std::isfinite(value))
          refuse(x, row, s.name, "is not finite (" + support::shortest(value) + ")");
        y(row, k) = value;
        y(row, K + k) = noise;
      }
    }
  }

  const Config& cfg_;
  const population::PopulationModel& model_;
  const engine::Kernel& kernel_;
  bool runs_, margins_;
  std::vector<std::size_t> driver_inputs_;
  engine::Driver base_;
  std::vector<const OutputSpec*> specs_;
};

// ---- inputs of the two estimators ---------------------------------------------------------

std::vector<StudyInput> study_inputs(const Config& cfg, const population::PopulationModel& m) {
  std::vector<StudyInput> out;
  for (const auto& name : cfg.sensitivity.drivers)
    for (std::size_t j = 0; j < population::kNumFree; ++j)
      if (population::kFreeParameters[j] == name)
        out.push_back({name, std::string(engine::kDriverUnits[population::kFreeDriverColumn[j]]),
                       true, m.marginals[j].quantile(0.005), m.marginals[j].quantile(0.995)});
  for (const auto& in : cfg.sensitivity.inputs)
    out.push_back({std::string(in.parameter.key()), std::string(in.parameter.units()), false,
                   in.low, in.high});
  return out;
}

// The copula of the Shapley inputs: the population's correlation among the chosen driver
// parameters, the vehicle inputs independent (block diagonal); latent z -> physical values.
CopulaInputs copula_inputs(const Config& cfg, const population::PopulationModel& m,
                           const Evaluator& ev, const std::vector<StudyInput>& inputs) {
  const auto d = static_cast<Index>(inputs.size());
  const auto nd = static_cast<Index>(ev.driver_inputs());
  std::vector<std::size_t> idx;
  for (const auto& name : cfg.sensitivity.drivers)
    for (std::size_t j = 0; j < population::kNumFree; ++j)
      if (population::kFreeParameters[j] == name) idx.push_back(j);
  CopulaInputs c;
  for (const auto& in : inputs) c.names.push_back(in.name);
  c.correlation = MatrixXd::Identity(d, d);
  for (Index a = 0; a < nd; ++a)
    for (Index b = 0; b < nd; ++b)
      c.correlation(a, b) =
          m.copula.correlation(static_cast<Index>(idx[static_cast<std::size_t>(a)]),
                               static_cast<Index>(idx[static_cast<std::size_t>(b)]));
  c.to_inputs = [&ev, inputs, nd](const MatrixXd& z, MatrixXd& x) {
    for (Index i = 0; i < z.rows(); ++i)
      for (Index j = 0; j < z.cols(); ++j) {
        const StudyInput& in = inputs[static_cast<std::size_t>(j)];
        x(i, j) = j < nd ? ev.driver_value(static_cast<std::size_t>(j), z(i, j))
                         : in.low + (in.high - in.low) * normal_cdf(z(i, j));
      }
  };
  return c;
}

// The Sobol design: the vehicle inputs (uniform) and the drivers as one input, whose value u
// keys a stream from which the driver's latent vector is drawn (so the group is drawn from its
// joint law and is independent of the vehicle inputs).
struct SobolDesign {
  IndependentInputs inputs;
  MultiModel model;
};

SobolDesign sobol_design(const Config& cfg, const population::PopulationModel& m,
                         const Evaluator& ev, const CopulaInputs& copula) {
  SobolDesign s;
  const std::size_t nd = ev.driver_inputs(), nv = cfg.sensitivity.inputs.size();
  for (const auto& in : cfg.sensitivity.inputs) {
    s.inputs.names.emplace_back(in.parameter.key());
    s.inputs.quantile.push_back(
        [lo = in.low, hi = in.high](double u) { return lo + (hi - lo) * u; });
  }
  s.inputs.names.emplace_back("drivers");
  s.inputs.quantile.emplace_back([](double u) { return u; });
  const MatrixXd root =
      nd > 0 ? MatrixXd(
                   copula.correlation.topLeftCorner(static_cast<Index>(nd), static_cast<Index>(nd))
                       .llt()
                       .matrixL())
             : MatrixXd();
  (void)m;
  const std::uint64_t seed = cfg.seed;
  s.model = [&ev, root, nd, nv, seed](const MatrixXd& u, MatrixXd& y) {
    MatrixXd x(u.rows(), static_cast<Index>(nd + nv));
    for (Index i = 0; i < u.rows(); ++i) {
      engine::NormalStream g(engine::stream_seed(
          {seed, kVariant, std::bit_cast<std::uint64_t>(u(i, static_cast<Index>(nv))), 1},
          engine::Stream::kSensitivity));
      VectorXd e(static_cast<Index>(nd));
      for (auto& v : e) v = g();
      const VectorXd z = root * e;
      for (std::size_t k = 0; k < nd; ++k)
        x(i, static_cast<Index>(k)) = ev.driver_value(k, z(static_cast<Index>(k)));
      for (std::size_t k = 0; k < nv; ++k)
        x(i, static_cast<Index>(nd + k)) = u(i, static_cast<Index>(k));
    }
    ev(x, y);
  };
  return s;
}

// ---- convergence --------------------------------------------------------------------------

struct Widest {
  double width = 0.0;
  std::string what;
  void consider(const IndexEstimate& e, const std::string& kind, const std::string& output,
                const std::vector<std::string>& names) {
    for (Index j = 0; j < e.value.size(); ++j) {
      // A non-finite bound (a resample without explained variance) is not narrow.
      double w = e.upper(j) - e.lower(j);
      if (!std::isfinite(w)) w = std::numeric_limits<double>::infinity();
      if (w > width || what.empty())
        width = w, what = kind + " " + output + " " + names[static_cast<std::size_t>(j)];
    }
  }
};

// The indices of every output from the samples so far, into res.outputs; returns the widest
// 95 % interval of a normalised index (the stopping rule's measure).
Widest summarise_outputs(const std::vector<std::string>& outputs, const ShapleySamples& shapley,
                         const ShapleyOptions& so, const SobolSamples* sobol,
                         const SobolOptions& bo, const std::vector<std::string>& input_names,
                         StudyResult& res) {
  const std::size_t K = outputs.size();
  res.outputs.clear();
  Widest widest;
  for (std::size_t k = 0; k < K; ++k) {
    OutputIndices o;
    o.name = outputs[k];
    o.units = std::string(output_spec(o.name).units);
    o.shapley = shapley_summary(shapley, k, K + k, so);
    o.noise_variance = o.shapley.variance - o.shapley.explained_variance;
    o.constant = !(o.shapley.explained_variance > 0.0);
    if (sobol) o.sobol = sobol_summary(*sobol, k, bo, K + k);
    if (!o.constant) {
      widest.consider(o.shapley.normalised, "shapley", o.name, input_names);
      if (o.sobol) {
        widest.consider(o.sobol->first_order, "sobol_first", o.name, res.sobol_inputs);
        widest.consider(o.sobol->total, "sobol_total", o.name, res.sobol_inputs);
      }
    }
    res.outputs.push_back(std::move(o));
  }
  return widest;
}

// The stopping rule after a batch: converged (every interval narrower than target_width) or
// out of budget (another batch would exceed max_runs). Sets res.converged and res.stop_reason.
bool stop_now(const SensitivityConfig& sc, const Widest& widest, std::size_t per_batch,
              StudyResult& res) {
  std::ostringstream os;
  if (widest.width < sc.target_width) {
    res.converged = true;
    os << "converged: every 95 % interval of a normalised index is narrower than "
       << sc.target_width << " (widest " << widest.width << ", " << widest.what << ") after "
       << res.runs << " runs";
    res.stop_reason = os.str();
    return true;
  }
  if (res.runs + per_batch > static_cast<std::size_t>(sc.max_runs)) {
    os << "max_runs: " << res.runs << " runs done, another batch (" << per_batch
       << ") would exceed max_runs = " << sc.max_runs << "; widest interval " << widest.width
       << " (" << widest.what << "), target " << sc.target_width;
    res.stop_reason = os.str();
    return true;
  }
  return false;
}

}  // namespace

void validate_study(const Config& cfg) {
  const auto fail = [&](std::string_view key, const std::string& msg) {
    throw std::invalid_argument(origin_of(cfg, key) + ": " + msg);
  };
  if (cfg.population.source != PopulationSource::kFit)
    fail("population.source", "population.source = \"" +
                                  std::string(to_string(cfg.population.source)) +
                                  "\" violates: a sensitivity study draws its drivers from the "
                                  "fitted population model (\"fit\")");
  if (cfg.population.adaptation != "fixed")
    fail("population.adaptation", "population.adaptation = \"" + cfg.population.adaptation +
                                      "\" violates: a sensitivity study needs \"fixed\"");
  if (!cfg.sweep_axes.empty())
    fail(cfg.sweep_axes.front().key(),
         "sweep.axis '" + std::string(cfg.sweep_axes.front().key()) +
             "' violates: a sensitivity study has no sweep axes (give the key a range in "
             "[[sensitivity.input]])");
  const std::size_t d = cfg.sensitivity.drivers.size() + cfg.sensitivity.inputs.size();
  if (d < 2)
    fail("sensitivity.drivers",
         "sensitivity.drivers violates: the study needs >= 2 inputs "
         "(driver parameters and [[sensitivity.input]] together), has " +
             std::to_string(d));
  const std::size_t batch = runs_per_batch(cfg);
  if (static_cast<std::size_t>(cfg.sensitivity.max_runs) < batch)
    fail("sensitivity.max_runs",
         "sensitivity.max_runs = " + std::to_string(cfg.sensitivity.max_runs) +
             " violates >= the runs of one batch (" + std::to_string(batch) + ")");
}

study::Study resolve_study(Config config, std::string base_dir, study::ResolveOptions options) {
  options.study_checks = validate_study;
  options.drivers = false;
  options.time_step = false;
  return study::resolve_study(std::move(config), std::move(base_dir), options);
}

std::size_t runs_per_batch(const Config& cfg) {
  const auto& s = cfg.sensitivity;
  const std::size_t d = s.drivers.size() + s.inputs.size();
  std::size_t evaluations = static_cast<std::size_t>(s.variance_samples) +
                            static_cast<std::size_t>(s.permutations) * (d > 0 ? d - 1 : 0) *
                                static_cast<std::size_t>(s.outer) *
                                static_cast<std::size_t>(s.inner);
  if (!s.inputs.empty())
    evaluations += static_cast<std::size_t>(s.sobol_samples) * (s.inputs.size() + 1 + 2);
  return evaluations * (has_run_output(cfg) ? static_cast<std::size_t>(s.replicates) : 1);
}

StudyResult run_study(const Config& cfg, const population::PopulationModel& model,
                      const StudyOptions& options) {
  validate(cfg);
  validate_study(cfg);
  const engine::Kernel& kernel = options.kernel ? *options.kernel : engine::default_kernel();
  const Evaluator ev(cfg, model, kernel);
  const auto& sc = cfg.sensitivity;
  StudyResult res;
  res.inputs = study_inputs(cfg, model);
  const CopulaInputs copula = copula_inputs(cfg, model, ev, res.inputs);
  const MultiModel shapley_model = [&ev](const MatrixXd& x, MatrixXd& y) { ev(x, y); };
  std::optional<SobolDesign> sobol;
  if (!sc.inputs.empty()) {
    sobol.emplace(sobol_design(cfg, model, ev, copula));
    res.sobol_inputs = sobol->inputs.names;
  }
  const ShapleyBatch sizes{static_cast<std::size_t>(sc.permutations),
                           static_cast<std::size_t>(sc.outer), static_cast<std::size_t>(sc.inner),
                           static_cast<std::size_t>(sc.variance_samples)};
  const std::size_t per_batch = runs_per_batch(cfg);
  ShapleySamples shapley_samples;
  SobolSamples sobol_samples;
  ShapleyOptions so;
  so.bootstrap = static_cast<std::size_t>(sc.bootstrap);
  so.seed = cfg.seed;
  SobolOptions bo;
  bo.bootstrap = static_cast<std::size_t>(sc.bootstrap);
  bo.seed = cfg.seed;
  res.replicates = has_run_output(cfg) ? static_cast<std::size_t>(sc.replicates) : 1;
  std::vector<std::string> names;
  for (const auto& in : res.inputs) names.push_back(in.name);
  while (true) {
    shapley_sample(shapley_model, ev.columns(), copula, sizes, cfg.seed, res.batches,
                   shapley_samples);
    if (sobol)
      sobol_sample(sobol->model, ev.columns(), sobol->inputs,
                   static_cast<std::size_t>(sc.sobol_samples), cfg.seed, res.batches,
                   sobol_samples);
    ++res.batches;
    res.runs += per_batch;
    const Widest widest = summarise_outputs(sc.outputs, shapley_samples, so,
                                            sobol ? &sobol_samples : nullptr, bo, names, res);
    res.widest = widest.width;
    res.widest_what = widest.what;
    if (options.progress)
      options.progress({res.batches, res.runs, static_cast<std::size_t>(sc.max_runs), widest.width,
                        sc.target_width, widest.what});
    if (stop_now(sc, widest, per_batch, res)) break;
  }
  res.shapley_evaluations = shapley_samples.evaluations;
  res.sobol_evaluations = sobol_samples.evaluations;
  res.permutations = shapley_samples.orders.size();
  res.variance_points = static_cast<std::size_t>(shapley_samples.variance_points.rows());
  res.sobol_rows = static_cast<std::size_t>(sobol_samples.a.rows());
  return res;
}

}  // namespace drivepop::analysis::sensitivity
