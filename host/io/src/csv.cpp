#include "legcal/io/csv.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <optional>
#include <sstream>
#include <string_view>
#include <system_error>
#include <unordered_map>

#include "legcal/io/file.hpp"

namespace legcal::io {
namespace {

constexpr std::array<const char*, 3> kAxes = {"x", "y", "z"};
constexpr std::array<const char*, 4> kQuatParts = {"w", "x", "y", "z"};

std::string column_name(char imu, const char* group, const char* axis) {
  std::string s(1, imu);
  s += '_';
  s += group;
  s += '_';
  s += axis;
  return s;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) {
    s.remove_prefix(1);
  }
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      out.push_back(trim(line.substr(start)));
      return out;
    }
    out.push_back(trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

std::optional<double> parse_double(std::string_view s) {
  if (s.empty()) {
    return std::nullopt;
  }
  if (s.front() == '+') {
    s.remove_prefix(1);
  }
  double v = 0.0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size()) {
    return std::nullopt;
  }
  return v;
}

// Where each known quantity sits in a row; -1 when the column is absent.
struct Layout {
  int t = -1;
  std::array<std::array<int, 3>, kImuCount> acc{};
  std::array<std::array<int, 3>, kImuCount> gyr{};
  std::array<std::array<int, 3>, kImuCount> mag{};
  std::array<std::array<int, 4>, kImuCount> quat{};
};

template <std::size_t N>
int count_present(const std::array<int, N>& cols) {
  int n = 0;
  for (const int c : cols) {
    n += c >= 0 ? 1 : 0;
  }
  return n;
}

Unexpected<CsvError> fail(std::size_t line, std::string message) {
  return make_unexpected(CsvError{line, std::move(message)});
}

}  // namespace

Expected<Recording, CsvError> read_csv(std::istream& in) {
  Recording rec;
  Layout layout;
  std::size_t column_count = 0;
  bool have_header = false;
  std::size_t line_no = 0;
  std::string line;
  std::vector<double> values;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string_view view = trim(line);
    if (view.empty()) {
      continue;
    }
    if (view.front() == '#') {
      rec.comments.emplace_back(trim(view.substr(1)));
      continue;
    }
    const std::vector<std::string_view> fields = split(view);
    if (!have_header) {
      have_header = true;
      column_count = fields.size();
      std::unordered_map<std::string, int> index;
      for (std::size_t i = 0; i < fields.size(); ++i) {
        const std::string name(fields[i]);
        if (name.empty()) {
          return fail(line_no, "empty column name in header (column " + std::to_string(i + 1) + ")");
        }
        if (!index.emplace(name, static_cast<int>(i)).second) {
          return fail(line_no, "duplicate column '" + name + "' in header");
        }
      }
      auto find = [&](const std::string& name) {
        const auto it = index.find(name);
        return it == index.end() ? -1 : it->second;
      };
      layout.t = find("t");
      if (layout.t < 0) {
        return fail(line_no, "header has no 't' column (time in seconds)");
      }
      for (std::size_t s = 0; s < kImuCount; ++s) {
        const char imu = kImuLetters[s];
        for (std::size_t a = 0; a < 3; ++a) {
          layout.acc[s][a] = find(column_name(imu, "acc", kAxes[a]));
          layout.gyr[s][a] = find(column_name(imu, "gyr", kAxes[a]));
          layout.mag[s][a] = find(column_name(imu, "mag", kAxes[a]));
        }
        for (std::size_t q = 0; q < 4; ++q) {
          layout.quat[s][q] = find(column_name(imu, "quat", kQuatParts[q]));
        }
        // A group is all or nothing: a lone A_acc_x is a typo, not a partial IMU.
        const struct {
          const char* group;
          int present;
          int size;
        } groups[] = {{"acc", count_present(layout.acc[s]), 3},
                      {"gyr", count_present(layout.gyr[s]), 3},
                      {"mag", count_present(layout.mag[s]), 3},
                      {"quat", count_present(layout.quat[s]), 4}};
        for (const auto& g : groups) {
          if (g.present != 0 && g.present != g.size) {
            return fail(line_no, std::string("incomplete column group ") + imu + "_" + g.group +
                                     "_*: " + std::to_string(g.present) + " of " + std::to_string(g.size) + " present");
          }
        }
        const bool acc = groups[0].present == 3;
        const bool gyr = groups[1].present == 3;
        if (acc != gyr) {
          return fail(line_no, std::string("IMU ") + imu + " has " + (acc ? "acc" : "gyr") + " columns but no " +
                                   (acc ? "gyr" : "acc") + " columns");
        }
        rec.has_imu[s] = acc && gyr;
        rec.has_mag[s] = groups[2].present == 3;
        rec.has_quat[s] = groups[3].present == 4;
        if ((rec.has_mag[s] || rec.has_quat[s]) && !rec.has_imu[s]) {
          return fail(line_no, std::string("IMU ") + imu + " has mag or quat columns but no acc/gyr columns");
        }
      }
      if (!rec.has_imu[0] && !rec.has_imu[1] && !rec.has_imu[2]) {
        return fail(line_no, "header names no IMU: expected columns like A_acc_x..A_gyr_z");
      }
      continue;
    }
    if (fields.size() != column_count) {
      return fail(line_no,
                  "row has " + std::to_string(fields.size()) + " fields, header has " + std::to_string(column_count));
    }
    values.assign(fields.size(), 0.0);
    for (std::size_t i = 0; i < fields.size(); ++i) {
      const auto v = parse_double(fields[i]);
      if (!v) {
        return fail(line_no, "column " + std::to_string(i + 1) + ": '" + std::string(fields[i]) + "' is not a number");
      }
      if (!std::isfinite(*v)) {
        return fail(line_no, "column " + std::to_string(i + 1) + ": non-finite value '" + std::string(fields[i]) + "'");
      }
      values[i] = *v;
    }
    const double t = values[static_cast<std::size_t>(layout.t)];
    if (!rec.t_s.empty() && !(t > rec.t_s.back())) {
      char text[96];
      std::snprintf(text, sizeof text, "time does not increase (t = %.9g s after %.9g s)", t, rec.t_s.back());
      return fail(line_no, text);
    }
    std::array<ImuRow, kImuCount> row{};
    for (std::size_t s = 0; s < kImuCount; ++s) {
      if (!rec.has_imu[s]) {
        continue;
      }
      for (std::size_t a = 0; a < 3; ++a) {
        row[s].acc_mps2[a] = values[static_cast<std::size_t>(layout.acc[s][a])];
        row[s].gyr_rad_s[a] = values[static_cast<std::size_t>(layout.gyr[s][a])];
        if (rec.has_mag[s]) {
          row[s].mag_ut[a] = values[static_cast<std::size_t>(layout.mag[s][a])];
        }
      }
      if (rec.has_quat[s]) {
        double norm2 = 0.0;
        for (std::size_t q = 0; q < 4; ++q) {
          row[s].quat_wxyz[q] = values[static_cast<std::size_t>(layout.quat[s][q])];
          norm2 += row[s].quat_wxyz[q] * row[s].quat_wxyz[q];
        }
        if (std::abs(std::sqrt(norm2) - 1.0) > 1e-3) {
          return fail(line_no, std::string("IMU ") + kImuLetters[s] + " quaternion is not unit (norm " +
                                   std::to_string(std::sqrt(norm2)) + ")");
        }
      }
    }
    rec.t_s.push_back(t);
    rec.rows.push_back(row);
  }
  if (in.bad()) {
    return fail(line_no, "read error");
  }
  if (!have_header) {
    return fail(0, "no header line: the file is empty or has only comments");
  }
  if (rec.t_s.empty()) {
    return fail(line_no, "no data rows after the header");
  }
  return rec;
}

Expected<Recording, CsvError> read_csv_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    return fail(0, "cannot open '" + path + "'");
  }
  return read_csv(in);
}

void write_csv(const Recording& rec, std::ostream& out) {
  for (const std::string& c : rec.comments) {
    out << "# " << c << '\n';
  }
  out << 't';
  for (std::size_t s = 0; s < kImuCount; ++s) {
    const char imu = kImuLetters[s];
    if (!rec.has_imu[s]) {
      continue;
    }
    for (const char* a : kAxes) {
      out << ',' << column_name(imu, "acc", a);
    }
    for (const char* a : kAxes) {
      out << ',' << column_name(imu, "gyr", a);
    }
    if (rec.has_mag[s]) {
      for (const char* a : kAxes) {
        out << ',' << column_name(imu, "mag", a);
      }
    }
    if (rec.has_quat[s]) {
      for (const char* q : kQuatParts) {
        out << ',' << column_name(imu, "quat", q);
      }
    }
  }
  out << '\n';
  // %.17g round-trips every double exactly; snprintf avoids locale surprises of iostream formatting.
  char buf[32];
  auto put = [&](double v) {
    std::snprintf(buf, sizeof buf, "%.17g", v);
    out << ',' << buf;
  };
  for (std::size_t i = 0; i < rec.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%.17g", rec.t_s[i]);
    out << buf;
    for (std::size_t s = 0; s < kImuCount; ++s) {
      if (!rec.has_imu[s]) {
        continue;
      }
      const ImuRow& r = rec.rows[i][s];
      for (const double v : r.acc_mps2) {
        put(v);
      }
      for (const double v : r.gyr_rad_s) {
        put(v);
      }
      if (rec.has_mag[s]) {
        for (const double v : r.mag_ut) {
          put(v);
        }
      }
      if (rec.has_quat[s]) {
        for (const double v : r.quat_wxyz) {
          put(v);
        }
      }
    }
    out << '\n';
  }
}

bool write_csv_file(const Recording& rec, const std::string& path, std::string* error) {
  std::ostringstream text;
  write_csv(rec, text);
  return write_text_file_atomic(path, text.str(), error);
}

}  // namespace legcal::io
