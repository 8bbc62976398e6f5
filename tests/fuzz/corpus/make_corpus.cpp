/* SPDX-License-Identifier: MIT */
/* Writes the fuzz_decode and fuzz_shape_model_object seed corpora; run once by hand, not part of the build (after a build in build/):
 *   g++ -std=c++20 -I protocol/include -I common/include tests/fuzz/corpus/make_corpus.cpp \
 *       build/protocol/libfacewire_protocol.a -o /tmp/make_corpus && \
 *       /tmp/make_corpus tests/fuzz/corpus/fuzz_decode tests/fuzz/corpus/fuzz_shape_model_object
 */
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "facewire/protocol/datagram.h"
#include "facewire/protocol/keyframe_encoder.h"
#include "facewire/protocol/shape_model_object.h"
#include "facewire/protocol/texture_fragmenter.h"

#include "../../unit/protocol/synthetic_face.h"

using namespace facewire::protocol;

namespace {

void write(const std::string &dir, const std::string &name, const std::vector<uint8_t> &bytes)
{
	const std::string path = dir + "/" + name;
	FILE *f = std::fopen(path.c_str(), "wb");
	if (!f || std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size()) {
		std::fprintf(stderr, "cannot write %s\n", path.c_str());
		return;
	}
	std::fclose(f);
}

void appendChunk(std::vector<uint8_t> &stream, const std::vector<uint8_t> &d)
{
	stream.push_back(static_cast<uint8_t>(d.size() >> 8));
	stream.push_back(static_cast<uint8_t>(d.size()));
	stream.insert(stream.end(), d.begin(), d.end());
}

/*
 * Version 2 (docs/protocol.md section 11): each message type in each header
 * form, with and without the CRC trailer (SESSION only long), so the fuzzer
 * starts from the short header and the range-coded KEYFRAME; and a stream as
 * a v2 sender sends it (long SESSION, short data, long BYE, no CRC).
 */
void writeV2(const std::string &dir, const std::vector<uint8_t> &texture,
	     const std::vector<KeyframeRecord> &seq)
{
	struct Form {
		const char *name;
		uint8_t flags;
	};
	const Form forms[] = {
		{ "short", 0 },
		{ "short_crc", kFlagCrc },
		{ "long", kFlagLong },
		{ "long_crc", kFlagLong | kFlagCrc },
	};
	DatagramHeader h{ kFlagLong, 0x5eed0002, 0xfffe, kVersion2 };

	auto frag = TextureFragmenter::create(texture, TextureCodec::Jpeg, 40);
	SessionParams s;
	s.width = 512;
	s.height = 512;
	s.frameRateNum = 25;
	frag->describe(s);
	s.maxDelayMs = 100;
	s.residualBound = 1536;
	s.modelId = 1;
	s.modelSize = 100;
	s.modelFragments = 3;
	s.modelCrc = 0x12345678;
	/* A cropped texture of two layers, the first of another codec (docs/protocol.md 11.16). */
	s.cropX = 64;
	s.cropY = 32;
	s.cropWidth = 384;
	s.cropHeight = 448;
	s.textureLayers = 2;
	s.coarseCodec = static_cast<uint8_t>(TextureCodec::Webp);
	s.layerEnd[0] = 40;
	s.layerCrc[0] = 0xabcdef01;

	KeyframeEncoder enc({ 70, 0, 2 });
	std::vector<KeyframeMessage> keyframes;
	for (const KeyframeRecord &r : seq)
		keyframes.push_back(*enc.encode(r));
	/* Tree-predicted records (flag bit 3, docs/protocol.md 11.17). */
	KeyframeEncoder treeEnc({ 70, 0, 2, PointPrediction::Tree });
	std::vector<KeyframeMessage> treeKeyframes;
	for (const KeyframeRecord &r : seq)
		treeKeyframes.push_back(*treeEnc.encode(r));

	Heartbeat hb;
	hb.role = PeerRole::Receiver;
	hb.state = kStateHasSession;
	hb.fragmentsHeld = 2;
	hb.echoSequence = 0xffff;
	hb.datagrams = 4;
	hb.challenge = 0x0102030405060708ull;

	const std::pair<const char *, Message> messages[] = {
		{ "session", s },
		{ "fragment", frag->fragment(1) },
		{ "keyframe_intra", keyframes[0] },
		{ "keyframe_predictive_r2", keyframes[2] },
		{ "keyframe_tree_r2", treeKeyframes[2] },
		{ "bye", Bye{ seq.back().frame, ByeReason::Normal } },
		{ "nack", Nack{ 3, { { 0, 1 }, { 2, 1 } } } },
		{ "heartbeat", hb },
		{ "request", Request{ kRequestSession | kRequestIntra } },
	};
	for (const auto &[name, message] : messages) {
		for (const Form &f : forms) {
			h.flags = f.flags;
			auto d = encodeDatagram(h, message);
			if (!d)
				continue;	/* SESSION goes long only */
			write(dir, std::string("v2_") + name + "_" + f.name, *d);
		}
	}

	/* The sequence crosses 2^16 within the stream, so the short form's low bits wrap. */
	std::vector<uint8_t> stream;
	h.flags = kFlagLong;
	appendChunk(stream, *encodeDatagram(h, s));
	h.sequence++;
	h.flags = 0;
	for (const auto &d : frag->datagrams(h)) {
		appendChunk(stream, d);
		h.sequence++;
	}
	for (std::size_t i = 0; i < 2; i++) {
		appendChunk(stream, *encodeDatagram(h, keyframes[i]));
		h.sequence++;
	}
	h.flags = kFlagLong;
	appendChunk(stream, *encodeDatagram(h, Bye{ seq.back().frame, ByeReason::Normal }));
	write(dir, "v2_stream_session_texture_keyframes_bye", stream);
}

/*
 * The shape model's forms (docs/protocol.md 11.5, 11.10-11.11): MODEL
 * records coded with fuzz_decode's fixed directory (a three-mode model at
 * tag 1, flat priors), alone and after a POINTS record; a SHAPE_MODEL
 * fragment; the three NACK objects; the model bits of HEARTBEAT and REQUEST.
 */
void writeV2Model(const std::string &dir, const std::vector<KeyframeRecord> &seq)
{
	ModelDirectory models;
	ModelRecordPriors flat;
	flat.coefficients.resize(3);
	models.byTag[1] = flat;
	DatagramHeader h{ 0, 0x5eed0002, 0x10005, kVersion2 };

	CodedKeyframe p;
	p.frame = seq[1].frame;
	p.coding = KeyframeCoding::ModelPredictive;
	p.reference = seq[0].frame;
	p.modelTag = 1;
	p.model.pose = { 3, -1, 0, 2 };
	p.model.coefficients = { 1, 0, -4 };
	p.model.residual = { { 3, 1, -2 }, { 40, 0, 5 } };
	CodedKeyframe i = p;
	i.frame = seq[0].frame;
	i.coding = KeyframeCoding::ModelIntra;
	i.reference = 0;
	i.model.pose = { 1024, 10, -500, 300 };
	i.model.residual.clear();
	KeyframeEncoder enc({ 70, 0, 2 });
	const KeyframeMessage first = *enc.encode(seq[0]);
	const KeyframeMessage model{ 70, { p, i } };
	const KeyframeMessage mixed{ 70, { p, first.records[0] } };

	Heartbeat hb;
	hb.role = PeerRole::Receiver;
	hb.state = kStateHasSession | kStateTextureComplete | kStateHasModel;
	hb.fragmentsHeld = 3;
	hb.echoSequence = 0x10004;
	hb.datagrams = 9;

	const std::pair<const char *, Message> messages[] = {
		{ "keyframe_model", model },
		{ "keyframe_points_model", mixed },
		{ "shape_model", ShapeModelFragment{ 1, 1, 3, { 0x01, 0x46, 0x03, 0x0a, 0x01, 0x00 } } },
		{ "nack_texture", Nack{ 3, { { 0, 1 }, { 2, 1 } }, kNackTexture } },
		{ "nack_model", Nack{ 3, { { 1, 2 } }, kNackModel } },
		{ "nack_sequence", Nack{ 0x0005, { { 0, 1 }, { 3, 4 } }, kNackSequence } },
		{ "heartbeat_model", hb },
		{ "request_model", Request{ kRequestModel | kRequestTexture } },
	};
	for (const auto &[name, message] : messages)
		for (uint8_t flags : { uint8_t{ 0 }, kFlagLong }) {
			h.flags = flags;
			auto d = encodeDatagram(h, message, &models);
			if (!d)
				continue;	/* HEARTBEAT goes long only */
			write(dir, std::string("v2_") + name + (flags ? "_long" : "_short"), *d);
		}
}

/* fuzz_shape_model_object's seeds: small objects at the mode bit widths' ends, and one the scheme's size. */
void writeObjects(const std::string &dir)
{
	auto object = [](uint8_t points, std::size_t modes, uint8_t bits) {
		ShapeModelObject o;
		o.pointCount = points;
		o.modeBits = bits;
		const std::size_t n = 2 * std::size_t{ points };
		o.mean.resize(n);
		for (std::size_t i = 0; i < n; i++)
			o.mean[i] = static_cast<int16_t>(i * 37 - 100);
		o.modes.assign(modes, std::vector<int16_t>(n));
		for (std::size_t k = 0; k < modes; k++)
			for (std::size_t i = 0; i < n; i++)
				o.modes[k][i] = static_cast<int16_t>((static_cast<int>((i + k) % 7) - 3) << (16 - bits));
		o.coefficientSteps.assign(modes, 64);
		o.sd.assign(modes, 900);
		o.priors.coefficients.resize(modes);
		return o;
	};
	write(dir, "p1_k1_b8", *encodeShapeModelObject(object(1, 1, 8)));
	write(dir, "p3_k2_b10", *encodeShapeModelObject(object(3, 2, 10)));
	write(dir, "p2_k3_b16", *encodeShapeModelObject(object(2, 3, 16)));
	write(dir, "p70_k4_b10", *encodeShapeModelObject(object(70, 4, 10)));
}

} /* namespace */

int main(int argc, char **argv)
{
	if (argc != 2 && argc != 3) {
		std::fprintf(stderr, "usage: %s DECODE_DIR [OBJECT_DIR]\n", argv[0]);
		return 1;
	}
	const std::string dir = argv[1];
	DatagramHeader h{ 0, 0x5eed0001, 0 };

	std::vector<uint8_t> texture(100);
	for (std::size_t i = 0; i < texture.size(); i++)
		texture[i] = static_cast<uint8_t>(i * 7);
	auto frag = TextureFragmenter::create(texture, TextureCodec::Jpeg, 40);
	SessionParams s;
	s.width = 512;
	s.height = 512;
	s.frameRateNum = 25;
	frag->describe(s);

	std::vector<uint8_t> stream;
	auto session = encodeDatagram(h, s);
	write(dir, "session", *session);
	appendChunk(stream, *session);
	h.sequence++;
	for (const auto &d : frag->datagrams(h)) {
		appendChunk(stream, d);
		h.sequence++;
	}
	write(dir, "fragment", frag->datagrams(h).front());

	const auto seq = testing::syntheticSequence(4);
	KeyframeEncoder enc({ 70, 0, 2 });
	for (std::size_t i = 0; i < seq.size(); i++) {
		auto d = encodeDatagram(h, *enc.encode(seq[i]));
		h.sequence++;
		if (i == 0)
			write(dir, "keyframe_intra", *d);
		if (i == 2)
			write(dir, "keyframe_predictive_r2", *d);
		if (i < 2)
			appendChunk(stream, *d);
	}
	auto bye = encodeDatagram(h, Bye{ seq.back().frame, ByeReason::Normal });
	write(dir, "bye", *bye);
	appendChunk(stream, *bye);
	/* Session, texture, an intra and a predictive keyframe, bye: a few hundred bytes. */
	write(dir, "stream_session_texture_keyframes_bye", stream);

	writeV2(dir, texture, seq);
	writeV2Model(dir, seq);
	if (argc == 3)
		writeObjects(argv[2]);
	return 0;
}
