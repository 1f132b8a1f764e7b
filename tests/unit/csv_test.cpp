#include "legcal/io/csv.hpp"

#include <cmath>
#include <sstream>

#include <gtest/gtest.h>

namespace legcal::io {
namespace {

std::string header_abc() {
  std::string h = "t";
  for (const char s : {'A', 'B', 'C'}) {
    for (const char* g : {"acc", "gyr"}) {
      for (const char* a : {"x", "y", "z"}) {
        h += std::string(",") + s + "_" + g + "_" + a;
      }
    }
  }
  return h;
}

std::string row(double t) {
  std::string r = std::to_string(t);
  for (int i = 0; i < 18; ++i) {
    r += ",0.5";
  }
  return r;
}

Expected<Recording, CsvError> parse(const std::string& text) {
  std::istringstream in(text);
  return read_csv(in);
}

TEST(Csv, ReadsCommentsHeaderAndRows) {
  const auto r = parse("# made by hand\n" + header_abc() + "\n" + row(0.0) + "\n" + row(0.01) + "\n");
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_EQ(r->size(), 2u);
  EXPECT_EQ(r->comments.at(0), "made by hand");
  EXPECT_TRUE(r->has_imu[0] && r->has_imu[1] && r->has_imu[2]);
  EXPECT_FALSE(r->has_quat[0]);
  EXPECT_DOUBLE_EQ(r->rows[1][2].gyr_rad_s[2], 0.5);
}

TEST(Csv, ColumnsInAnyOrderAndUnknownOnesIgnored) {
  const auto r = parse("B_gyr_z,extra,t,B_acc_x,B_acc_y,B_acc_z,B_gyr_x,B_gyr_y\n3,99,0.1,1,2,9.8,4,5\n");
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_FALSE(r->has_imu[0]);
  EXPECT_TRUE(r->has_imu[1]);
  EXPECT_DOUBLE_EQ(r->t_s[0], 0.1);
  EXPECT_DOUBLE_EQ(r->rows[0][1].acc_mps2[2], 9.8);
  EXPECT_DOUBLE_EQ(r->rows[0][1].gyr_rad_s[2], 3.0);
}

struct BadCase {
  const char* name;
  std::string text;
  std::size_t line;
  const char* needle;
};

TEST(Csv, EveryMalformedInputNamesItsLine) {
  const std::string h = header_abc();
  const BadCase cases[] = {
      {"bad token", h + "\n" + row(0) + "\n0.01,abc" + std::string(",1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1") + "\n", 3,
       "not a number"},
      {"nan", h + "\n" + row(0) + "\n" + row(0.01).replace(row(0.01).size() - 3, 3, "nan") + "\n", 3, "non-finite"},
      {"time back", h + "\n" + row(0.02) + "\n" + row(0.01) + "\n", 3, "time does not increase"},
      {"time equal", h + "\n" + row(0.02) + "\n" + row(0.02) + "\n", 3, "time does not increase"},
      {"short row", h + "\n" + row(0) + "\n0.01,1,2\n", 3, "fields"},
      {"missing t", "A_acc_x,A_acc_y,A_acc_z,A_gyr_x,A_gyr_y,A_gyr_z\n1,2,3,4,5,6\n", 1, "'t'"},
      {"partial group", "t,A_acc_x,A_acc_y,A_gyr_x,A_gyr_y,A_gyr_z\n0,1,2,4,5,6\n", 1, "incomplete column group"},
      {"acc without gyr", "t,A_acc_x,A_acc_y,A_acc_z\n0,1,2,3\n", 1, "no gyr"},
      {"no imu", "t,foo\n0,1\n", 1, "names no IMU"},
      {"duplicate", "t,t\n0,0\n", 1, "duplicate"},
      {"empty", "# nothing\n", 0, "no header"},
      {"no rows", h + "\n", 1, "no data rows"},
  };
  for (const BadCase& c : cases) {
    const auto r = parse(c.text);
    ASSERT_FALSE(r.has_value()) << c.name;
    EXPECT_EQ(r.error().line, c.line) << c.name << ": " << r.error().message;
    EXPECT_NE(r.error().message.find(c.needle), std::string::npos) << c.name << ": " << r.error().message;
  }
}

TEST(Csv, NonUnitQuaternionIsRejected) {
  const auto r = parse(
      "t,A_acc_x,A_acc_y,A_acc_z,A_gyr_x,A_gyr_y,A_gyr_z,A_quat_w,A_quat_x,A_quat_y,A_quat_z\n"
      "0,0,0,9.81,0,0,0,1,0,0,0\n0.01,0,0,9.81,0,0,0,2,0,0,0\n");
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().line, 3u);
}

TEST(Csv, WriteThenReadIsExact) {
  Recording rec;
  rec.has_imu = {true, true, true};
  rec.has_quat = {true, false, true};
  rec.has_mag = {false, true, false};
  rec.comments = {"round trip"};
  for (int i = 0; i < 50; ++i) {
    rec.t_s.push_back(0.01 * i + 1e-13);
    std::array<ImuRow, kImuCount> row{};
    for (std::size_t s = 0; s < kImuCount; ++s) {
      for (std::size_t a = 0; a < 3; ++a) {
        row[s].acc_mps2[a] = 1.0 / (3.0 + i + static_cast<double>(a + s));
        row[s].gyr_rad_s[a] = -0.1 * i / 7.0;
        row[s].mag_ut[a] = 20.0 + i;
      }
      const double ang = 0.01 * i;
      row[s].quat_wxyz = {std::cos(ang), std::sin(ang), 0.0, 0.0};
    }
    rec.rows.push_back(row);
  }
  std::stringstream buf;
  write_csv(rec, buf);
  const auto back = read_csv(buf);
  ASSERT_TRUE(back.has_value()) << back.error().message;
  ASSERT_EQ(back->size(), rec.size());
  EXPECT_EQ(back->has_quat, rec.has_quat);
  EXPECT_EQ(back->has_mag, rec.has_mag);
  for (std::size_t i = 0; i < rec.size(); ++i) {
    EXPECT_EQ(back->t_s[i], rec.t_s[i]);
    EXPECT_EQ(back->rows[i][0].acc_mps2, rec.rows[i][0].acc_mps2);
    EXPECT_EQ(back->rows[i][2].quat_wxyz, rec.rows[i][2].quat_wxyz);
    EXPECT_EQ(back->rows[i][1].mag_ut, rec.rows[i][1].mag_ut);
  }
}

}  // namespace
}  // namespace legcal::io
