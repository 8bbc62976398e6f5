/* SPDX-License-Identifier: MIT */
/* QUIC's anti-amplification rule for one remote address: at most 3x what it sent, until it proves itself. */
#pragma once

#include <cstddef>
#include <cstdint>

namespace facewire::protocol {

/*
 * Until an address is validated (it echoed something only a host receiving
 * at that address could know), the bytes sent to it stay within
 * kFactor times the bytes received from it (RFC 9000, section 8). So a
 * forged source address can make us send at most 3 bytes to the victim per
 * byte the attacker sends, and one byte of garbage gets nothing back.
 */
class AmplificationBudget
{
public:
	static constexpr uint64_t kFactor = 3;

	void onReceived(std::size_t bytes) { received_ += bytes; }
	void onSent(std::size_t bytes) { sent_ += bytes; }
	/* Whether a datagram of `bytes` may go now. */
	bool allows(std::size_t bytes) const { return validated_ || sent_ + bytes <= kFactor * received_; }
	void validate() { validated_ = true; }

	bool validated() const { return validated_; }
	uint64_t received() const { return received_; }
	uint64_t sent() const { return sent_; }

private:
	uint64_t received_ = 0;
	uint64_t sent_ = 0;
	bool validated_ = false;
};

} /* namespace facewire::protocol */
