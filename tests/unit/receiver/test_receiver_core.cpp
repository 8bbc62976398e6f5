/* SPDX-License-Identifier: MIT */
/* ReceiverCore against a real SenderSession, in one process: sinks kept, bombs refused, bursts bounded. */
#include <gtest/gtest.h>

#include <algorithm>
#include <array>

#include <opencv2/imgcodecs.hpp>

#include "facewire/common/image_codec.h"
#include "facewire/common/quantization.h"
#include "facewire/protocol/crc32c.h"
#include "facewire/protocol/keyframe_coding.h"
#include "facewire/protocol/sender_session.h"
#include "facewire/receiver/receiver_core.h"
#include "face_fixtures.h"

using namespace facewire;
using namespace std::chrono_literals;
namespace proto = facewire::protocol;
using receiver::CoreClock;

namespace {

constexpr proto::PeerId kSender = 2, kAttacker = 66, kReceiver = 1;
const CoreClock::time_point t0{ std::chrono::seconds(5000) };

/* What the core did to its sink: every open, close and frame. */
class CountingSink : public receiver::FrameSink
{
public:
	struct Log {
		std::vector<cv::Size> opens;
		int closes = 0;
		std::vector<cv::Size> frames;
	};
	explicit CountingSink(Log &log) : log_(log) {}
	std::string open(cv::Size size, double) override
	{
		log_.opens.push_back(size);
		return {};
	}
	bool write(const cv::Mat &bgr, int64_t) override
	{
		log_.frames.push_back(bgr.size());
		return true;
	}
	void close() override { log_.closes++; }
	std::string describe() const override { return "counting"; }

private:
	Log &log_;
};

std::vector<uint8_t> jpeg(cv::Size size)
{
	std::vector<uint8_t> bytes;
	cv::imencode(".jpg", test::syntheticTexture(size), bytes);
	return bytes;
}

std::vector<uint8_t> encoded(cv::Size size, common::ImageCodec codec)
{
	common::ImageEncodeOptions o;
	o.codec = codec;
	o.quality = 60;
	o.avifSpeed = 10;
	auto r = common::encodeImage(test::syntheticTexture(size), o);
	EXPECT_TRUE(r.ok());
	return r ? *r : std::vector<uint8_t>{};
}

proto::SessionParams params(uint16_t w, uint16_t h, proto::TextureCodec codec = proto::TextureCodec::Jpeg)
{
	proto::SessionParams p;
	p.width = w;
	p.height = h;
	p.frameRateNum = 30;
	p.frameRateDen = 1;
	p.textureCodec = codec;
	return p;
}

/* A sender streaming the clip face, nodding, and a core receiving it over a 1 ms link. */
struct Pair {
	explicit Pair(std::vector<uint8_t> texture, uint32_t id = 0x5e55, cv::Size size = { 512, 512 },
		      proto::TextureCodec codec = proto::TextureCodec::Jpeg, bool exitAfterBye = false, bool returnPath = true)
		: sender(senderConfig(id))
	{
		receiver::ReceiverCoreConfig cc;
		cc.session.challengeKey = proto::TokenKey{ 3 };
		cc.exitAfterBye = exitAfterBye;
		cc.session.returnPath = returnPath;
		std::vector<std::unique_ptr<receiver::FrameSink>> sinks;
		sinks.push_back(std::make_unique<CountingSink>(log));
		core = std::make_unique<receiver::ReceiverCore>(cc, std::move(sinks), t0);
		EXPECT_TRUE(sender.start(params(static_cast<uint16_t>(size.width), static_cast<uint16_t>(size.height), codec),
					 std::move(texture), 0us).ok());
	}

	static proto::SenderConfig senderConfig(uint32_t id)
	{
		proto::SenderConfig c;
		c.sessionId = id;
		c.initialSequence = 0x12345678;
		c.textureRepeat = 0s;
		return c;
	}

	void apply(const receiver::CoreStep &step, proto::SessionTime now)
	{
		for (const auto &o : step.send) {
			ASSERT_TRUE(o.to.has_value());
			if (*o.to == kSender && senderOn)
				sender.onDatagram(kReceiver, o.bytes, now);
			else
				toOthers += o.bytes.size();
		}
	}

	void run(proto::SessionTime from, proto::SessionTime to)
	{
		for (proto::SessionTime t = from; t < to; t += 1ms) {
			if (senderOn && sender.running() && t.count() % 100000 == 0) {
				common::FeatureVector fv = test::clipFace();
				for (auto &p : fv)
					p.y += static_cast<float>(3.0 * std::sin(static_cast<double>(frame) / 10.0));
				EXPECT_TRUE(sender.pushKeyframe({ frame, common::quantise(fv, 0.5f) }, t).ok());
				frame += 3;
			}
			if (senderOn)
				for (auto &o : sender.poll(t))
					deliver(o.bytes, t);
			const std::size_t before = log.frames.size();
			apply(core->tick(t0 + t), t);
			maxPerTick = std::max(maxPerTick, log.frames.size() - before);
		}
	}

	/* To the core, or held back when it is a BASE_TEXTURE and holdTexture says so. */
	void deliver(const std::vector<uint8_t> &bytes, proto::SessionTime t)
	{
		if (holdTexture) {
			auto d = proto::decodeDatagram(bytes);
			if (d && std::holds_alternative<proto::TextureFragment>(d->message)) {
				held.push_back(bytes);
				return;
			}
		}
		const auto step = core->onDatagram(kSender, bytes, t0 + t);
		finished = finished || step.finished;
		apply(step, t);
	}

	CountingSink::Log log;
	bool holdTexture = false, finished = false;
	std::vector<std::vector<uint8_t>> held;
	proto::SenderSession sender;
	std::unique_ptr<receiver::ReceiverCore> core;
	bool senderOn = true;
	uint32_t frame = 0;
	uint64_t toOthers = 0;
	std::size_t maxPerTick = 0;
};

std::vector<uint8_t> datagram(uint32_t session, uint32_t sequence, const proto::Message &m)
{
	auto d = proto::encodeDatagram({ 0, session, sequence }, m);
	EXPECT_TRUE(d.ok());
	return d ? *d : std::vector<uint8_t>{};
}

} /* namespace */

TEST(ReceiverCore, RendersTheStreamAndAForgedSessionChangesNothing)
{
	Pair p(jpeg({ 512, 512 }));
	p.run(0us, 2s);
	const std::size_t rendered = p.log.frames.size();
	EXPECT_GT(rendered, 30u);
	ASSERT_EQ(p.log.opens, std::vector<cv::Size>{ cv::Size(512, 512) });

	/* Issue 8, item 1: a new id and size from another address, then BYEs. */
	proto::SessionParams forged = params(64, 64);
	forged.textureSize = 100;
	forged.fragmentSize = 100;
	forged.fragmentCount = 1;
	for (uint32_t i = 0; i < 20; i++)
		p.apply(p.core->onDatagram(kAttacker, datagram(0xbad, i, proto::Message{ forged }), t0 + 2s), 2s);
	p.apply(p.core->onDatagram(kAttacker, datagram(0xbad, 30, proto::Message{ proto::Bye{} }), t0 + 2s), 2s);
	p.apply(p.core->onDatagram(kAttacker, datagram(0x5e55, 0x12345678 + 900, proto::Message{ proto::Bye{} }), t0 + 2s), 2s);
	p.run(2s, 4s);
	EXPECT_EQ(p.log.opens, std::vector<cv::Size>{ cv::Size(512, 512) });
	EXPECT_EQ(p.log.closes, 0);
	EXPECT_GE(p.log.frames.size(), rendered + 55);
	for (const cv::Size &s : p.log.frames)
		EXPECT_EQ(s, cv::Size(512, 512));
	EXPECT_LE(p.maxPerTick, 16u);
	const auto stats = p.core->statsJson();
	EXPECT_GE(stats["refused"]["wrong_address"].get<int>(), 1);
	EXPECT_EQ(stats["newcomers"]["took_over"].get<int>(), 0);
}

TEST(ReceiverCore, ATakeoverOfAnotherSizeReopensTheSinksNeverClosesThem)
{
	Pair p(jpeg({ 512, 512 }));
	p.run(0us, 1500ms);
	ASSERT_GT(p.log.frames.size(), 10u);
	/* The sender dies; a new one of another size comes from the same address. */
	p.sender = proto::SenderSession(Pair::senderConfig(0x2222));
	ASSERT_TRUE(p.sender.start(params(256, 256), jpeg({ 256, 256 }), 1500ms).ok());
	p.frame = 0;
	p.run(1500ms, 5s);
	EXPECT_EQ(p.log.opens, (std::vector<cv::Size>{ { 512, 512 }, { 256, 256 } }));
	EXPECT_EQ(p.log.closes, 0);
	EXPECT_EQ(p.log.frames.back(), cv::Size(256, 256));
	EXPECT_EQ(p.core->session().sessionId(), 0x2222u);
}

TEST(ReceiverCore, AnImageBombTextureIsRefusedBeforeDecoding)
{
	/* A real 64x64 JPEG whose SOF0 declares 60000 x 60000 (3.6 Gpx, ~10 GB decoded). */
	std::vector<uint8_t> bomb = jpeg({ 64, 64 });
	for (std::size_t i = 0; i + 9 < bomb.size(); i++)
		if (bomb[i] == 0xff && bomb[i + 1] == 0xc0) {
			bomb[i + 5] = bomb[i + 7] = 0xea;
			bomb[i + 6] = bomb[i + 8] = 0x60;
			break;
		}
	Pair p(bomb, 0x5e55, { 64, 64 });
	p.run(0us, 1s);
	EXPECT_EQ(p.core->texturesRefused(), 1u);
	EXPECT_EQ(p.core->statsJson()["frames"]["reconstructed"].get<int>(), 0);
}

TEST(ReceiverCore, AvifAndWebpTexturesRender)
{
	for (const auto &[image, wire] : { std::pair{ common::ImageCodec::Avif, proto::TextureCodec::Avif },
					   std::pair{ common::ImageCodec::WebP, proto::TextureCodec::Webp } }) {
		SCOPED_TRACE(common::toString(image));
		/* A thin link's texture: a quarter of the frame's size, scaled up by the receiver. */
		Pair p(encoded({ 128, 128 }, image), 0x5e55, { 512, 512 }, wire);
		p.run(0us, 1500ms);
		EXPECT_EQ(p.core->texturesRefused(), 0u);
		EXPECT_GT(p.log.frames.size(), 10u);
		ASSERT_FALSE(p.log.opens.empty());
		EXPECT_EQ(p.log.opens.front(), cv::Size(512, 512));
	}
}

TEST(ReceiverCore, ATextureOfAnotherFormatThanItsSessionSaysIsRefused)
{
	/* An AVIF file under a SESSION that says JPEG: refused before any decoder sees it. */
	Pair p(encoded({ 64, 64 }, common::ImageCodec::Avif), 0x5e55, { 64, 64 }, proto::TextureCodec::Jpeg);
	p.run(0us, 1s);
	EXPECT_EQ(p.core->texturesRefused(), 1u);
	EXPECT_EQ(p.core->statsJson()["frames"]["reconstructed"].get<int>(), 0);
}

TEST(ReceiverCore, AnAvifBombIsRefusedBeforeDecoding)
{
	/* A real 64x64 AVIF whose ispe declares 60000 x 60000. */
	std::vector<uint8_t> bomb = encoded({ 64, 64 }, common::ImageCodec::Avif);
	const std::string ispe = "ispe";
	const auto at = std::search(bomb.begin(), bomb.end(), ispe.begin(), ispe.end());
	ASSERT_NE(at, bomb.end());
	/* After the type: version and flags(4), width(4), height(4). */
	for (std::size_t k : { 4u, 8u })
		std::copy_n(std::array<uint8_t, 4>{ 0, 0, 0xea, 0x60 }.begin(), 4, at + 4 + static_cast<std::ptrdiff_t>(k));
	Pair p(bomb, 0x5e55, { 64, 64 }, proto::TextureCodec::Avif);
	p.run(0us, 1s);
	EXPECT_EQ(p.core->texturesRefused(), 1u);
	EXPECT_EQ(p.core->statsJson()["frames"]["reconstructed"].get<int>(), 0);
}

TEST(ReceiverCore, AFrameNumberFarAheadCannotMakeItRenderMillions)
{
	Pair p(jpeg({ 512, 512 }));
	p.run(0us, 1s);
	/* Spoofed from the sender's own address, live id and sequence: the frame window refuses it. */
	proto::KeyframeMessage far{ 70, { proto::codeIntra({ 20'000'000, common::quantise(test::clipFace(), 0.5f) }) } };
	const auto d = datagram(0x5e55, p.sender.stats().sent.total().datagrams + 0x12345678 + 1, proto::Message{ far });
	p.apply(p.core->onDatagram(kSender, d, t0 + 1s), 1s);
	p.run(1s, 2s);
	EXPECT_EQ(p.core->session().stats().framesOutOfWindow, 1u);
	EXPECT_LT(p.log.frames.size(), 100u);
	EXPECT_LE(p.maxPerTick, 16u);
}

TEST(ReceiverCore, AByeDrainsABacklogTickByTickThenFinishes)
{
	Pair p(jpeg({ 512, 512 }), 0x5e55, { 512, 512 }, proto::TextureCodec::Jpeg, true);
	/* The texture is late (a thin link): 3 s of frames wait for it, then the BYE comes right behind it. */
	p.holdTexture = true;
	p.run(0us, 3s);
	ASSERT_FALSE(p.held.empty());
	EXPECT_TRUE(p.log.frames.empty());
	const uint32_t last = p.frame - 3;
	p.holdTexture = false;
	for (const auto &d : p.held)
		p.deliver(d, 3s);
	for (const auto &o : p.sender.stop(3s))
		p.deliver(o.bytes, 3s);
	/* Never more than a tick's share at once; done only once every frame to the BYE's is out. */
	int ticks = 0;
	for (auto t = 3s + 1ms; !p.finished && ticks < 1000; t += 1ms, ticks++) {
		EXPECT_EQ(p.core->nextWakeup(t0 + t), t0 + t);
		const std::size_t before = p.log.frames.size();
		const auto step = p.core->tick(t0 + t);
		EXPECT_LE(p.log.frames.size() - before, 16u);
		p.finished = step.finished;
	}
	EXPECT_TRUE(p.finished);
	EXPECT_GT(ticks, 1);
	EXPECT_EQ(p.log.frames.size(), last + 1u);
	EXPECT_EQ(p.log.closes, 1);
	EXPECT_EQ(p.core->statsJson()["frames"]["without_texture"].get<int>(), 0);
}

/* Found in review: a newcomer proven by the time the BYE came took over in the same call, and the backlog went. */
TEST(ReceiverCore, ATakeoverAtTheByeCannotThrowTheDrainAway)
{
	for (const bool returnPath : { true, false }) {
		Pair p(jpeg({ 512, 512 }), 0x5e55, { 512, 512 }, proto::TextureCodec::Jpeg, true, returnPath);
		p.holdTexture = true;
		p.run(0us, 3s);
		ASSERT_FALSE(p.held.empty());
		const uint32_t last = p.frame - 3;
		/* Another host says hello from its own address and answers our challenge, then sends a SESSION. */
		uint32_t seq = 100;
		auto hello = [&](proto::SessionTime t) {
			proto::Heartbeat h;
			h.role = proto::PeerRole::Sender;
			h.challenge = 0x77;
			auto step = p.core->onDatagram(kAttacker, datagram(0xbad, seq++, proto::Message{ h }), t0 + t);
			for (const auto &o : step.send)
				if (o.to && *o.to == kAttacker)
					if (auto d = proto::decodeDatagram(o.bytes))
						if (auto *r = std::get_if<proto::Heartbeat>(&d->message); r && r->challenge) {
							proto::Heartbeat e;
							e.role = proto::PeerRole::Sender;
							e.response = r->challenge;
							e.challenge = 0x77;
							(void)p.core->onDatagram(kAttacker, datagram(0xbad, seq++, proto::Message{ e }), t0 + t);
						}
		};
		hello(2900ms);
		hello(2990ms);
		proto::SessionParams sp = params(64, 64);
		sp.textureSize = 100;
		sp.fragmentSize = 100;
		sp.fragmentCount = 1;
		(void)p.core->onDatagram(kAttacker, datagram(0xbad, seq++, proto::Message{ sp }), t0 + 2995ms);
		p.holdTexture = false;
		for (const auto &d : p.held)
			p.deliver(d, 3s);
		for (const auto &o : p.sender.stop(3s))
			p.deliver(o.bytes, 3s);
		int ticks = 0;
		for (auto t = 3s + 1ms; !p.finished && ticks < 1000; t += 1ms, ticks++)
			p.finished = p.core->tick(t0 + t).finished;
		EXPECT_TRUE(p.finished) << returnPath;
		EXPECT_EQ(p.log.frames.size(), last + 1u) << returnPath;
		for (const cv::Size &s : p.log.frames)
			EXPECT_EQ(s, cv::Size(512, 512));
		EXPECT_EQ(p.core->statsJson()["frames"]["unshown_at_bye"].get<int>(), 0);
		/* Finished: it asks for no more wake-ups than an idle one. */
		EXPECT_GT(p.core->nextWakeup(t0 + 4s), t0 + 4s);
	}
}

TEST(ReceiverCore, RepliesGoToTheLiveSenderAndGarbageGetsNothing)
{
	Pair p(jpeg({ 512, 512 }));
	p.run(0us, 500ms);
	for (int i = 0; i < 100; i++) {
		auto step = p.core->onDatagram(kAttacker, std::vector<uint8_t>{ 0x00 }, t0 + 500ms);
		for (const auto &o : step.send)
			EXPECT_EQ(*o.to, kSender);
	}
	p.run(500ms, 1500ms);
	EXPECT_EQ(p.toOthers, 0u);
	EXPECT_TRUE(p.core->session().senderValidated());
}

TEST(ReceiverCore, ACoarseLayerRendersFirstThenTheFinestOverTheCrop)
{
	/* Layer 0: a 40x56 WebP; layer 1: a 160x224 AVIF; both of the crop's shape, 160x224 at (176, 144). */
	const std::vector<uint8_t> coarse = encoded({ 40, 56 }, common::ImageCodec::WebP);
	const std::vector<uint8_t> fine = encoded({ 160, 224 }, common::ImageCodec::Avif);
	std::vector<uint8_t> texture = coarse;
	texture.insert(texture.end(), fine.begin(), fine.end());
	proto::SessionParams sp = params(512, 512, proto::TextureCodec::Avif);
	sp.cropX = 176;
	sp.cropY = 144;
	sp.cropWidth = 160;
	sp.cropHeight = 224;
	sp.textureLayers = 2;
	sp.coarseCodec = static_cast<uint8_t>(proto::TextureCodec::Webp);
	sp.layerEnd[0] = static_cast<uint32_t>(coarse.size());
	sp.layerCrc[0] = proto::crc32c(coarse);

	receiver::ReceiverCoreConfig cc;
	cc.session.challengeKey = proto::TokenKey{ 3 };
	CountingSink::Log log;
	std::vector<std::unique_ptr<receiver::FrameSink>> sinks;
	sinks.push_back(std::make_unique<CountingSink>(log));
	receiver::ReceiverCore core(cc, std::move(sinks), t0);
	proto::SenderConfig sc = Pair::senderConfig(0x1a7e);
	sc.wireVersion = proto::kVersion2;
	proto::SenderSession sender(sc);
	ASSERT_TRUE(sender.start(sp, texture, 0us).ok());

	/* The fragments of the finest layer are held until the coarse one shows. */
	const uint32_t coarseFragments = (sp.layerEnd[0] + sender.params().fragmentSize - 1) / sender.params().fragmentSize;
	std::vector<std::vector<uint8_t>> heldBack;
	uint32_t frame = 0;
	auto run = [&](proto::SessionTime from, proto::SessionTime to, bool release) {
		for (proto::SessionTime t = from; t < to; t += 1ms) {
			if (t.count() % 100000 == 0) {
				EXPECT_TRUE(sender.pushKeyframe({ frame, common::quantise(test::clipFace(), 0.5f) }, t).ok());
				frame += 3;
			}
			std::vector<std::vector<uint8_t>> now;
			for (auto &o : sender.poll(t)) {
				auto d = proto::decodeDatagram(o.bytes);
				const auto *f = d ? std::get_if<proto::TextureFragment>(&d->message) : nullptr;
				if (f && f->index >= coarseFragments && !release)
					heldBack.push_back(o.bytes);
				else
					now.push_back(o.bytes);
			}
			if (release) {
				for (auto &b : heldBack)
					now.push_back(b);
				heldBack.clear();
			}
			for (auto &b : now)
				for (auto &o : core.onDatagram(kSender, b, t0 + t).send)
					sender.onDatagram(kReceiver, o.bytes, t);
			for (auto &o : core.tick(t0 + t).send)
				sender.onDatagram(kReceiver, o.bytes, t);
		}
	};
	run(0us, 1s, false);
	auto stats = core.statsJson();
	EXPECT_EQ(core.texturesRefused(), 0u);
	EXPECT_EQ(stats["texture_layers"].get<int>(), 1);
	EXPECT_FALSE(stats["texture_first_layer_ms"].is_null());
	EXPECT_TRUE(stats["texture_ms"].is_null());
	const int early = stats["frames"]["reconstructed"].get<int>();
	EXPECT_GT(early, 0);
	EXPECT_EQ(stats["textures_mapped"].get<int>(), 1);
	run(1s, 2s, true);
	stats = core.statsJson();
	EXPECT_EQ(core.texturesRefused(), 0u);
	EXPECT_EQ(stats["texture_layers"].get<int>(), 2);
	/* The finest replaced the coarse one. */
	EXPECT_EQ(stats["textures_mapped"].get<int>(), 2);
	EXPECT_FALSE(stats["texture_ms"].is_null());
	EXPECT_GT(stats["frames"]["reconstructed"].get<int>(), early);
	ASSERT_FALSE(log.opens.empty());
	EXPECT_EQ(log.opens.front(), cv::Size(512, 512));
	EXPECT_EQ(log.opens.size(), 1u);
}

TEST(ReceiverCore, ALayerOfAnotherFormatThanItsSessionSaysIsRefused)
{
	/* The SESSION says its coarse layer is WebP; it is AVIF. The last layer, AVIF as said, still maps. */
	const std::vector<uint8_t> coarse = encoded({ 32, 32 }, common::ImageCodec::Avif);
	const std::vector<uint8_t> fine = encoded({ 128, 128 }, common::ImageCodec::Avif);
	std::vector<uint8_t> texture = coarse;
	texture.insert(texture.end(), fine.begin(), fine.end());
	proto::SessionParams sp = params(128, 128, proto::TextureCodec::Avif);
	sp.textureLayers = 2;
	sp.coarseCodec = static_cast<uint8_t>(proto::TextureCodec::Webp);
	sp.layerEnd[0] = static_cast<uint32_t>(coarse.size());
	sp.layerCrc[0] = proto::crc32c(coarse);
	receiver::ReceiverCoreConfig cc;
	cc.session.challengeKey = proto::TokenKey{ 3 };
	CountingSink::Log log;
	std::vector<std::unique_ptr<receiver::FrameSink>> sinks;
	sinks.push_back(std::make_unique<CountingSink>(log));
	receiver::ReceiverCore core(cc, std::move(sinks), t0);
	proto::SenderConfig sc = Pair::senderConfig(0x1a7f);
	sc.wireVersion = proto::kVersion2;
	proto::SenderSession sender(sc);
	ASSERT_TRUE(sender.start(sp, texture, 0us).ok());
	uint32_t frame = 0;
	for (proto::SessionTime t = 0us; t < 1500ms; t += 1ms) {
		if (t.count() % 100000 == 0) {
			EXPECT_TRUE(sender.pushKeyframe({ frame, common::quantise(test::clipFace(), 0.5f) }, t).ok());
			frame += 3;
		}
		for (auto &o : sender.poll(t))
			for (auto &r : core.onDatagram(kSender, o.bytes, t0 + t).send)
				sender.onDatagram(kReceiver, r.bytes, t);
		for (auto &r : core.tick(t0 + t).send)
			sender.onDatagram(kReceiver, r.bytes, t);
	}
	EXPECT_GE(core.texturesRefused(), 1u);
	EXPECT_EQ(core.statsJson()["texture_layers"].get<int>(), 2);
	EXPECT_EQ(core.statsJson()["textures_mapped"].get<int>(), 1);
	EXPECT_GT(core.statsJson()["frames"]["reconstructed"].get<int>(), 0);
}
