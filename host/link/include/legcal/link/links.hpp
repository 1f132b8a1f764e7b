// The concrete links: HID framing over a report transport (hidapi or the local socket) and CAN segmentation over
// a frame transport (SocketCAN or the local socket).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "legcal/link/link.hpp"
#include "legcal/proto/can.hpp"
#include "legcal/proto/hid.hpp"

namespace legcal::link {

/// Moves whole 64-byte HID reports (byte 0 = report id).
class ReportTransport {
 public:
  virtual ~ReportTransport() = default;
  [[nodiscard]] virtual Expected<void, LinkFailure> open() = 0;
  virtual void close() noexcept = 0;
  [[nodiscard]] virtual bool is_open() const noexcept = 0;
  [[nodiscard]] virtual Expected<void, LinkFailure> write(Span<const std::uint8_t> report) = 0;
  /// One report into buf: its size, or 0 on timeout.
  [[nodiscard]] virtual Expected<std::size_t, LinkFailure> read(Span<std::uint8_t> buf, int timeout_ms) = 0;
  [[nodiscard]] virtual std::string describe() const = 0;
};

/// Moves CAN frames of one hub (its node id) or of a whole bus.
class FrameTransport {
 public:
  virtual ~FrameTransport() = default;
  [[nodiscard]] virtual Expected<void, LinkFailure> open() = 0;
  virtual void close() noexcept = 0;
  [[nodiscard]] virtual bool is_open() const noexcept = 0;
  [[nodiscard]] virtual Expected<void, LinkFailure> write(const proto::CanFrame& f) = 0;
  /// One frame into *f: true, or false on timeout.
  [[nodiscard]] virtual Expected<bool, LinkFailure> read(proto::CanFrame* f, int timeout_ms) = 0;
  /// Frames the kernel dropped before this transport could read them (SocketCAN's receive queue); 0 where unknown.
  [[nodiscard]] virtual std::uint64_t kernel_drops() const noexcept { return 0; }
  [[nodiscard]] virtual std::string describe() const = 0;
};

/// USB-HID mapping (proto/hid.hpp) over any report transport.
class HidLink final : public Link {
 public:
  explicit HidLink(std::unique_ptr<ReportTransport> t) : transport_(std::move(t)) {}
  [[nodiscard]] Expected<void, LinkFailure> open() override;
  void close() noexcept override { transport_->close(); }
  [[nodiscard]] bool is_open() const noexcept override { return transport_->is_open(); }
  [[nodiscard]] Expected<void, LinkFailure> send_packet(Span<const std::uint8_t> packet) override;
  [[nodiscard]] Expected<std::size_t, LinkFailure> poll(std::vector<Packet>* out, int timeout_ms) override;
  [[nodiscard]] LinkStats stats() const override;
  [[nodiscard]] std::string describe() const override { return transport_->describe(); }

 private:
  std::unique_ptr<ReportTransport> transport_;
  proto::HidReportDecoder decoder_{proto::kHidReportIdIn};
  std::uint64_t reports_tx_ = 0;
  std::uint64_t packets_tx_ = 0;
};

struct CanLinkOptions {
  /// The hub's node id; 0 = learn it from the first hub -> host frame (the local transport carries one hub),
  /// sending to every node id until then.
  std::uint8_t node_id = 0;
  proto::CanFormat tx_format = proto::CanFormat::kFd;
};

/// CAN mapping (proto/can.hpp) over any frame transport. Frames of other nodes, and host -> hub frames, are
/// ignored (a bus carries several hubs and maybe other hosts).
class CanLink final : public Link {
 public:
  CanLink(std::unique_ptr<FrameTransport> t, CanLinkOptions options)
      : transport_(std::move(t)), options_(options), node_id_(options.node_id) {}
  [[nodiscard]] Expected<void, LinkFailure> open() override;
  void close() noexcept override { transport_->close(); }
  [[nodiscard]] bool is_open() const noexcept override { return transport_->is_open(); }
  [[nodiscard]] Expected<void, LinkFailure> send_packet(Span<const std::uint8_t> packet) override;
  [[nodiscard]] Expected<std::size_t, LinkFailure> poll(std::vector<Packet>* out, int timeout_ms) override;
  [[nodiscard]] LinkStats stats() const override;
  [[nodiscard]] std::string describe() const override;
  [[nodiscard]] std::uint8_t node_id() const noexcept { return node_id_; }

 private:
  [[nodiscard]] Expected<void, LinkFailure> send_to(Span<const std::uint8_t> packet, std::uint8_t node);
  std::unique_ptr<FrameTransport> transport_;
  CanLinkOptions options_;
  std::uint8_t node_id_ = 0;
  proto::CanReassembler<8> reassembler_{};
  std::uint64_t frames_tx_ = 0;
  std::uint64_t packets_tx_ = 0;
  std::uint64_t other_nodes_ = 0;
};

enum class HidBackend : std::uint8_t { kHidraw, kLibusb };
[[nodiscard]] constexpr const char* to_string(HidBackend b) noexcept {
  return b == HidBackend::kHidraw ? "hidraw" : "libusb";
}

/// Local transport, HID flavour: socket_path is a *.hid.sock.
[[nodiscard]] std::unique_ptr<Link> make_sim_hid_link(const std::string& socket_path);
/// Local transport, CAN flavour: socket_path is a *.can.sock (one hub; its node id is learnt).
[[nodiscard]] std::unique_ptr<Link> make_sim_can_link(const std::string& socket_path, proto::CanFormat tx_format);
/// hidapi device path (from enumerate_hid) on the chosen backend.
[[nodiscard]] std::unique_ptr<Link> make_hidapi_link(HidBackend backend, const std::string& path);
/// SocketCAN raw socket on ifname, kernel-filtered to one hub's node id; CAN FD frames enabled when fd.
[[nodiscard]] std::unique_ptr<Link> make_socketcan_link(const std::string& ifname, std::uint8_t node_id, bool fd);

}  // namespace legcal::link
