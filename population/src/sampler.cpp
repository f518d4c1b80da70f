#include "drivepop/population/sampler.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cmath>
#include <stdexcept>

#include <tbb/blocked_range.h>
#include <tbb/task_arena.h>
#include <boost/random/sobol.hpp>

#include "drivepop/engine/parallel.hpp"
#include "drivepop/engine/rng.hpp"
#include "drivepop/support/normal.hpp"

namespace drivepop::population {
namespace {

constexpr std::size_t kGrain = 256;  // fixed chunk size: chunking never changes a result

double to_unit(std::uint64_t x) {  // strictly inside (0, 1), 53 bits
  return (static_cast<double>(x >> 11) + 0.5) * 0x1p-53;
}

engine::RandomEngine engine_for(std::uint64_t seed, std::uint64_t pop, std::uint64_t index,
                                std::uint64_t sub) {
  return engine::make_engine(engine::RunKey{seed, pop, index, sub}, engine::Stream::kPopulation);
}

void mc_uniforms(std::uint64_t seed, std::uint64_t pop, std::size_t i, std::uint64_t attempt,
                 double* u) {
  auto eng = engine_for(seed, pop, i, attempt);
  for (std::size_t j = 0; j < kNumFree; ++j) u[j] = to_unit(eng());
}

std::uint64_t bounded(engine::RandomEngine& eng, std::uint64_t n) {
  const std::uint64_t limit = ~std::uint64_t{0} - (~std::uint64_t{0} % n);
  std::uint64_t x;
  do x = eng();
  while (x >= limit);
  return x % n;
}

// Random linear matrix scramble (lower-triangular, unit diagonal, in digit order) plus a
// digital shift, per dimension.
struct SobolScramble {
  std::array<std::array<std::uint64_t, 64>, kNumFree> rows{};
  std::array<std::uint64_t, kNumFree> shift{};

  SobolScramble(std::uint64_t seed, std::uint64_t pop) {
    for (std::size_t j = 0; j < kNumFree; ++j) {
      auto eng = engine_for(seed, pop, 0, kSobolKey + j);
      for (int k = 0; k < 64; ++k) {
        const std::uint64_t diag = std::uint64_t{1} << (63 - k);
        const std::uint64_t above = k == 0 ? 0 : (~std::uint64_t{0} << (64 - k));
        rows[j][static_cast<std::size_t>(k)] = diag | (eng() & above);
      }
      shift[j] = eng();
    }
  }
  std::uint64_t apply(std::size_t j, std::uint64_t x) const {
    std::uint64_t y = 0;
    for (int k = 0; k < 64; ++k)
      y |= static_cast<std::uint64_t>(std::popcount(rows[j][static_cast<std::size_t>(k)] & x) & 1)
           << (63 - k);
    return y ^ shift[j];
  }
};

Eigen::MatrixXd cholesky_of(const PopulationModel& m) {
  const Eigen::Index p = kNumFree;
  if (m.copula.kind == CopulaKind::kIndependence) return Eigen::MatrixXd::Identity(p, p);
  if (m.copula.correlation.rows() != p || m.copula.correlation.cols() != p)
    throw std::invalid_argument("population model: copula correlation is not 6 x 6");
  Eigen::LLT<Eigen::MatrixXd> llt(m.copula.correlation);
  if (llt.info() != Eigen::Success)
    throw std::invalid_argument("population model: copula correlation is not positive definite");
  return llt.matrixL();
}

struct Counters {
  std::atomic<std::size_t> invalid{0}, rejected{0}, redrawn{0};
};

// Draws all drivers of one population into out[offset, offset + n).
void sample_one(const PopulationModel& model, const SampleOptions& o, std::uint64_t pop,
                std::size_t offset, SampleResult& res, Counters& counters) {
  const std::size_t n = o.n;
  const Eigen::MatrixXd L = cholesky_of(model);
  std::array<std::vector<std::uint32_t>, kNumFree> perm;
  if (o.method == SampleMethod::kLatinHypercube) {
    for (std::size_t j = 0; j < kNumFree; ++j) {
      auto eng = engine_for(o.seed, pop, 0, kLhsKey + j);
      perm[j].resize(n);
      for (std::size_t i = 0; i < n; ++i) perm[j][i] = static_cast<std::uint32_t>(i);
      for (std::size_t i = n; i > 1; --i)
        std::swap(perm[j][i - 1], perm[j][static_cast<std::size_t>(bounded(eng, i))]);
    }
  }
  const SobolScramble scramble(o.seed, pop);
  const double dn = static_cast<double>(n);
  engine::parallel_loop(
      tbb::blocked_range<std::size_t>(0, n, kGrain),
      [&](const tbb::blocked_range<std::size_t>& range) {
        boost::random::sobol qrng(kNumFree);
        // Boost's sobol skips the origin: its k-th vector (seed(k)) is point k + 1 of the net.
        // Driver i takes point i, the origin for i = 0, so N = 2^m drivers form a (t, m, s)-net.
        if (o.method == SampleMethod::kSobol) qrng.seed(range.begin() == 0 ? 0 : range.begin() - 1);
        for (std::size_t i = range.begin(); i != range.end(); ++i) {
          double u[kNumFree];
          switch (o.method) {
            case SampleMethod::kMonteCarlo:
              mc_uniforms(o.seed, pop, i, 0, u);
              break;
            case SampleMethod::kLatinHypercube:
              mc_uniforms(o.seed, pop, i, 0, u);
              for (std::size_t j = 0; j < kNumFree; ++j)
                u[j] = (static_cast<double>(perm[j][i]) + u[j]) / dn;
              break;
            case SampleMethod::kSobol:
              for (std::size_t j = 0; j < kNumFree; ++j)
                u[j] = to_unit(scramble.apply(j, i == 0 ? 0 : static_cast<std::uint64_t>(qrng())));
              break;
          }
          engine::Driver d;
          std::uint32_t a = 0;
          bool accepted = false;
          while (true) {
            for (double& v : u) v = std::clamp(v, 0x1p-60, 1.0 - 0x1p-53);
            d = driver_from_uniforms(model, L, u);
            bool valid = true;
            try {
              engine::validate(d);
            } catch (const std::invalid_argument&) {
              valid = false;
            }
            if (!valid)
              ++counters.invalid;
            else if (o.acceptable && !o.acceptable(d))
              ++counters.rejected;
            else
              accepted = true;
            ++a;
            if (accepted || a >= o.max_attempts) break;
            mc_uniforms(o.seed, pop, i, a, u);
          }
          if (a > 1) ++counters.redrawn;
          res.drivers[offset + i] = d;
          res.attempts[offset + i] = a;
          res.resolved[offset + i] = accepted ? 1 : 0;
        }
      },
      tbb::simple_partitioner());
}

}  // namespace

std::string_view sample_method_name(SampleMethod m) {
  switch (m) {
    case SampleMethod::kMonteCarlo:
      return "mc";
    case SampleMethod::kLatinHypercube:
      return "lhs";
    case SampleMethod::kSobol:
      return "sobol";
  }
  return "?";
}

SampleMethod sample_method_from_name(std::string_view name) {
  if (name == "mc") return SampleMethod::kMonteCarlo;
  if (name == "lhs") return SampleMethod::kLatinHypercube;
  if (name == "sobol") return SampleMethod::kSobol;
  throw std::invalid_argument("unknown sampling method '" + std::string(name) +
                              "' (known: mc, lhs, sobol)");
}

void validate(const SampleOptions& o) {
  auto bad = [](const std::string& name, const std::string& v, const std::string& rule) {
    throw std::invalid_argument("Invalid sample option: " + name + " = " + v + " violates " + rule);
  };
  if (o.n < 1) bad("n", std::to_string(o.n), "n >= 1");
  if (o.n > (std::size_t{1} << 32)) bad("n", std::to_string(o.n), "n <= 2^32");
  if (o.max_attempts < 1) bad("max_attempts", std::to_string(o.max_attempts), "max_attempts >= 1");
  if (o.populations > 100000)
    bad("populations", std::to_string(o.populations), "populations <= 100000");
  if (o.populations > 0 && o.n * o.populations > (std::size_t{1} << 32))
    bad("n x populations", std::to_string(o.n * o.populations), "n x populations <= 2^32");
}

engine::Driver driver_from_uniforms(const PopulationModel& model, const Eigen::MatrixXd& L,
                                    const double* u) {
  double v[kNumFree];
  if (model.copula.kind == CopulaKind::kIndependence) {
    for (std::size_t j = 0; j < kNumFree; ++j) v[j] = u[j];
  } else {
    double e[kNumFree];
    for (std::size_t j = 0; j < kNumFree; ++j) e[j] = support::normal_quantile(u[j]);
    for (std::size_t j = 0; j < kNumFree; ++j) {
      double x = 0.0;
      for (std::size_t k = 0; k <= j; ++k)
        x += L(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(k)) * e[k];
      v[j] = std::clamp(support::normal_cdf(x), 0x1p-1000, 1.0 - 0x1p-53);
    }
  }
  engine::Driver d;
  d.tau = model.subjects.tau;
  for (std::size_t j = 0; j < kNumFree; ++j)
    engine::driver_field(d, kFreeDriverColumn[j]) = model.marginals[j].quantile(v[j]);
  return d;
}

engine::Driver replay_mc_driver(const PopulationModel& model, std::uint64_t seed, std::size_t i) {
  double u[kNumFree];
  mc_uniforms(seed, 0, i, 0, u);
  for (double& x : u) x = std::clamp(x, 0x1p-60, 1.0 - 0x1p-53);
  return driver_from_uniforms(model, cholesky_of(model), u);
}

SampleResult sample_population(const PopulationModel& model, const SampleOptions& o) {
  validate(o);
  const std::size_t P = o.populations;
  const std::size_t total = P == 0 ? o.n : o.n * P;
  SampleResult res;
  res.drivers.resize(total);
  res.attempts.assign(total, 0);
  res.resolved.assign(total, 0);
  Counters counters;
  auto run = [&] {
    if (P == 0) {
      sample_one(model, o, 0, 0, res, counters);
      return;
    }
    const std::size_t n_subj = static_cast<std::size_t>(model.subjects.values.rows());
    for (std::size_t p = 0; p < P; ++p) {
      const std::uint64_t pop = p + 1;
      PopulationModel pm;
      std::string reason, first_reason;
      bool ok = false;
      std::uint64_t r = 0;
      for (; r < 100 && !ok; ++r) {
        const auto rows = bootstrap_rows(n_subj, o.seed, pop, 0, r);
        Eigen::MatrixXd v(static_cast<Eigen::Index>(n_subj), kNumFree);
        for (std::size_t i = 0; i < n_subj; ++i)
          v.row(static_cast<Eigen::Index>(i)) =
              model.subjects.values.row(static_cast<Eigen::Index>(rows[i]));
        ok = refit_population(model, v, pm, reason);
        if (!ok && first_reason.empty()) first_reason = reason;
      }
      if (!ok)
        throw std::runtime_error("population " + std::to_string(p) +
                                 ": no bootstrap resample of the subjects could be refitted in "
                                 "100 tries; first: " +
                                 first_reason);
      res.report.population_sources.push_back("population " + std::to_string(p) +
                                              ": bootstrap resample " + std::to_string(r - 1));
      sample_one(pm, o, pop, p * o.n, res, counters);
    }
  };
  if (o.threads > 0) {
    tbb::task_arena arena(static_cast<int>(o.threads));
    arena.execute(run);
  } else {
    run();
  }
  res.report.drivers = total;
  res.report.invalid_draws = counters.invalid;
  res.report.rejected_draws = counters.rejected;
  res.report.redrawn_drivers = counters.redrawn;
  for (std::size_t i = 0; i < total; ++i)
    if (!res.resolved[i]) {
      ++res.report.unresolved;
      if (res.report.unresolved_indices.size() < 100) res.report.unresolved_indices.push_back(i);
    }
  return res;
}

std::vector<engine::Driver> sample_drivers(const PopulationModel& model,
                                           const SampleOptions& options) {
  SampleResult r = sample_population(model, options);
  if (r.report.unresolved > 0)
    throw std::runtime_error(
        std::to_string(r.report.unresolved) + " of " + std::to_string(r.report.drivers) +
        " drivers have no acceptable draw in " + std::to_string(options.max_attempts) +
        " attempts (first: driver " + std::to_string(r.report.unresolved_indices.front()) +
        "); the filter rejects most of the population");
  return std::move(r.drivers);
}

}  // namespace drivepop::population
