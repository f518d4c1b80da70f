#pragma once
// Numeric CSV tables: the thesis's tables (compiled in from data/carson1975/) and driver files.
// A table has '#' comment lines, one header line of column names, then rows of numbers.

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "drivepop/engine/driver.hpp"

namespace drivepop::population {

struct Table {
  std::string source;                // file name (or "embedded:<stem>") for messages
  std::vector<std::string> columns;  // header
  std::vector<std::vector<double>> rows;
  std::vector<std::size_t> lines;  // 1-based source line of each row (parallel to rows)

  // Index of a column; throws std::invalid_argument naming the source and column if absent.
  std::size_t column(std::string_view name) const;
  std::vector<double> values(std::string_view name) const;
};

// Parses CSV text. Throws std::invalid_argument "<source>:<line>: <reason>" on a malformed line,
// a non-numeric or non-finite value, a row with the wrong number of fields, or a column named
// twice. A leading UTF-8 byte-order mark is skipped, fields in double quotes stand for their
// content, and column names are lower-cased ("K_Y" is k_y).
Table parse_csv(std::string_view text, std::string_view source);
Table read_csv_file(const std::string& path);

// The thesis tables by file stem, e.g. "carson1975_table4_phase2_parameters".
std::string_view embedded_table_text(std::string_view stem);
Table embedded_table(std::string_view stem);

// Drivers from a table with the columns of engine::kDriverColumns (any order, no others).
// Every driver is validated; errors name the source, the line and the column.
std::vector<engine::Driver> drivers_from_table(const Table& t);
std::vector<engine::Driver> read_driver_csv(const std::string& path);
void write_driver_csv(const std::string& path, const std::vector<engine::Driver>& drivers);
// The same with extra '#' comment lines (provenance) after the units line; each string is one
// line without the leading "# ".
void write_driver_csv(const std::string& path, const std::vector<engine::Driver>& drivers,
                      const std::vector<std::string>& comments);

// The ten Phase-2 drivers of Table 4 (tau = 0.5 s).
std::vector<engine::Driver> carson1975_phase2_drivers();

}  // namespace drivepop::population
