// The JSON forms of what a session reports (the control API's status, show and operation answers and the state
// file): a record, the device, the excitation meter, the link's counters, the clock alignment.
#pragma once

#include <nlohmann/json.hpp>

#include "legcal/link/link.hpp"
#include "legcal/proto/messages.hpp"
#include "legcal/session/clock_sync.hpp"
#include "legcal/session/excitation.hpp"

namespace legcal::session {

/// Generation, source, method, status, the lever arms with their 1-sigma (null where unobservable), the axes and
/// record_hex.
[[nodiscard]] nlohmann::ordered_json record_to_json(const proto::LeverArms& r);
[[nodiscard]] nlohmann::ordered_json device_info_to_json(const proto::DeviceInfo& d);
/// The meter's report per joint, with the target each joint must reach.
[[nodiscard]] nlohmann::ordered_json excitation_to_json(const ExcitationReport& x, double target);
[[nodiscard]] nlohmann::ordered_json link_stats_to_json(const link::LinkStats& s);
[[nodiscard]] nlohmann::ordered_json time_sync_to_json(const ClockSync& c);

}  // namespace legcal::session
