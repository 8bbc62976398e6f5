/* SPDX-License-Identifier: MIT */
/* Writes the fuzz_decode seed corpus; run once by hand, not part of the build:
 *   g++ -std=c++20 -I protocol/include tests/fuzz/corpus/make_corpus.cpp protocol/src/*.cpp \
 *       -o /tmp/make_corpus && /tmp/make_corpus tests/fuzz/corpus/fuzz_decode
 */
#include <cstdio>
#include <string>
#include <vector>

#include "facewire/protocol/datagram.h"
#include "facewire/protocol/keyframe_encoder.h"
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

} /* namespace */

int main(int argc, char **argv)
{
	if (argc != 2) {
		std::fprintf(stderr, "usage: %s DIR\n", argv[0]);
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
	return 0;
}
