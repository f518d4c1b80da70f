#pragma once
// The course of a results file, /course (docs/guide/results-format.md, "/course"): the path
// sampled along its length (s, curvature, x, y, heading), its segments and its cone lanes, each
// a labelled array (labelled_array.hpp), so that a downstream tool can draw it.

#include <memory>
#include <span>
#include <string>

#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/engine/course.hpp"

namespace drivepop::analysis {

// The sampling step of /course/s: 1 ft, or length / 10000 for a course longer than 10000 ft.
double course_sample_step_ft(const engine::Course& course);

// Writes /course under `root`: the dimension scales s (ft, from 0 to the length in
// course_sample_step_ft steps, the length included), segment and cone_lane (indices), and the
// arrays over them. Throws h5::Error if /course exists.
void write_course(h5::Group root, const engine::Course& course);

// Writes /course under `root` for variants that drive different courses: /course/variant_<v>
// (v from 0, as /variants' rows) laid out as write_course's /course, none for a variant on the
// straight road (a null course); /course@variants is V. Throws h5::Error if /course exists.
void write_variant_courses(h5::Group root,
                           std::span<const std::shared_ptr<const engine::Course>> courses);

// Whether the variants' courses share one segment axis: `course` (the first variant's) when
// every course has segments with the same names in the same order (their lengths may differ),
// else null and `why_not` says why the per-segment datasets are absent; `cone_lanes`: every
// course has cone lanes (the gates' datasets are written).
struct SharedSegments {
  const engine::Course* course = nullptr;
  bool cone_lanes = false;
  std::string why_not;
};
SharedSegments shared_segments(std::span<const std::shared_ptr<const engine::Course>> courses);

}  // namespace drivepop::analysis
