// The sim board's "wires": an AF_UNIX SOCK_SEQPACKET socket that a host process (legcald, a test) connects to.
// One datagram is one HID report (64 bytes, report id first) or one CAN frame (id lo, id hi, flags bit 0 = FD,
// len, data). The hub side listens and takes one host at a time; a new connection replaces a dead one, like a
// cable being replugged. Non-blocking throughout: a full socket buffer is kBusy, as a full USB IN endpoint is.
// The owner of the server (the board's main loop) calls poll_accept(), not the endpoints: a new host is a replug,
// after which the board restarts its link (a USB bus reset restarts the device's stack), and it can only do that
// if it is the one that sees the new connection arrive.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "legcal/hal/can_port.hpp"
#include "legcal/hal/hid_endpoint.hpp"
#include "legcal/proto/can_datagram.hpp"
#include "legcal/util/span.hpp"

namespace legcal::hal::sim {

/// Listening socket plus at most one connected peer.
class SeqpacketServer {
 public:
  SeqpacketServer() noexcept = default;
  SeqpacketServer(const SeqpacketServer&) = delete;
  SeqpacketServer& operator=(const SeqpacketServer&) = delete;
  ~SeqpacketServer();

  /// Creates the socket file at path (replacing a stale one). Mode 0660.
  [[nodiscard]] Result<void> listen(const std::string& path) noexcept;
  /// Accepts a waiting connection (replacing the current peer); call often. Returns true when a peer is connected.
  bool poll_accept() noexcept;
  /// Connections accepted so far: it changes when a new host has arrived.
  [[nodiscard]] std::uint32_t connections() const noexcept { return connections_; }
  [[nodiscard]] bool connected() const noexcept { return peer_ >= 0; }
  [[nodiscard]] Result<void> send(const std::uint8_t* data, std::size_t size) noexcept;
  /// Returns the datagram's size, 0 when none is waiting.
  [[nodiscard]] Result<std::size_t> receive(std::uint8_t* out, std::size_t capacity) noexcept;
  void drop_peer() noexcept;
  /// Unplugs: drops the peer, closes the listening socket and removes its file, so a host sees the device gone
  /// (connect fails with ENOENT) until listen(path()) again.
  void unlisten() noexcept;
  [[nodiscard]] bool listening() const noexcept { return listen_fd_ >= 0; }
  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  [[nodiscard]] int listen_fd() const noexcept { return listen_fd_; }
  [[nodiscard]] int peer_fd() const noexcept { return peer_; }

 private:
  int listen_fd_ = -1;
  int peer_ = -1;
  std::uint32_t connections_ = 0;
  std::string path_;
};

class SocketHidEndpoint final : public HidEndpoint {
 public:
  explicit SocketHidEndpoint(SeqpacketServer& server) noexcept : server_(server) {}
  [[nodiscard]] Result<void> send_report(Span<const std::uint8_t> report) noexcept override;
  [[nodiscard]] Result<std::size_t> receive_report(Span<std::uint8_t> out) noexcept override;
  [[nodiscard]] bool connected() const noexcept override { return server_.connected(); }

 private:
  SeqpacketServer& server_;
};

class SocketCanPort final : public CanPort {
 public:
  SocketCanPort(SeqpacketServer& server, bool fd) noexcept : server_(server), fd_(fd) {}
  [[nodiscard]] Result<void> send(const proto::CanFrame& frame) noexcept override;
  [[nodiscard]] Result<bool> receive(proto::CanFrame* out) noexcept override;
  [[nodiscard]] bool fd_capable() const noexcept override { return fd_; }

 private:
  SeqpacketServer& server_;
  bool fd_;
};

/// The CAN datagram of the local transport (legcal/proto/can_datagram.hpp, shared with the host's link), on raw
/// buffers: out holds at least kCanDatagramHeader + proto::kCanFdMax bytes.
using proto::kCanDatagramHeader;
[[nodiscard]] inline std::size_t encode_can_datagram(const proto::CanFrame& f, std::uint8_t* out) noexcept {
  return proto::encode_can_datagram(f, Span<std::uint8_t>(out, proto::kMaxCanDatagram));
}
[[nodiscard]] inline bool decode_can_datagram(const std::uint8_t* in, std::size_t size, proto::CanFrame* f) noexcept {
  return proto::decode_can_datagram(Span<const std::uint8_t>(in, size), f);
}

}  // namespace legcal::hal::sim
