// `legcal-lab simulate` option handling and output files.
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "legcal/sim/sim_cli.hpp"

namespace legcal::sim {
namespace {

void parse(const std::vector<std::string>& args) {
  CLI::App app("legcal");
  app.require_subcommand(1);
  add_simulate_command(app);
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 consumes from the back
  app.parse(reversed);
}

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

const std::string kDir = LEGCAL_SIM_TEST_TMPDIR;

TEST(SimCli, RejectsBadOptions) {
  EXPECT_THROW(parse({"simulate", "--type", "3", "--out", kDir + "/x.csv", "--truth", kDir + "/x.json"}),
               CLI::ValidationError);
  EXPECT_THROW(
      parse({"simulate", "--type", "1", "--noise", "loud", "--out", kDir + "/x.csv", "--truth", kDir + "/x.json"}),
      CLI::ValidationError);
  EXPECT_THROW(parse({"simulate", "--rate", "-5", "--out", kDir + "/x.csv", "--truth", kDir + "/x.json"}),
               CLI::ValidationError);
  EXPECT_THROW(parse({"simulate", "--type", "1", "--truth", kDir + "/x.json"}), CLI::RequiredError);
  EXPECT_THROW(parse({"simulate", "--seed", "abc", "--out", kDir + "/x.csv", "--truth", kDir + "/x.json"}),
               CLI::ParseError);
  EXPECT_THROW(parse({"simulate", "--l-mA", "0.1", "0.2", "--out", kDir + "/x.csv", "--truth", kDir + "/x.json"}),
               CLI::ParseError);
  EXPECT_THROW(parse({"simulate", "--help"}), CLI::CallForHelp);
}

TEST(SimCli, ReportsUnwritableOutput) {
  EXPECT_THROW(
      parse({"simulate", "--duration", "0.5", "--out", kDir + "/no/such/dir/r.csv", "--truth", kDir + "/t.json"}),
      CLI::RuntimeError);
}

TEST(SimCli, WritesSameBytesForSameSeed) {
  const std::vector<std::string> base = {"simulate",   "--type", "1",       "--seed", "9",
                                         "--duration", "3",      "--noise", "mems"};
  for (const char* run : {"a", "b"}) {
    std::vector<std::string> args = base;
    for (const std::string& s : {std::string("--out"), kDir + "/rec_" + run + ".csv", std::string("--truth"),
                                 kDir + "/truth_" + run + ".json"}) {
      args.push_back(s);
    }
    ASSERT_NO_THROW(parse(args));
  }
  const std::string csv = slurp(kDir + "/rec_a.csv");
  EXPECT_FALSE(csv.empty());
  EXPECT_EQ(csv, slurp(kDir + "/rec_b.csv"));
  EXPECT_EQ(slurp(kDir + "/truth_a.json"), slurp(kDir + "/truth_b.json"));
  const nlohmann::json j = nlohmann::json::parse(slurp(kDir + "/truth_a.json"));
  EXPECT_EQ(j["config"]["motion_type"].get<int>(), 1);
  EXPECT_EQ(j["config"]["seed"].get<int>(), 9);
  EXPECT_GT(j["config"]["noise"]["gyr_noise_rad_s"].get<double>(), 0.0);
  EXPECT_EQ(j["l_mA"].size(), 3U);
}

}  // namespace
}  // namespace legcal::sim
