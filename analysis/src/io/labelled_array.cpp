#include "drivepop/analysis/io/labelled_array.hpp"

namespace drivepop::analysis {

void label_array(h5::Dataset& ds, const ArrayLabels& labels) {
  if (!labels.description.empty()) ds.set_attribute("description", labels.description);
  for (unsigned axis = 0; axis < labels.scales.size(); ++axis)
    ds.attach_scale(*labels.scales[axis], axis);
}

h5::Dataset write_array(h5::Group& g, std::string_view name, const std::vector<std::string>& data,
                        const ArrayLabels& labels) {
  h5::Dataset ds = g.write_strings(name, data, labels.units);
  label_array(ds, labels);
  return ds;
}

}  // namespace drivepop::analysis
