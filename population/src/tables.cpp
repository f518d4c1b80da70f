#include "drivepop/population/tables.hpp"

#include <array>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace drivepop::population {
namespace detail {
extern const std::pair<std::string_view, std::string_view> kEmbeddedTables[];
extern const std::size_t kEmbeddedTableCount;
}  // namespace detail

namespace {

std::string trim(std::string_view s) {
  std::size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t' || s[b] == '\r')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t' || s[e - 1] == '\r')) --e;
  return std::string(s.substr(b, e - b));
}

std::vector<std::string> split(std::string_view line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    out.push_back(trim(line.substr(start, comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

// A field in double quotes ("k_y") stands for its content; quotes inside are not supported.
std::string unquote(std::string f) {
  if (f.size() >= 2 && f.front() == '"' && f.back() == '"') f = trim(f.substr(1, f.size() - 2));
  return f;
}

std::string lower(std::string s) {
  for (auto& ch : s)
    if (ch >= 'A' && ch <= 'Z') ch = static_cast<char>(ch - 'A' + 'a');
  return s;
}

[[noreturn]] void fail(std::string_view source, std::size_t line, const std::string& why) {
  std::ostringstream os;
  os << source << ":" << line << ": " << why;
  throw std::invalid_argument(os.str());
}

}  // namespace

std::size_t Table::column(std::string_view name) const {
  for (std::size_t i = 0; i < columns.size(); ++i)
    if (columns[i] == name) return i;
  throw std::invalid_argument(source + ": missing column '" + std::string(name) + "'");
}

std::vector<double> Table::values(std::string_view name) const {
  const std::size_t c = column(name);
  std::vector<double> v;
  v.reserve(rows.size());
  for (const auto& r : rows) v.push_back(r[c]);
  return v;
}

Table parse_csv(std::string_view text, std::string_view source) {
  // A UTF-8 byte-order mark (spreadsheet exports) is not part of the first column's name.
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  Table t;
  t.source = std::string(source);
  std::size_t lineno = 0, pos = 0;
  while (pos <= text.size()) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string_view::npos) nl = text.size();
    const std::string line = trim(text.substr(pos, nl - pos));
    pos = nl + 1;
    ++lineno;
    if (line.empty() || line[0] == '#') {
      if (nl == text.size()) break;
      continue;
    }
    auto fields = split(line);
    for (auto& f : fields) f = unquote(std::move(f));
    if (t.columns.empty()) {
      // Column names compare without case ("K_Y" is k_y); each may appear once.
      for (std::size_t i = 0; i < fields.size(); ++i) {
        fields[i] = lower(fields[i]);
        if (fields[i].empty()) fail(source, lineno, "empty column name in header");
        for (std::size_t j = 0; j < i; ++j)
          if (fields[j] == fields[i])
            fail(source, lineno,
                 "column '" + fields[i] + "' appears twice (fields " + std::to_string(j + 1) +
                     " and " + std::to_string(i + 1) + ")");
      }
      t.columns = std::move(fields);
    } else {
      if (fields.size() != t.columns.size())
        fail(source, lineno,
             "has " + std::to_string(fields.size()) + " fields, header has " +
                 std::to_string(t.columns.size()));
      std::vector<double> row;
      row.reserve(fields.size());
      for (std::size_t i = 0; i < fields.size(); ++i) {
        const std::string& f = fields[i];
        char* end = nullptr;
        errno = 0;
        const double v = f.empty() ? NAN : std::strtod(f.c_str(), &end);
        if (f.empty() || end != f.c_str() + f.size() || errno == ERANGE || !std::isfinite(v))
          fail(source, lineno,
               "column '" + t.columns[i] + "' value '" + f + "' is not a finite number");
        row.push_back(v);
      }
      t.rows.push_back(std::move(row));
      t.lines.push_back(lineno);
    }
    if (nl == text.size()) break;
  }
  if (t.columns.empty()) throw std::invalid_argument(std::string(source) + ": no header line");
  return t;
}

Table read_csv_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument(path + ": cannot open file for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_csv(ss.str(), path);
}

std::string_view embedded_table_text(std::string_view stem) {
  for (std::size_t i = 0; i < detail::kEmbeddedTableCount; ++i)
    if (detail::kEmbeddedTables[i].first == stem) return detail::kEmbeddedTables[i].second;
  throw std::invalid_argument("no embedded thesis table named '" + std::string(stem) + "'");
}

Table embedded_table(std::string_view stem) {
  return parse_csv(embedded_table_text(stem), "embedded:" + std::string(stem));
}

std::vector<engine::Driver> drivers_from_table(const Table& t) {
  std::array<std::size_t, engine::kDriverColumns.size()> idx{};
  for (std::size_t j = 0; j < engine::kDriverColumns.size(); ++j)
    idx[j] = t.column(engine::kDriverColumns[j]);
  for (const auto& c : t.columns) {
    bool known = false;
    for (auto k : engine::kDriverColumns) known = known || (c == k);
    if (!known)
      throw std::invalid_argument(t.source + ": unknown column '" + c +
                                  "' (a driver file has k_y,k_psi,y0,psi0,tau,ms_delta_h,ms_y_m)");
  }
  std::vector<engine::Driver> out;
  out.reserve(t.rows.size());
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    engine::Driver d;
    for (std::size_t j = 0; j < idx.size(); ++j) engine::driver_field(d, j) = t.rows[r][idx[j]];
    try {
      engine::validate(d);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(t.source + ": driver row " + std::to_string(r + 1) + ": " +
                                  e.what());
    }
    out.push_back(d);
  }
  if (out.empty()) throw std::invalid_argument(t.source + ": no driver rows");
  return out;
}

std::vector<engine::Driver> read_driver_csv(const std::string& path) {
  return drivers_from_table(read_csv_file(path));
}

void write_driver_csv(const std::string& path, const std::vector<engine::Driver>& drivers) {
  write_driver_csv(path, drivers, {});
}

void write_driver_csv(const std::string& path, const std::vector<engine::Driver>& drivers,
                      const std::vector<std::string>& comments) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error(path + ": cannot open file for writing");
  out << "# drivepop driver file: k_y deg/ft, k_psi deg/deg, y0 ft, psi0 deg, tau s, "
         "ms_delta_h deg^2, ms_y_m ft^2\n";
  for (const auto& c : comments) {
    if (c.find('\n') != std::string::npos)
      throw std::invalid_argument("write_driver_csv: comment line contains a newline");
    out << "# " << c << "\n";
  }
  for (std::size_t j = 0; j < engine::kDriverColumns.size(); ++j)
    out << (j ? "," : "") << engine::kDriverColumns[j];
  out << "\n" << std::setprecision(17);
  for (const auto& d : drivers) {
    for (std::size_t j = 0; j < engine::kDriverColumns.size(); ++j)
      out << (j ? "," : "") << engine::driver_field(d, j);
    out << "\n";
  }
  if (!out) throw std::runtime_error(path + ": write failed");
}

std::vector<engine::Driver> carson1975_phase2_drivers() {
  const Table t = embedded_table("carson1975_table4_phase2_parameters");
  std::vector<engine::Driver> out;
  for (const auto& r : t.rows) {
    engine::Driver d;
    d.k_y = r[t.column("k_y")];
    d.k_psi = r[t.column("k_psi")];
    d.y0 = r[t.column("y0")];
    d.psi0 = r[t.column("psi0")];
    d.tau = 0.5;
    d.ms_delta_h = r[t.column("ms_delta_h")];
    d.ms_y_m = r[t.column("ms_y_m")];
    out.push_back(d);
  }
  return out;
}

}  // namespace drivepop::population
