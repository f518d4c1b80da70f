// The reproduction's options as TOML text: the `config` attribute of its HDF5 file.
#include "thesis_options_toml.hpp"

#include <sstream>
#include <vector>

namespace drivepop::analysis::thesis {

std::string config_text(const ReproduceOptions& o) {
  std::ostringstream s;
  s.precision(17);
  s << "seed = " << o.seed << "\nenvironment = \"" << to_string(o.environment)
    << "\"\n[calibration]\nn_starts = " << o.calibration.n_starts
    << "\nmax_evaluations = " << o.calibration.max_evaluations << "\n";
  auto list = [&](const char* name, const std::vector<double>& v) {
    s << name << " = [";
    for (std::size_t i = 0; i < v.size(); ++i) s << (i ? ", " : "") << v[i];
    s << "]\n";
  };
  list("grid_gain_scale", o.calibration.grid_gain_scale);
  list("grid_gust_intensity_deg2_s_per_rad", o.calibration.grid_gust_intensity);
  list("grid_corner_rad_per_s", o.calibration.grid_corner);
  s << "corner_max_rad_per_s = " << o.calibration.corner_max_rad_per_s << "\n";
  list("profile_factors", o.calibration.profile_factors);
  list("profile_corners_rad_per_s", o.calibration.profile_corners);
  auto mc = [&](const char* name, const McOptions& m) {
    s << "[" << name << "]\ndt_s = " << m.sim.dt_s << "\nwarmup_s = " << m.sim.warmup_s
      << "\nduration_s = " << m.sim.duration_s << "\nreplicates = " << m.replicates << "\n";
  };
  mc("phase1_mc", o.phase1_mc);
  s << "[phase2]\nrule = \"" << to_string(o.phase2.rule) << "\"\nreading = \""
    << to_string(o.phase2.reading) << "\"\nscan_step = " << o.phase2.scan_step
    << "\nscan_max = " << o.phase2.scan_max << "\nbisection_steps = " << o.phase2.bisection_steps
    << "\n";
  mc("phase2.search", o.phase2.search);
  mc("phase2.final", o.phase2.final);
  return s.str();
}

}  // namespace drivepop::analysis::thesis
