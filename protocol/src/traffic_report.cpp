/* SPDX-License-Identifier: MIT */
/* Per-type traffic as JSON and as kbit/s between snapshots. */
#include "facewire/protocol/traffic_report.h"

#include <algorithm>
#include <iterator>
#include <utility>
#include <vector>

#include <fmt/format.h>

namespace facewire::protocol {

const char *messageTypeName(uint8_t type)
{
	static const char *names[] = { "malformed", "session", "base_texture", "keyframe",
				       "bye", "nack", "heartbeat", "request", "shape_model" };
	static_assert(std::size(names) == kMaxMessageType + 1);
	return type < std::size(names) ? names[type] : "malformed";
}

nlohmann::json trafficJson(const TrafficCounters &counters)
{
	nlohmann::json j = nlohmann::json::object();
	for (uint8_t t = 0; t <= kMaxMessageType; ++t) {
		const TypeCounters &c = counters.byType[t];
		if (c.datagrams)
			j[messageTypeName(t)] = { { "datagrams", c.datagrams }, { "bytes", c.bytes },
						  { "wire_bytes", c.wireBytes } };
	}
	const TypeCounters total = counters.total();
	j["total"] = { { "datagrams", total.datagrams }, { "bytes", total.bytes }, { "wire_bytes", total.wireBytes } };
	return j;
}

std::string formatTrafficRates(const TrafficCounters &now, const TrafficCounters &before, double seconds)
{
	if (seconds <= 0)
		return "0.0 kbit/s";
	auto kbps = [seconds](uint64_t bytes) { return static_cast<double>(bytes) * 8.0 / 1000.0 / seconds; };
	std::vector<std::pair<double, uint8_t>> rates;
	for (uint8_t t = 0; t <= kMaxMessageType; ++t) {
		const uint64_t d = now.byType[t].wireBytes - before.byType[t].wireBytes;
		if (d)
			rates.emplace_back(kbps(d), t);
	}
	std::sort(rates.begin(), rates.end(), [](const auto &a, const auto &b) { return a.first > b.first; });
	std::string parts;
	for (const auto &[rate, type] : rates)
		parts += fmt::format("{}{} {:.1f}", parts.empty() ? "" : ", ", messageTypeName(type), rate);
	const double total = kbps(now.total().wireBytes - before.total().wireBytes);
	return parts.empty() ? fmt::format("{:.1f} kbit/s", total) : fmt::format("{:.1f} kbit/s ({})", total, parts);
}

} /* namespace facewire::protocol */
