// SocketCAN raw-socket helpers shared by the link and the bus scanner.
#pragma once

#include <cstdint>
#include <string>

#include "legcal/link/local_socket.hpp"
#include "legcal/proto/can.hpp"

namespace legcal::link {

/// A CAN_RAW socket on ifname receiving standard hub -> host frames of node_id (0 = every node).
[[nodiscard]] Expected<Fd, LinkFailure> open_can_socket(const std::string& ifname, bool fd_frames,
                                                        std::uint8_t node_id);
[[nodiscard]] Expected<void, LinkFailure> can_socket_write(const Fd& s, const proto::CanFrame& f);
/// kernel_dropped (optional): the socket's count of frames the kernel dropped because its receive queue was full
/// (SO_RXQ_OVFL, cumulative), updated from each frame read.
[[nodiscard]] Expected<bool, LinkFailure> can_socket_read(const Fd& s, proto::CanFrame* f, int timeout_ms,
                                                          std::uint32_t* kernel_dropped = nullptr);

}  // namespace legcal::link
