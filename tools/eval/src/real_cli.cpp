// `legcal-lab eval --real`: the command's body (the option is registered with `legcal-lab eval`).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>

#include "legcal/eval/real.hpp"

namespace legcal::eval {

int run_real_command(const std::string& data_dir, const std::string& out_dir, unsigned threads) {
  RealOptions o;
  o.data_dir = data_dir.empty() ? default_real_data_dir() : data_dir;
  o.out_dir = out_dir;
  o.threads = threads;
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "legcal-lab eval: cannot create '%s': %s\n", out_dir.c_str(), ec.message().c_str());
    return 2;
  }
  auto mutex = std::make_shared<std::mutex>();
  auto last = std::make_shared<int>(0);
  o.progress = [mutex, last](std::size_t done, std::size_t total, const std::string&) {
    const std::lock_guard<std::mutex> lock(*mutex);
    const int decile = static_cast<int>(10 * done / total);
    if (decile > *last) {
      *last = decile;
      std::fprintf(stderr, "legcal-lab eval --real: %3d%% (%zu/%zu jobs)\n", 10 * decile, done, total);
    }
  };
  const auto res = run_real(o);
  const std::string err = write_real_report(res, o);
  if (!err.empty()) {
    std::fprintf(stderr, "legcal-lab eval: %s\n", err.c_str());
    return 2;
  }
  for (const std::string& line : real_summary_lines(res)) {
    std::printf("%s\n", line.c_str());
  }
  std::printf("report: %s/real_recordings.md (%.1f s)\n", out_dir.c_str(), res["meta"]["elapsed_s"].get<double>());
  return 0;
}

}  // namespace legcal::eval
