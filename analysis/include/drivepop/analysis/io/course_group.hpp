#pragma once
// The course of a results file, /course (docs/guide/results-format.md, "/course"): the path
// sampled along its length (s, curvature, x, y, heading), its segments and its cone lanes, each
// a labelled array (labelled_array.hpp), so that a downstream tool can draw it.

#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/engine/course.hpp"

namespace drivepop::analysis {

// The sampling step of /course/s: 1 ft, or length / 10000 for a course longer than 10000 ft.
double course_sample_step_ft(const engine::Course& course);

// Writes /course under `root`: the dimension scales s (ft, from 0 to the length in
// course_sample_step_ft steps, the length included), segment and cone_lane (indices), and the
// arrays over them. Throws h5::Error if /course exists.
void write_course(h5::Group root, const engine::Course& course);

}  // namespace drivepop::analysis
