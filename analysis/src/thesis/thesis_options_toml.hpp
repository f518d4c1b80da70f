// The reproduction's options as TOML text (the `config` attribute of the reproduce file).
#pragma once

#include <string>

#include "drivepop/analysis/thesis/thesis.hpp"

namespace drivepop::analysis::thesis {

// seed, environment, [calibration], [phase1_mc], [phase2], [phase2.search] and [phase2.final]
// of o, doubles with 17 significant digits.
std::string config_text(const ReproduceOptions& o);

}  // namespace drivepop::analysis::thesis
