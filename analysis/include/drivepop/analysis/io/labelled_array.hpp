#pragma once
// The one writer of a labelled array (docs/guide/results-format.md, "Dimensions and
// coordinates"): a dataset with its units, its description and a dimension scale on each axis,
// written in that order. Every file type writes its arrays through it: the results file
// (/drivers, /variants, /runs, /summary), /stability, the sensitivity file and the
// reproduction. (The results file's scales of variant, driver and replicate are attached by
// the results writer once the file's extents are known: its arrays are written without.)

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "drivepop/analysis/io/h5.hpp"

namespace drivepop::analysis {

struct ArrayLabels {
  std::string_view units = {};        // the `units` attribute; "" writes none
  std::string_view description = {};  // the `description` attribute; "" writes none
  // The dimension scale of each axis, in axis order; none: the array gets no scales here.
  std::vector<const h5::Dataset*> scales = {};
};

// The description and the scales of `labels` on a dataset made another way (a /runs dataset
// made by create_dataset, which takes its units).
void label_array(h5::Dataset& ds, const ArrayLabels& labels);

// Writes data as the dataset `name` of g and labels it. dims: the shape (product = data.size());
// {} means the lengths of the scales, or 1-D without scales.
template <h5::Element T>
h5::Dataset write_array(h5::Group& g, std::string_view name, std::span<const T> data,
                        std::vector<hsize_t> dims, const ArrayLabels& labels) {
  if (dims.empty())
    for (const h5::Dataset* s : labels.scales) dims.push_back(s->size());
  h5::Dataset ds = g.write(name, data, dims, labels.units);
  label_array(ds, labels);
  return ds;
}
inline h5::Dataset write_array(h5::Group& g, std::string_view name, const std::vector<double>& data,
                               std::vector<hsize_t> dims, const ArrayLabels& labels) {
  return write_array(g, name, std::span<const double>(data), std::move(dims), labels);
}

// A 1-D array of variable-length UTF-8 strings, labelled.
h5::Dataset write_array(h5::Group& g, std::string_view name, const std::vector<std::string>& data,
                        const ArrayLabels& labels);

// One column of a table whose rows are Row: the value get(row) of every row.
template <class Row>
struct Column {
  std::string_view name, units;
  double (*get)(const Row&);
  std::string_view description = {};
};

// Writes each column as a 1-D array over the rows (any sized range of Row, in its order), in
// column order, with its units and description and the scales given.
template <class Rows>
void write_columns(h5::Group& g, const Rows& rows,
                   std::span<const Column<typename Rows::value_type>> columns,
                   const std::vector<const h5::Dataset*>& scales = {}) {
  std::vector<double> values;
  values.reserve(rows.size());
  for (const auto& c : columns) {
    values.clear();
    for (const auto& row : rows) values.push_back(c.get(row));
    write_array(g, c.name, std::span<const double>(values), {}, {c.units, c.description, scales});
  }
}

}  // namespace drivepop::analysis
