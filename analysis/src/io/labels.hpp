#pragma once
// Private to analysis/src/io: what makes a results file a set of labelled arrays (format
// version 2, docs/guide/results-format.md "Dimensions and coordinates"): the dimension scales
// variant, driver and replicate, the per-variant coordinates copied beside the data that uses them,
// the factorial grid's axes and shape, the base parameters, and the check that no dataset of a
// labelled group lacks a description or a scale.

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "drivepop/analysis/io/h5.hpp"
#include "drivepop/analysis/io/results.hpp"

namespace drivepop::analysis::labels {

// The extents known to the writer (nullopt: that dimension is not in the file).
struct Extents {
  std::optional<std::size_t> variants, drivers, replicates;
  std::optional<std::size_t> segments;  // /runs' fourth axis (/runs/segment, written with it)
};

// Groups whose every dataset is labelled (a description and a scale on every axis).
inline constexpr std::string_view kLabelledGroups[] = {"drivers", "variants", "runs", "summary",
                                                       "adaptation"};

// Creates the dimension scales of every labelled group present (variant, driver, replicate:
// int64 indices 0..n-1) and attaches them to every dataset whose shape matches the group's
// rule. Idempotent: run again after more datasets were added.
void attach_scales(h5::File& file, const Extents& e);

// For a finished results file: copies /variants/label and the swept parameters into /runs and
// /summary as coordinates along `variant` (named by each data variable's `coordinates`
// attribute), writes grid_axes/grid_shape where the variants are a complete factorial grid,
// then attach_scales().
void label_results(h5::File& file, const Extents& e);

// "<path>: <what is missing>" for each dataset of a labelled group without a `description`
// attribute or with an axis that has no dimension scale; empty when the file is labelled.
std::vector<std::string> unlabelled(const h5::File& file);

// Writes each row as a numeric root attribute named by its key (double or int64, as the row
// holds it), in order.
void write_base_parameters(h5::Group root, std::span<const ParameterRow> rows);

}  // namespace drivepop::analysis::labels
