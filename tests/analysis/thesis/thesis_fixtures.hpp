#pragma once
// What the thesis tests share: the thesis's data, loaded once, and the calibrated vehicle and
// gust as the engine's defaults carry them.
#include "drivepop/analysis/thesis/thesis.hpp"

namespace drivepop::test {

inline const analysis::thesis::ThesisData& thesis_data() {
  static const analysis::thesis::ThesisData d = analysis::thesis::load_thesis_data();
  return d;
}

inline analysis::thesis::CalibrationParams engine_defaults() {
  return analysis::thesis::engine_default_params();
}

}  // namespace drivepop::test
