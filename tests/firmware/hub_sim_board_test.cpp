// The sim and linux boards as processes, driven as legcald would drive them: a host connects to the board's local
// SOCK_SEQPACKET socket, speaks the protocol as HID reports or CAN frames, and checks what comes back. Virtual
// time, so the hub never runs ahead of the test and every run sends the same bytes; the only waits are generous
// time-outs on "the answer never came", never assertions on how fast something happened.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <iterator>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include "legcal/firmware/sensing/replay_imu.hpp"
#include "legcal/hal/sim/socket_ports.hpp"
#include "legcal/proto/can.hpp"
#include "legcal/proto/frame.hpp"
#include "legcal/proto/hid.hpp"

namespace legcal {
namespace {

using proto::MsgId;
using Clock = std::chrono::steady_clock;

const std::string kData = LEGCAL_TEST_DATA_DIR;
constexpr std::uint64_t kSerial = 0x4C43'7E57'0000'0042ULL;

/// A fresh directory under /tmp for one test's sockets and files (AF_UNIX paths must stay under 108 bytes).
std::string temp_dir() {
  char tmpl[] = "/tmp/legcal-board-test-XXXXXX";
  const char* d = ::mkdtemp(tmpl);
  EXPECT_NE(d, nullptr);
  return d != nullptr ? std::string(d) : std::string("/tmp");
}

bool file_exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

/// One board process: started with execv, stopped with SIGTERM like a service manager would.
class BoardProcess {
 public:
  BoardProcess(const std::string& exe, const std::vector<std::string>& args) {
    std::vector<std::string> all{exe};
    all.insert(all.end(), args.begin(), args.end());
    pid_ = ::fork();
    if (pid_ == 0) {
      std::vector<char*> argv;
      for (auto& a : all) {
        argv.push_back(a.data());
      }
      argv.push_back(nullptr);
      ::execv(exe.c_str(), argv.data());
      std::perror("execv");
      ::_exit(127);
    }
  }
  ~BoardProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  BoardProcess(const BoardProcess&) = delete;
  BoardProcess& operator=(const BoardProcess&) = delete;

  /// SIGTERM, then the exit status (-1 when it did not exit normally).
  int stop() {
    if (pid_ <= 0) {
      return -1;
    }
    ::kill(pid_, SIGTERM);
    return wait();
  }
  /// Waits for the process to end by itself.
  int wait() {
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

 private:
  pid_t pid_ = -1;
};

struct Received {
  MsgId id;
  std::uint8_t seq;
  std::uint8_t version;
  std::vector<std::uint8_t> payload;
  template <typename M>
  [[nodiscard]] M as() const {
    const auto m = proto::decode_payload<M>(version, Span<const std::uint8_t>(payload.data(), payload.size()));
    EXPECT_TRUE(m.has_value()) << "message " << static_cast<int>(id) << " does not decode";
    return m ? *m : M{};
  }
};

/// The host end of the local transport. HID: a datagram is one 64-byte report. CAN: a datagram is one frame
/// (hal/sim/socket_ports.hpp layout), packets segmented and reassembled per identifier.
class Host {
 public:
  struct Can {
    std::uint8_t node_id = 1;
    bool fd = false;
  };
  /// HID host.
  Host() = default;
  explicit Host(Can can) : can_(can), is_can_(true) {}
  ~Host() { close(); }
  Host(const Host&) = delete;
  Host& operator=(const Host&) = delete;

  /// Connects, retrying while the board is still creating its socket.
  [[nodiscard]] bool connect(const std::string& path, double timeout_s = 60.0) {
    const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (Clock::now() < end) {
      fd_ = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
      sockaddr_un addr{};
      addr.sun_family = AF_UNIX;
      std::strncpy(addr.sun_path, path.c_str(), sizeof(addr.sun_path) - 1);
      if (::connect(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0) {
        return true;
      }
      ::close(fd_);
      fd_ = -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }
  void close() {
    if (fd_ >= 0) {
      ::close(fd_);
      fd_ = -1;
    }
  }

  template <typename M>
  std::uint8_t send(const M& m) {
    std::array<std::uint8_t, proto::kMaxFrameSize> frame{};
    const std::uint8_t seq = seq_++;
    const auto n = proto::encode_frame(m, seq, Span<std::uint8_t>(frame.data(), frame.size()));
    EXPECT_TRUE(n.has_value());
    if (is_can_) {
      const Span<const std::uint8_t> packet(frame.data() + proto::kSyncSize, *n - proto::kSyncSize);
      auto seg = proto::CanSegmenter::make(
          packet, proto::make_can_id(proto::CanPriority::kCommand, can_.node_id, proto::Direction::kToHub),
          can_.fd ? proto::CanFormat::kFd : proto::CanFormat::kClassic);
      EXPECT_TRUE(seg.has_value());
      proto::CanFrame f;
      while (seg->next(&f)) {
        std::array<std::uint8_t, hal::sim::kCanDatagramHeader + proto::kCanFdMax> d{};
        const std::size_t k = hal::sim::encode_can_datagram(f, d.data());
        EXPECT_EQ(::send(fd_, d.data(), k, MSG_NOSIGNAL), static_cast<ssize_t>(k));
      }
    } else {
      std::array<std::uint8_t, 5 * proto::kHidReportSize> reports{};
      const auto k = proto::encode_hid_reports(proto::kHidReportIdOut, Span<const std::uint8_t>(frame.data(), *n),
                                               Span<std::uint8_t>(reports.data(), reports.size()));
      EXPECT_TRUE(k.has_value());
      for (std::size_t r = 0; r < *k; ++r) {
        EXPECT_EQ(::send(fd_, reports.data() + r * proto::kHidReportSize, proto::kHidReportSize, MSG_NOSIGNAL),
                  static_cast<ssize_t>(proto::kHidReportSize));
      }
    }
    return seq;
  }

  /// Reads (and keeps) messages until done(last message) or the time-out; true if done said so.
  bool read_until(const std::function<bool(const Received&)>& done, double timeout_s = 120.0) {
    const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
    bool finished = false;
    while (!finished && Clock::now() < end) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 100) <= 0) {
        continue;
      }
      std::array<std::uint8_t, 128> buf{};
      const ssize_t n = ::recv(fd_, buf.data(), buf.size(), 0);
      if (n <= 0) {
        return false;  // the board closed the connection
      }
      const std::size_t before = got.size();
      feed(buf.data(), static_cast<std::size_t>(n));
      for (std::size_t i = before; i < got.size() && !finished; ++i) {
        finished = done(got[i]);
      }
    }
    return finished;
  }

  /// The first message of id at or after index from, or nullptr.
  [[nodiscard]] const Received* find(MsgId id, std::size_t from = 0) const {
    for (std::size_t i = from; i < got.size(); ++i) {
      if (got[i].id == id) {
        return &got[i];
      }
    }
    return nullptr;
  }
  [[nodiscard]] std::vector<proto::SampleFrame> frames() const {
    std::vector<proto::SampleFrame> out;
    for (const auto& r : got) {
      if (r.id == MsgId::kSampleFrame) {
        out.push_back(r.as<proto::SampleFrame>());
      }
    }
    return out;
  }
  [[nodiscard]] std::size_t frame_count() const {
    std::size_t n = 0;
    for (const auto& r : got) {
      n += r.id == MsgId::kSampleFrame ? 1U : 0U;
    }
    return n;
  }

  /// What the host's decoder saw go wrong: HID reports refused, frames whose CRC failed, CAN segments lost or
  /// malformed.
  [[nodiscard]] std::uint32_t damage_seen() const {
    const auto& can = reassembler_.stats();
    return decoder_.hid_stats().bad_reports + decoder_.stream_stats().bad_crc + can.malformed + can.lost_segments +
           can.orphans + can.duplicate_segments + can.aborted;
  }
  /// SampleFrames missing between the ones received (sample_seq gaps).
  [[nodiscard]] std::uint32_t samples_missing() const {
    std::uint32_t n = 0;
    const auto f = frames();
    for (std::size_t i = 1; i < f.size(); ++i) {
      n += f[i].sample_seq > f[i - 1].sample_seq + 1 ? f[i].sample_seq - f[i - 1].sample_seq - 1 : 0U;
    }
    return n;
  }

  std::vector<Received> got;
  std::uint32_t decode_errors = 0;

 private:
  void feed(const std::uint8_t* data, std::size_t size) {
    auto keep = [&](const proto::PacketView& p) {
      got.push_back({p.id, p.seq, p.version, std::vector<std::uint8_t>(p.payload.begin(), p.payload.end())});
    };
    if (is_can_) {
      proto::CanFrame f;
      if (!hal::sim::decode_can_datagram(data, size, &f)) {
        ++decode_errors;
        return;
      }
      reassembler_.push(f, [&](const proto::CanPacket& p) {
        EXPECT_EQ(p.from.node_id, can_.node_id);
        EXPECT_EQ(p.from.direction, proto::Direction::kToHost);
        keep(p.packet);
      });
      return;
    }
    if (!decoder_.feed_report(Span<const std::uint8_t>(data, size), keep)) {
      ++decode_errors;
    }
  }

  int fd_ = -1;
  Can can_{};
  bool is_can_ = false;
  std::uint8_t seq_ = 0;
  proto::HidReportDecoder decoder_{proto::kHidReportIdIn};
  proto::CanReassembler<8> reassembler_{};
};

proto::LeverArms some_record() {
  proto::LeverArms r;
  r.generation = 11;
  r.created_unix_s = 1'765'000'000;
  r.source = proto::LeverSource::kHost;
  r.lever_m = {0.051F, 0.092F, 0.033F, -0.171F, 0.004F, 0.031F, 0.205F, 0.012F, -0.001F, -0.2F, 0.021F, 0.013F};
  r.std_m.fill(0.0015F);
  r.hip_axis_B = {0.0F, 1.0F, 0.0F};
  r.knee_axis_B = {0.0F, 0.0F, 1.0F};
  r.knee_axis_C = {0.6F, 0.0F, 0.8F};
  return r;
}

std::vector<std::uint8_t> bytes_of(const proto::LeverArms& r) {
  std::array<std::uint8_t, proto::kLeverArmsSize> b{};
  const auto n = proto::encode_payload(r, Span<std::uint8_t>(b.data(), b.size()));
  EXPECT_TRUE(n.has_value());
  return std::vector<std::uint8_t>(b.begin(), b.end());
}

auto ack_of(MsgId command, std::uint8_t seq) {
  return [command, seq](const Received& r) {
    if (r.id == MsgId::kAck) {
      const auto a = r.as<proto::Ack>();
      return a.command == command && a.command_seq == seq;
    }
    if (r.id == MsgId::kNack) {
      const auto n = r.as<proto::Nack>();
      return n.command == command && n.command_seq == seq;
    }
    return false;
  };
}

float norm3(const std::array<float, 3>& v) {
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

/// SetLeverArms, then GetLeverArms returns the record byte for byte.
void expect_lever_arms_round_trip(Host& host) {
  proto::SetLeverArms set;
  set.record = some_record();
  const std::uint8_t s = host.send(set);
  ASSERT_TRUE(host.read_until(ack_of(MsgId::kSetLeverArms, s)));
  ASSERT_EQ(host.got.back().id, MsgId::kAck) << "SetLeverArms was Nacked";
  const std::size_t mark = host.got.size();
  const std::uint8_t g = host.send(proto::GetLeverArms{});
  ASSERT_TRUE(host.read_until(ack_of(MsgId::kGetLeverArms, g)));
  const Received* lever = host.find(MsgId::kLeverArms, mark);
  ASSERT_NE(lever, nullptr);
  EXPECT_EQ(lever->payload, bytes_of(set.record));
}

/// StartStream answers DeviceInfo, then Ack; then n SampleFrames on the 100 Hz grid, every IMU present.
void expect_stream(Host& host, std::size_t n, std::uint8_t can_node_id) {
  const std::uint8_t s = host.send(proto::StartStream{});
  ASSERT_TRUE(host.read_until(ack_of(MsgId::kStartStream, s)));
  const Received* info = host.find(MsgId::kDeviceInfo);
  ASSERT_NE(info, nullptr);
  const auto d = info->as<proto::DeviceInfo>();
  EXPECT_EQ(d.serial, kSerial);
  EXPECT_EQ(d.sample_rate_hz, 100);
  EXPECT_EQ(d.can_node_id, can_node_id);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(d.imu_chip[i], proto::ImuChip::kIcm20948) << "IMU " << i;
    EXPECT_EQ(d.imu_caps[i], proto::kCapMag | proto::kCapQuat) << "IMU " << i;
  }
  ASSERT_TRUE(host.read_until([&](const Received&) { return host.frame_count() >= n; }));
  const auto frames = host.frames();
  for (std::size_t i = 1; i < frames.size(); ++i) {
    ASSERT_EQ(frames[i].sample_seq, frames[i - 1].sample_seq + 1) << "frame " << i;
    EXPECT_EQ(frames[i].timestamp_us - frames[i - 1].timestamp_us, 10'000U) << "frame " << i;
  }
  for (const auto& f : frames) {
    for (std::size_t s2 = 0; s2 < 3; ++s2) {
      const proto::ImuSample& m = f.imu[s2];
      ASSERT_NE(m.flags & proto::kImuPresent, 0) << "seq " << f.sample_seq << " IMU " << s2;
      EXPECT_EQ(m.bus_error_count, 0);
      // Walking-pace motion: specific force within 4 g, rates within 20 rad/s, the earth's field within 25..65 uT.
      EXPECT_LT(norm3(m.acc_mps2), 40.0F);
      EXPECT_LT(norm3(m.gyr_rad_s), 20.0F);
      if ((m.flags & proto::kImuMagValid) != 0) {
        EXPECT_GT(norm3(m.mag_ut), 25.0F);
        EXPECT_LT(norm3(m.mag_ut), 65.0F);
      }
    }
  }
  EXPECT_EQ(host.decode_errors, 0U);
}

class SimBoard : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = temp_dir(); }
  void TearDown() override { (void)std::system(("rm -rf " + dir_).c_str()); }

  std::unique_ptr<BoardProcess> start(const std::vector<std::string>& extra) {
    std::vector<std::string> args{"--time", "virtual", "--serial", std::to_string(kSerial)};
    args.insert(args.end(), extra.begin(), extra.end());
    return std::make_unique<BoardProcess>(LEGCAL_HUB_SIM_EXE, args);
  }
  [[nodiscard]] std::string path(const std::string& name) const { return dir_ + "/" + name; }

  std::string dir_;
};

TEST_F(SimBoard, HidStreamsFramesAndAnswersCommands) {
  const std::string sock = path("hub.hid.sock");
  auto board = start({"--hid-socket", sock, "--type", "0", "--seed", "3"});
  Host host;
  ASSERT_TRUE(host.connect(sock));
  expect_stream(host, 300, 0);
  const std::size_t mark = host.got.size();
  const std::uint8_t g = host.send(proto::GetDeviceInfo{});
  ASSERT_TRUE(host.read_until(ack_of(MsgId::kGetDeviceInfo, g)));
  ASSERT_NE(host.find(MsgId::kDeviceInfo, mark), nullptr);
  expect_lever_arms_round_trip(host);
  EXPECT_EQ(board->stop(), 0);
  EXPECT_FALSE(file_exists(sock)) << "the board leaves its socket behind";
}

TEST_F(SimBoard, AtRestThePelvisReadsOneGAndNoRotation) {
  // Type 1 begins with an axis-isolation phase in which only the leg moves: the pelvis IMU is still.
  const std::string sock = path("rest.hid.sock");
  auto board = start({"--hid-socket", sock, "--type", "1", "--noise", "mems"});
  Host host;
  ASSERT_TRUE(host.connect(sock));
  expect_stream(host, 200, 0);
  for (const auto& f : host.frames()) {
    const proto::ImuSample& a = f.imu[0];
    EXPECT_NEAR(norm3(a.acc_mps2), 9.81F, 0.3F) << "seq " << f.sample_seq;  // noise and the drawn bias
    EXPECT_LT(norm3(a.gyr_rad_s), 0.05F) << "seq " << f.sample_seq;
  }
  EXPECT_EQ(board->stop(), 0);
}

TEST_F(SimBoard, NvFileKeepsLeverArmsAcrossARestart) {
  const std::string sock = path("nv.hid.sock");
  const std::string nv = path("flash.bin");
  {
    auto board = start({"--hid-socket", sock, "--nv", nv});
    Host host;
    ASSERT_TRUE(host.connect(sock));
    expect_lever_arms_round_trip(host);
    EXPECT_EQ(board->stop(), 0);
  }
  auto board = start({"--hid-socket", sock, "--nv", nv});
  Host host;
  ASSERT_TRUE(host.connect(sock));
  const std::uint8_t g = host.send(proto::GetLeverArms{});
  ASSERT_TRUE(host.read_until(ack_of(MsgId::kGetLeverArms, g)));
  const Received* lever = host.find(MsgId::kLeverArms);
  ASSERT_NE(lever, nullptr);
  EXPECT_EQ(lever->payload, bytes_of(some_record()));
  EXPECT_EQ(board->stop(), 0);
}

TEST_F(SimBoard, WriteProtectedFlashNacksSetLeverArmsWithStorageFailure) {
  const std::string sock = path("ro.hid.sock");
  auto board = start({"--hid-socket", sock, "--refuse-lever-arms"});
  Host host;
  ASSERT_TRUE(host.connect(sock));
  proto::SetLeverArms set;
  set.record = some_record();
  const std::uint8_t s = host.send(set);
  ASSERT_TRUE(host.read_until(ack_of(MsgId::kSetLeverArms, s)));
  ASSERT_EQ(host.got.back().id, MsgId::kNack);
  EXPECT_EQ(host.got.back().as<proto::Nack>().reason, proto::NackReason::kStorageFailure);
  // The hub kept what it had (nothing: the default record).
  const std::size_t mark = host.got.size();
  const std::uint8_t g = host.send(proto::GetLeverArms{});
  ASSERT_TRUE(host.read_until(ack_of(MsgId::kGetLeverArms, g)));
  const Received* lever = host.find(MsgId::kLeverArms, mark);
  ASSERT_NE(lever, nullptr);
  EXPECT_EQ(lever->as<proto::LeverArms>().source, proto::LeverSource::kDefault);
  EXPECT_EQ(board->stop(), 0);
}

TEST_F(SimBoard, HostReconnectsAndTheHubAnswersTheNewOne) {
  const std::string sock = path("replug.hid.sock");
  auto board = start({"--hid-socket", sock});
  {
    Host first;
    ASSERT_TRUE(first.connect(sock));
    expect_stream(first, 50, 0);
  }  // unplugged mid-stream
  Host second;
  ASSERT_TRUE(second.connect(sock));
  const std::uint8_t g = second.send(proto::GetDeviceInfo{});
  ASSERT_TRUE(second.read_until(ack_of(MsgId::kGetDeviceInfo, g)));
  // Still streaming (the hub does not know the host changed): frames go on arriving, in order.
  const std::size_t have = second.frame_count();
  ASSERT_TRUE(second.read_until([&](const Received&) { return second.frame_count() >= have + 20; }));
  const auto frames = second.frames();
  for (std::size_t i = 1; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].sample_seq, frames[i - 1].sample_seq + 1);
  }
  EXPECT_EQ(board->stop(), 0);
}

TEST_F(SimBoard, ChipThatStopsAnsweringIsReportedAndMarkedAbsent) {
  const std::string sock = path("nak.hid.sock");
  auto board = start({"--hid-socket", sock, "--nak-imu", "C", "--nak-from", "1.0"});
  Host host;
  ASSERT_TRUE(host.connect(sock));
  (void)host.send(proto::StartStream{});
  ASSERT_TRUE(host.read_until([](const Received& r) {
    return r.id == MsgId::kEvent && r.as<proto::Event>().code == proto::EventCode::kImuBusError;
  }));
  EXPECT_EQ(host.got.back().as<proto::Event>().imu, 2);
  const auto frames = host.frames();
  ASSERT_FALSE(frames.empty());
  EXPECT_EQ(frames.back().imu[2].flags & proto::kImuPresent, 0);
  EXPECT_NE(frames.back().imu[2].bus_error_count, 0);
  EXPECT_NE(frames.back().imu[0].flags & proto::kImuPresent, 0);
  EXPECT_EQ(board->stop(), 0);
}

TEST_F(SimBoard, RebootRestartsTheApplicationAndKeepsTheFlash) {
  const std::string sock = path("reset.hid.sock");
  auto board = start({"--hid-socket", sock});
  Host host;
  ASSERT_TRUE(host.connect(sock));
  expect_lever_arms_round_trip(host);
  expect_stream(host, 20, 0);
  proto::Reset reset;
  reset.kind = proto::ResetKind::kReboot;
  const std::uint8_t r = host.send(reset);
  ASSERT_TRUE(host.read_until(ack_of(MsgId::kReset, r)));
  ASSERT_EQ(host.got.back().id, MsgId::kAck);
  const std::size_t mark = host.got.size();
  const std::uint8_t g = host.send(proto::GetLeverArms{});
  ASSERT_TRUE(host.read_until(ack_of(MsgId::kGetLeverArms, g)));
  const Received* lever = host.find(MsgId::kLeverArms, mark);
  ASSERT_NE(lever, nullptr);
  EXPECT_EQ(lever->payload, bytes_of(some_record()));
  // A rebooted hub does not stream until asked again.
  EXPECT_EQ(host.find(MsgId::kSampleFrame, mark), nullptr);
  EXPECT_EQ(board->stop(), 0);
}

TEST_F(SimBoard, DefaultSocketIsInTheDiscoveryDirectoryNamedBySerial) {
  // legcald looks for *.hid.sock / *.can.sock in $XDG_RUNTIME_DIR/legcal/sim.
  const char* old = std::getenv("XDG_RUNTIME_DIR");
  const std::string saved = old != nullptr ? old : "";
  ::setenv("XDG_RUNTIME_DIR", dir_.c_str(), 1);
  auto board = start({});
  if (old != nullptr) {
    ::setenv("XDG_RUNTIME_DIR", saved.c_str(), 1);
  } else {
    ::unsetenv("XDG_RUNTIME_DIR");
  }
  const std::string sock = dir_ + "/legcal/sim/4c437e5700000042.hid.sock";
  Host host;
  ASSERT_TRUE(host.connect(sock));
  const std::uint8_t g = host.send(proto::GetDeviceInfo{});
  ASSERT_TRUE(host.read_until(ack_of(MsgId::kGetDeviceInfo, g)));
  ASSERT_NE(host.find(MsgId::kDeviceInfo), nullptr);
  EXPECT_EQ(host.find(MsgId::kDeviceInfo)->as<proto::DeviceInfo>().serial, kSerial);
  EXPECT_EQ(board->stop(), 0);
  EXPECT_FALSE(file_exists(sock));
}

TEST_F(SimBoard, RealTimeKeepsTheSampleGridAndStopsAfterTheDuration) {
  const std::string sock = path("real.hid.sock");
  BoardProcess board(LEGCAL_HUB_SIM_EXE,
                     {"--hid-socket", sock, "--time", "real", "--duration", "3", "--serial", std::to_string(kSerial)});
  Host host;
  ASSERT_TRUE(host.connect(sock));
  (void)host.send(proto::StartStream{});
  ASSERT_TRUE(host.read_until([&](const Received&) { return host.frame_count() >= 50; }));
  // A loaded machine may make the loop late (an overrun skips instants, and says so); the instants stay on the
  // grid whatever happens.
  const auto frames = host.frames();
  for (std::size_t i = 1; i < frames.size(); ++i) {
    ASSERT_GT(frames[i].sample_seq, frames[i - 1].sample_seq);
    EXPECT_EQ(frames[i].timestamp_us - frames[0].timestamp_us,
              std::uint64_t{10'000} * (frames[i].sample_seq - frames[0].sample_seq));
  }
  EXPECT_EQ(board.wait(), 0);  // by itself, at 3 s of hub time
  EXPECT_FALSE(file_exists(sock));
}

// --speed 5: hub time runs five times faster than the wall clock (2 s of hub time in about 0.4 s; how fast is the
// demo's to show, `tools/run demo`, not a test's to time); the stream keeps hub time's 10 ms grid, and the board ends
// by itself at 2 s of hub time.
TEST_F(SimBoard, SpeedKeepsTheStreamOnTheHubTimeGrid) {
  const std::string sock = path("fast.hid.sock");
  const auto start = Clock::now();
  BoardProcess board(LEGCAL_HUB_SIM_EXE, {"--hid-socket", sock, "--time", "real", "--speed", "5", "--duration", "2",
                                          "--serial", std::to_string(kSerial)});
  Host host;
  ASSERT_TRUE(host.connect(sock));
  (void)host.send(proto::StartStream{});
  // Everything until the board closes the connection at the end of its duration (the time-out is for a hang).
  EXPECT_FALSE(host.read_until([](const Received&) { return false; }, 60.0));
  EXPECT_EQ(board.wait(), 0);
  std::printf("2 s of hub time at speed 5: %.2f s wall\n", std::chrono::duration<double>(Clock::now() - start).count());
  // How many frames arrive depends on when the host got connected (hub time runs from the board's start), so only
  // two are required for the grid.
  const auto frames = host.frames();
  ASSERT_GE(frames.size(), 2U);
  EXPECT_LE(frames.back().timestamp_us - frames.front().timestamp_us, std::uint64_t{2'000'000});
  for (std::size_t i = 1; i < frames.size(); ++i) {
    ASSERT_GT(frames[i].sample_seq, frames[i - 1].sample_seq);
    EXPECT_EQ(frames[i].timestamp_us - frames[0].timestamp_us,
              std::uint64_t{10'000} * (frames[i].sample_seq - frames[0].sample_seq));
  }
}

TEST_F(SimBoard, SpeedIsForRealTimeOnly) {
  BoardProcess board(LEGCAL_HUB_SIM_EXE, {"--hid-socket", path("v.hid.sock"), "--time", "virtual", "--speed", "5"});
  EXPECT_NE(board.wait(), 0);
  BoardProcess too_fast(LEGCAL_HUB_SIM_EXE, {"--hid-socket", path("r.hid.sock"), "--speed", "500"});
  EXPECT_NE(too_fast.wait(), 0);
}

class SimBoardCan : public SimBoard, public ::testing::WithParamInterface<bool> {};

TEST_P(SimBoardCan, StreamsFramesAndAnswersCommands) {
  const bool fd = GetParam();
  const std::string sock = path("hub.can.sock");
  std::vector<std::string> args{"--can-socket", sock, "--node-id", "5"};
  if (fd) {
    args.emplace_back("--can-fd");
  }
  auto board = start(args);
  Host host(Host::Can{5, fd});
  ASSERT_TRUE(host.connect(sock));
  expect_stream(host, 200, 5);
  expect_lever_arms_round_trip(host);
  EXPECT_EQ(board->stop(), 0);
}

INSTANTIATE_TEST_SUITE_P(ClassicAndFd, SimBoardCan, ::testing::Values(false, true),
                         [](const ::testing::TestParamInfo<bool>& i) { return i.param ? "Fd" : "Classic"; });

TEST_F(SimBoard, OnHubRecalibrationFindsTheTrueLeverArms) {
  const std::string sock = path("recal.hid.sock");
  const std::string truth_path = path("truth.json");
  auto board = start({"--hid-socket", sock, "--type", "0", "--seed", "5", "--noise", "mems", "--truth", truth_path});
  Host host;
  ASSERT_TRUE(host.connect(sock));
  // Stream for 3 s first, as a host would: the orientation filters settle before the window starts.
  (void)host.send(proto::StartStream{});
  ASSERT_TRUE(host.read_until([&](const Received&) { return host.frame_count() >= 300; }));
  proto::Recalibrate rc;
  rc.window_length_ms = 30000;
  const std::uint8_t s = host.send(rc);
  ASSERT_TRUE(host.read_until(ack_of(MsgId::kRecalibrate, s)));
  ASSERT_EQ(host.got.back().id, MsgId::kAck);
  // The solve runs under the sanitizers in the debug build: the time-out is for a hang, not a speed limit.
  ASSERT_TRUE(host.read_until(
      [](const Received& r) {
        return r.id == MsgId::kLeverArms && r.as<proto::LeverArms>().source == proto::LeverSource::kOnHub;
      },
      1200.0));
  const auto result = host.got.back().as<proto::LeverArms>();
  const Received* done = nullptr;
  for (const auto& r : host.got) {
    if (r.id == MsgId::kEvent && r.as<proto::Event>().code == proto::EventCode::kRecalibrationDone) {
      done = &r;
    }
  }
  ASSERT_NE(done, nullptr);
  const auto ev = done->as<proto::Event>();
  const auto value = static_cast<std::uint32_t>(ev.value);
  EXPECT_EQ(value & 0xFFU, result.status);
  EXPECT_EQ(result.status, 0) << "calib status";
  EXPECT_NE(value & (1U << 8U), 0U) << "stored in NV";

  std::ifstream f(truth_path);
  ASSERT_TRUE(f.good());
  const auto truth = nlohmann::json::parse(f);
  const char* keys[] = {"l_mA", "l_mB", "l_nB", "l_nC"};
  double worst_m = 0.0;
  for (std::size_t k = 0; k < 4; ++k) {
    double e2 = 0.0;
    for (std::size_t a = 0; a < 3; ++a) {
      const double d = static_cast<double>(result.lever_m[3 * k + a]) - truth[keys[k]][a].get<double>();
      e2 += d * d;
    }
    std::printf("recalibration: %s error %.1f mm\n", keys[k], std::sqrt(e2) * 1000.0);
    worst_m = std::max(worst_m, std::sqrt(e2));
  }
  std::printf("recalibration: excitation hip %.2f knee %.2f\n", static_cast<double>((value >> 16U) & 0xFFU) / 100.0,
              static_cast<double>((value >> 24U) & 0xFFU) / 100.0);
  // Fused orientations (drift, heading) limit what any method gets from 30 s: a generous bound.
  EXPECT_LT(worst_m, 0.03);
  EXPECT_EQ(board->stop(), 0);
}

TEST(LinuxBoard, ReplayedWindowStreamsTheRecordedSamples) {
  const std::string dir = temp_dir();
  const std::string sock = dir + "/replay.hid.sock";
  const std::string window = kData + "/hub_window_34s_100hz.bin";
  std::ifstream f(window, std::ios::binary);
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const auto rec = firmware::sensing::ReplayRecording::parse(bytes.data(), bytes.size());
  ASSERT_TRUE(rec.has_value());
  BoardProcess board(LEGCAL_HUB_LINUX_EXE, {"--hid-socket", sock, "--replay", window, "--time", "virtual", "--serial",
                                            std::to_string(kSerial)});
  Host host;
  ASSERT_TRUE(host.connect(sock));
  (void)host.send(proto::StartStream{});
  ASSERT_TRUE(host.read_until([&](const Received&) { return host.frame_count() >= 100; }));
  for (const auto& fr : host.frames()) {
    ASSERT_LT(fr.sample_seq, rec->count());
    for (std::size_t s = 0; s < 3; ++s) {
      const firmware::sensing::ImuReading want = rec->reading(fr.sample_seq, s);
      ASSERT_NE(fr.imu[s].flags & proto::kImuPresent, 0);
      for (std::size_t k = 0; k < 3; ++k) {
        // The wire carries fixed point: one step of it is the only difference allowed.
        EXPECT_NEAR(fr.imu[s].acc_mps2[k], want.acc_mps2[k], proto::kAccStep_mps2) << fr.sample_seq;
        EXPECT_NEAR(fr.imu[s].gyr_rad_s[k], want.gyr_rad_s[k], proto::kGyrStep_rad_s) << fr.sample_seq;
      }
    }
  }
  EXPECT_EQ(board.stop(), 0);
  (void)std::system(("rm -rf " + dir).c_str());
}

TEST(LinuxBoard, ReplayEndsWithTheRecordingInsteadOfHoldingItsLastSample) {
  const std::string dir = temp_dir();
  const std::string sock = dir + "/end.hid.sock";
  const std::string window = kData + "/hub_window_34s_100hz.bin";
  std::ifstream f(window, std::ios::binary);
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const auto rec = firmware::sensing::ReplayRecording::parse(bytes.data(), bytes.size());
  ASSERT_TRUE(rec.has_value());
  BoardProcess board(LEGCAL_HUB_LINUX_EXE, {"--hid-socket", sock, "--replay", window, "--time", "virtual"});
  Host host;
  ASSERT_TRUE(host.connect(sock));
  (void)host.send(proto::StartStream{});
  // The board goes away at the end: read_until ends on the closed connection, not on its condition.
  EXPECT_FALSE(host.read_until([&](const Received&) { return host.frame_count() > rec->count() + 10U; }));
  EXPECT_EQ(board.wait(), 0);
  const auto frames = host.frames();
  ASSERT_FALSE(frames.empty());
  // Every sample streamed is one of the recording's: none past its end, and the stream got close to the end.
  const std::uint32_t first = frames.front().sample_seq;
  EXPECT_LT(frames.back().sample_seq - first, rec->count());
  EXPECT_GT(frames.back().sample_seq - first + 5U, rec->count() - first);
  (void)std::system(("rm -rf " + dir).c_str());
}

TEST(LinuxBoard, MissingCanInterfaceIsAnErrorNotAHang) {
  BoardProcess board(LEGCAL_HUB_LINUX_EXE,
                     {"--can", "legcalnone0", "--replay", kData + "/hub_window_34s_100hz.bin", "--time", "virtual"});
  EXPECT_EQ(board.wait(), 2);
}

TEST(LinuxBoard, WithoutAReplayedWindowItRefusesToStart) {
  // The Linux board has no emulated IMUs (no simulator in it): the IMUs are a replayed window or nothing.
  BoardProcess board(LEGCAL_HUB_LINUX_EXE, {"--can", "legcalnone0", "--time", "virtual"});
  EXPECT_NE(board.wait(), 0);
}

/// StartStream, Ack, frames flowing (no faults on the answer in these tests: only schedules).
void expect_stream_started(Host& host) {
  const std::uint8_t s = host.send(proto::StartStream{});
  ASSERT_TRUE(host.read_until(ack_of(MsgId::kStartStream, s)));
}

// ---- injected faults (--fault) ----------------------------------------------------------------------------------

/// Sends GetDeviceInfo until its Ack comes (the faults may take a command or its answer); true when one did.
bool answers_get_device_info(Host& host) {
  for (int attempt = 0; attempt < 20; ++attempt) {
    const std::size_t mark = host.got.size();
    const std::uint8_t g = host.send(proto::GetDeviceInfo{});
    if (host.read_until(ack_of(MsgId::kGetDeviceInfo, g), 10.0) && host.find(MsgId::kDeviceInfo, mark) != nullptr) {
      return true;
    }
  }
  return false;
}

/// StartStream until acked (or, under faults, until frames flow: the Ack itself may be what was damaged).
void start_stream(Host& host) {
  for (int attempt = 0; attempt < 20; ++attempt) {
    const std::uint8_t s = host.send(proto::StartStream{});
    if (host.read_until(ack_of(MsgId::kStartStream, s), 10.0) || host.frame_count() > 0) {
      return;
    }
  }
  ADD_FAILURE() << "the stream never started";
}

TEST_F(SimBoard, ReportFaultsAreSeenByTheHostAndTheHubKeepsStreamingAndAnswering) {
  const std::string sock = path("faults.hid.sock");
  auto board = start({"--hid-socket", sock, "--fault", "drop=0.02,corrupt=0.02", "--fault", "dup=0.02,reorder=0.02",
                      "--fault-seed", "5"});
  Host host;
  ASSERT_TRUE(host.connect(sock));
  start_stream(host);
  ASSERT_TRUE(host.read_until([&](const Received&) { return host.frame_count() >= 1000; }));
  EXPECT_GT(host.damage_seen(), 0U) << "no CRC error or refused report: were the faults injected?";
  EXPECT_GT(host.samples_missing(), 0U) << "no SampleFrame lost";
  const auto frames = host.frames();
  for (std::size_t i = 1; i < frames.size(); ++i) {
    // What gets through is whole: no frame that passed the CRC carries a wrong time for its sequence number.
    ASSERT_GT(frames[i].sample_seq, frames[i - 1].sample_seq) << "frame " << i;
    EXPECT_EQ(frames[i].timestamp_us - frames[i - 1].timestamp_us,
              10'000ULL * (frames[i].sample_seq - frames[i - 1].sample_seq));
  }
  EXPECT_TRUE(answers_get_device_info(host));
  const std::size_t have = host.frame_count();
  ASSERT_TRUE(host.read_until([&](const Received&) { return host.frame_count() >= have + 100; }));
  EXPECT_EQ(board->stop(), 0);
}

TEST_F(SimBoard, StalledLoopShowsAsAnOverrunGapAndTheStreamGoesOn) {
  const std::string sock = path("stall.hid.sock");
  auto board = start({"--hid-socket", sock, "--fault", "stall=1:0.5"});
  Host host;
  ASSERT_TRUE(host.connect(sock));
  expect_stream_started(host);
  ASSERT_TRUE(host.read_until([&](const Received&) { return host.frame_count() >= 200; }));
  const auto frames = host.frames();
  int gaps = 0;
  for (std::size_t i = 1; i < frames.size(); ++i) {
    if (frames[i].sample_seq != frames[i - 1].sample_seq + 1) {
      ++gaps;
      // The first tick at or after 1.0 s sampled, then the loop blocked until 1.5 s; the next tick takes the last
      // instant before 1.5 s (kept on the grid) and counts the ones in between as missed.
      EXPECT_GE(frames[i - 1].timestamp_us, 1'000'000U);
      EXPECT_LT(frames[i - 1].timestamp_us, 1'010'000U);
      EXPECT_GT(frames[i].timestamp_us, 1'490'000U);
      EXPECT_LE(frames[i].timestamp_us, 1'500'000U);
      EXPECT_EQ(frames[i].timestamp_us - frames[i - 1].timestamp_us,
                10'000ULL * (frames[i].sample_seq - frames[i - 1].sample_seq));
      EXPECT_NE(frames[i].hub_flags & proto::kHubSampleOverrun, 0) << "the frame after the stall is flagged";
    }
  }
  EXPECT_EQ(gaps, 1);
  EXPECT_EQ(host.decode_errors, 0U);
  EXPECT_TRUE(answers_get_device_info(host));
  EXPECT_EQ(board->stop(), 0);
}

TEST_F(SimBoard, InjectedDisconnectIsAnUnplugAndTheHubTakesTheHostBack) {
  const std::string sock = path("unplug.hid.sock");
  auto board = start({"--hid-socket", sock, "--fault", "disconnect=1:0.5"});
  std::uint32_t last_seq = 0;
  {
    Host first;
    ASSERT_TRUE(first.connect(sock));
    expect_stream_started(first);
    // The board closes the connection at 1.0 s of hub time: read_until ends without its condition.
    EXPECT_FALSE(first.read_until([&](const Received&) { return first.frame_count() >= 100'000; }));
    ASSERT_GT(first.frame_count(), 0U);
    last_seq = first.frames().back().sample_seq;
    EXPECT_LE(last_seq, 100U) << "frames sent after the unplug at 1.0 s";
  }
  Host second;
  ASSERT_TRUE(second.connect(sock));  // the board listens again after 0.5 s of hub time
  EXPECT_TRUE(answers_get_device_info(second));
  ASSERT_TRUE(second.read_until([&](const Received&) { return second.frame_count() >= 20; }));
  // Still streaming, and the hub's clock ran on through the unplug: 0.5 s of samples were never sent.
  EXPECT_GE(second.frames().front().sample_seq, last_seq + 50);
  EXPECT_EQ(second.decode_errors, 0U);
  EXPECT_EQ(board->stop(), 0);
}

TEST_F(SimBoard, CanBusOffLosesItsWindowAndTheLinkRecovers) {
  const std::string sock = path("busoff.can.sock");
  auto board = start({"--can-socket", sock, "--fault", "bus-off=1:0.5"});
  Host host(Host::Can{1, false});
  ASSERT_TRUE(host.connect(sock));
  expect_stream_started(host);
  ASSERT_TRUE(host.read_until([&](const Received&) { return host.frame_count() >= 300; }));
  // The samples of [1.0, 1.5) s went nowhere (at most one packet more, cut mid-way when the bus went off).
  EXPECT_GE(host.samples_missing(), 50U);
  EXPECT_LE(host.samples_missing(), 52U);
  EXPECT_GE(host.frames().back().sample_seq, 300U) << "the stream resumed after the bus-off";
  EXPECT_TRUE(answers_get_device_info(host));
  EXPECT_EQ(board->stop(), 0);
}

TEST_F(SimBoard, SlowHostThrottlesTheStreamAndCommandsStillGetThrough) {
  const std::string sock = path("slow.can.sock");
  // Classic CAN: a SampleFrame is many frames, so 600 frames/s carries only part of the 100 Hz stream.
  auto board = start({"--can-socket", sock, "--fault", "slow-host=600"});
  Host host(Host::Can{1, false});
  ASSERT_TRUE(host.connect(sock));
  expect_stream_started(host);
  ASSERT_TRUE(host.read_until([&](const Received&) { return host.frame_count() >= 100; }));
  EXPECT_GT(host.samples_missing(), 0U);
  const auto frames = host.frames();
  for (std::size_t i = 1; i < frames.size(); ++i) {
    ASSERT_GT(frames[i].sample_seq, frames[i - 1].sample_seq);
  }
  EXPECT_TRUE(answers_get_device_info(host));
  EXPECT_EQ(board->stop(), 0);
}

TEST(SimBoardOptions, BadFaultSpecIsRefusedNamingTheItem) {
  const std::string out = "/tmp/legcal-fault-spec-test.txt";
  const std::string cmd = std::string(LEGCAL_HUB_SIM_EXE) + " --fault drop=0.01,reorder=2 >" + out + " 2>&1";
  const int status = std::system(cmd.c_str());
  EXPECT_NE(status, 0);
  std::ifstream f(out);
  const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("'reorder=2'"), std::string::npos) << text;
  std::remove(out.c_str());
}

}  // namespace
}  // namespace legcal
