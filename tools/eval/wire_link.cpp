/* SPDX-License-Identifier: MIT */
/* The eval's link: sender-side encoders, real datagram bytes, receiver-side decoders. */
#include "wire_link.h"


#include <fmt/format.h>

#include "facewire/common/image_header.h"
#include "facewire/common/quantization.h"
#include "facewire/sender/texture_encoder.h"
#include "facewire/protocol/datagram.h"
#include "facewire/protocol/keyframe_decoder.h"
#include "facewire/protocol/keyframe_encoder.h"
#include "facewire/protocol/texture_fragmenter.h"
#include "facewire/protocol/texture_reassembler.h"

namespace facewire::tools {

common::Result<WireResult, std::string> transmit(const WireSetup &setup, std::span<const uint8_t> texture,
						 const std::vector<sender::Keyframe> &keyframes)
{
	WireResult out;
	/* Wire v2 as the daemons send it once a session is established: short where allowed, no CRC. */
	protocol::DatagramHeader header;
	header.session = 0x46570001; /* any value: the eval runs one session */
	header.sequence = 1;
	header.version = protocol::kVersion2;

	/* Sender side: SESSION names the texture's own format, as the daemon's does. */
	const auto image = common::peekImageHeader(texture);
	const protocol::TextureCodec codec = image ? sender::wireCodec(image->codec) : protocol::TextureCodec::Jpeg;
	auto fragmenter = protocol::TextureFragmenter::create(std::vector<uint8_t>(texture.begin(), texture.end()), codec);
	if (!fragmenter)
		return common::unexpected(fmt::format("texture: {}", protocol::toString(fragmenter.error())));

	protocol::SessionParams session = setup.session;
	fragmenter->describe(session);

	std::vector<std::pair<protocol::MessageType, std::vector<uint8_t>>> wire;
	auto send = [&](const protocol::Message &m) -> std::string {
		header.flags = protocol::shortFormAllowed(protocol::messageType(m)) ? 0 : protocol::kFlagLong;
		auto bytes = protocol::encodeDatagram(header, m);
		if (!bytes)
			return protocol::toString(bytes.error());
		++header.sequence;
		wire.emplace_back(protocol::messageType(m), std::move(*bytes));
		return {};
	};

	if (auto err = send(session); !err.empty())
		return common::unexpected("SESSION: " + err);
	for (uint16_t i = 0; i < fragmenter->fragmentCount(); ++i)
		if (auto err = send(fragmenter->fragment(i)); !err.empty())
			return common::unexpected("BASE_TEXTURE: " + err);

	protocol::KeyframeEncoderConfig coding;
	coding.prediction = setup.prediction;
	protocol::KeyframeEncoder encoder(coding);
	for (const auto &k : keyframes) {
		protocol::KeyframeRecord record;
		record.frame = static_cast<uint32_t>(k.frame);
		auto q = common::quantiseWithin(k.points, setup.quantStep, setup.coordTolerance);
		record.coords = std::move(q.coords);
		if (setup.coordTolerance > 0.0f) {
			record.low = std::move(q.low);
			record.high = std::move(q.high);
		}
		auto msg = encoder.encode(record);
		if (!msg)
			return common::unexpected(fmt::format("KEYFRAME {}: {}", k.frame, protocol::toString(msg.error())));
		if (auto err = send(*msg); !err.empty())
			return common::unexpected("KEYFRAME: " + err);
	}
	protocol::Bye bye;
	bye.lastFrame = keyframes.empty() ? 0 : static_cast<uint32_t>(keyframes.back().frame);
	if (auto err = send(bye); !err.empty())
		return common::unexpected("BYE: " + err);

	/* Receiver side: only the bytes cross. */
	protocol::TextureReassembler reassembler;
	protocol::KeyframeDecoder decoder;
	bool sessionSeen = false, byeSeen = false;
	for (const auto &[type, bytes] : wire) {
		auto dg = protocol::decodeDatagram(bytes);
		if (!dg)
			return common::unexpected(fmt::format("receiver: {}", protocol::toString(dg.error())));
		switch (type) {
		case protocol::MessageType::Session: {
			out.stats.sessionBytes += bytes.size();
			++out.stats.sessionDatagrams;
			const auto &s = std::get<protocol::SessionParams>(dg->message);
			if (!(s == session))
				return common::unexpected(std::string("receiver: SESSION differs from what was sent"));
			if (auto r = reassembler.begin(s); !r)
				return common::unexpected(fmt::format("receiver: {}", protocol::toString(r.error())));
			sessionSeen = true;
			break;
		}
		case protocol::MessageType::BaseTexture: {
			out.stats.textureBytes += bytes.size();
			++out.stats.textureDatagrams;
			if (auto r = reassembler.add(std::get<protocol::TextureFragment>(dg->message)); !r)
				return common::unexpected(fmt::format("receiver: texture: {}", protocol::toString(r.error())));
			break;
		}
		case protocol::MessageType::Keyframe: {
			out.stats.keyframeBytes += bytes.size();
			++out.stats.keyframeDatagrams;
			out.keyframeDatagrams.push_back(bytes);
			auto records = decoder.decode(std::get<protocol::KeyframeMessage>(dg->message));
			if (!records)
				return common::unexpected(fmt::format("receiver: keyframe: {}", protocol::toString(records.error())));
			for (auto &r : *records)
				out.keyframes.push_back({ static_cast<int64_t>(r.frame), std::move(r.coords) });
			break;
		}
		case protocol::MessageType::Bye:
			out.stats.byeBytes += bytes.size();
			++out.stats.byeDatagrams;
			byeSeen = true;
			break;
		default:
			return common::unexpected(std::string("receiver: unexpected message type"));
		}
	}
	if (!sessionSeen || !byeSeen || !reassembler.complete())
		return common::unexpected(std::string("receiver: session incomplete"));
	out.texture.assign(reassembler.bytes().begin(), reassembler.bytes().end());
	if (out.keyframes.size() != keyframes.size())
		return common::unexpected(fmt::format("receiver: {} of {} keyframes decoded", out.keyframes.size(),
						      keyframes.size()));
	return out;
}

} /* namespace facewire::tools */
