/* SPDX-License-Identifier: MIT */
/* libFuzzer target: decodeDatagram on arbitrary bytes (with and without a shape model directory), feeding the receiver-side state. */
#include <cstddef>
#include <cstdint>
#include <span>
#include <variant>

#include "facewire/protocol/datagram.h"
#include "facewire/protocol/keyframe_decoder.h"
#include "facewire/protocol/receiver_session.h"
#include "facewire/protocol/texture_reassembler.h"

using namespace facewire::protocol;

namespace {

ReceiverConfig sessionConfig()
{
	ReceiverConfig c;
	c.limits.maxTextureSize = 64 * 1024;
	c.reorderCapacity = 8;
	return c;
}

/*
 * A fixed directory with a three-mode model at tag 1 (flat priors), so that
 * MODEL records get decoded too; the corpus's MODEL seeds are coded with it
 * (tests/fuzz/corpus/make_corpus.cpp).
 */
const ModelDirectory &fuzzModels()
{
	static const ModelDirectory models = [] {
		ModelDirectory d;
		ModelRecordPriors p;
		p.coefficients.resize(3);
		d.byTag[1] = p;
		return d;
	}();
	return models;
}

struct Receiver {
	KeyframeDecoder keyframes{ kSchemeDlib68Iris2Points, 8 };
	ReceiverSession session{ sessionConfig() };
	/* Small, so the fuzzer reaches TooLarge and completion quickly. */
	TextureReassembler texture{ 64 * 1024 };
};

/* Anything that decodes must survive encode -> decode unchanged (under the same directory). */
void checkRoundTrip(const Datagram &d, const ModelDirectory *models)
{
	auto bytes = encodeDatagram(d.header, d.message, models);
	if (!bytes)
		__builtin_trap();
	auto again = decodeDatagram(*bytes, {}, models);
	if (!again || !(again->header == d.header) || !(again->message == d.message))
		__builtin_trap();
}

/*
 * With the directory: what decodes without it decodes the same with it
 * (only MODEL records need it), and a MODEL record decodes only with it.
 */
void checkWithModels(std::span<const uint8_t> bytes, const Result<Datagram, DecodeError> &plain)
{
	auto d = decodeDatagram(bytes, {}, &fuzzModels());
	if (plain && (!d || !(d->message == plain->message)))
		__builtin_trap();
	if (!d)
		return;
	checkRoundTrip(*d, &fuzzModels());
	if (auto *k = std::get_if<KeyframeMessage>(&d->message))
		for (const CodedKeyframe &c : k->records)
			if (isModelCoding(c.coding) && (plain || c.modelTag != 1 || c.model.coefficients.size() != 3))
				__builtin_trap();
}

void feed(Receiver &rx, std::span<const uint8_t> bytes, SessionTime now)
{
	/* The session sees every datagram, valid or not, and must stay within its caps. */
	(void)rx.session.onDatagram(bytes.size() % 3 + 1, bytes, now);
	(void)rx.session.poll(now);
	if (rx.session.heldDatagrams() > 8)
		__builtin_trap();
	auto d = decodeDatagram(bytes);
	checkWithModels(bytes, d);
	if (!d) {
		if (toString(d.error()) == nullptr)
			__builtin_trap();
		return;
	}
	checkRoundTrip(*d, nullptr);
	if (auto *s = std::get_if<SessionParams>(&d->message)) {
		(void)rx.texture.begin(*s);
	} else if (auto *f = std::get_if<TextureFragment>(&d->message)) {
		auto st = rx.texture.add(*f);
		if (st && *st == ReassemblyStatus::Complete && rx.texture.bytes().empty())
			__builtin_trap();
	} else if (auto *k = std::get_if<KeyframeMessage>(&d->message)) {
		auto out = rx.keyframes.decode(*k);
		if (out)
			for (const KeyframeRecord &r : *out)
				if (r.coords.size() != 2 * k->pointCount)
					__builtin_trap();
	}
}

} /* namespace */

/*
 * The whole input is tried as one datagram; then it is read as a stream of
 * [u16 big-endian length][datagram] pieces fed to one receiver in order, so
 * that sessions, fragments and keyframe histories interact.
 */
extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	const std::span<const uint8_t> input(data, size);
	Receiver single;
	feed(single, input, SessionTime{ 0 });

	Receiver stream;
	std::size_t pos = 0;
	while (size - pos >= 2) {
		const std::size_t len = (static_cast<std::size_t>(data[pos]) << 8) | data[pos + 1];
		pos += 2;
		if (len > size - pos)
			break;
		/* 7 ms apart, so reorder holds and request timers expire along the way. */
		feed(stream, input.subspan(pos, len), SessionTime{ static_cast<int64_t>(pos) * 7000 });
		pos += len;
	}
	return 0;
}
