#include <chrono>
#include <exception>
#include <future>

#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "legcal/session/solver.hpp"

namespace legcal::session {
namespace {

class PipelineSolver final : public Solver {
 public:
  explicit PipelineSolver(const host::PipelineOptions<double>& o) : options_(o) {}
  void submit(io::Recording rec) override {
    future_ = std::async(std::launch::async, [opt = options_, r = std::move(rec)]() {
      // The solve is batch work: on a host with one free core (a small gateway, the HIL guest's one CPU) it must
      // not starve the connection threads reading the hubs (whose kernel queues overflow within a fraction of a
      // second: hidraw keeps 64 reports, hidapi's libusb backend 30) or a hub process on the same machine. This
      // thread only: SCHED_BATCH and nice 10, so the ingest threads win the CPU whenever they wake.
      sched_param sp{};
      (void)::sched_setscheduler(0, SCHED_BATCH, &sp);
      (void)::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), 10);
      SolveOutput out;
      // A thread boundary: an exception escaping here would terminate the daemon, so it becomes a value.
      try {
        auto res = host::run_pipeline<double>(r, opt);
        if (!res) {
          out.error = res.error();
          return out;
        }
        out.input_ok = true;
        out.result = *res;
        out.json = host::result_to_json(out.result, opt);
      } catch (const std::exception& e) {
        out.error = std::string("solver failed: ") + e.what();
      }
      return out;
    });
  }
  std::optional<SolveOutput> poll() override {
    if (!future_.valid() || future_.wait_for(std::chrono::seconds(0)) != std::future_status::ready) {
      return std::nullopt;
    }
    return future_.get();
  }

 private:
  host::PipelineOptions<double> options_;
  std::future<SolveOutput> future_;
};

}  // namespace

std::unique_ptr<Solver> make_pipeline_solver(const host::PipelineOptions<double>& options) {
  return std::make_unique<PipelineSolver>(options);
}

}  // namespace legcal::session
