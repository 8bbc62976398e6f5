/* SPDX-License-Identifier: MIT */
/* ReceiverSession with v2 shape models (docs/protocol.md 11.13), datagram by datagram, through the real ShapeModelStore. */
#include <gtest/gtest.h>

#include <vector>

#include "facewire/protocol/crc32c.h"
#include "facewire/protocol/keyframe_encoder.h"
#include "facewire/protocol/receiver_session.h"
#include "facewire/protocol/shape_model_object.h"
#include "facewire/receiver/shape_model_store.h"

using namespace facewire;
using namespace facewire::protocol;
using namespace std::chrono_literals;

namespace {

constexpr PeerId kSender = 2;
constexpr uint32_t kSession = 0x5e55a001;
constexpr uint16_t kFragment = 200;
constexpr int kDims = 140;

/* K = 1, the store test's hand-worked model: x = mean * 32 + c0 * mode + tx * 1024 (1/1024 px) at a = 256, b = 0. */
ShapeModelObject handModel()
{
	ShapeModelObject o;
	o.mean.resize(kDims);
	std::vector<int16_t> mode(kDims);
	for (int j = 0; j < kDims; j++) {
		o.mean[j] = static_cast<int16_t>(j % 2 == 0 ? 16 * (j / 2) : -16 * (j / 2));
		mode[j] = static_cast<int16_t>(512 * (j % 3));
	}
	o.modes = { mode };
	o.coefficientSteps = { 32768 };
	o.sd = { 100 };
	o.poseScaleStep = 1024;
	o.translationStep = 1024;
	o.priors.coefficients.resize(1);
	/* Not flat, so a record read with other priors would not come out right. */
	o.priors.pose[0].zero = 30;
	o.priors.coefficients[0].sign = 90;
	return o;
}

std::vector<uint8_t> modelBytes(const ShapeModelObject &o = handModel())
{
	auto b = encodeShapeModelObject(o);
	EXPECT_TRUE(b.ok());
	return b ? *b : std::vector<uint8_t>{};
}

std::vector<uint8_t> texture()
{
	std::vector<uint8_t> t(1000);
	for (std::size_t i = 0; i < t.size(); i++)
		t[i] = static_cast<uint8_t>(i * 7 + 3);
	return t;
}

SessionParams params(uint8_t modelId, const std::vector<uint8_t> &model)
{
	SessionParams p;
	p.width = 512;
	p.height = 512;
	p.frameRateNum = 30;
	p.quantStep = 512;
	p.textureSize = 1000;
	p.fragmentSize = kFragment;
	p.fragmentCount = 5;
	p.textureCrc = crc32c(texture());
	p.modelId = modelId;
	p.modelSize = static_cast<uint16_t>(model.size());
	p.modelFragments = static_cast<uint16_t>((model.size() + kFragment - 1) / kFragment);
	p.modelCrc = crc32c(model);
	return p;
}

template<typename T>
std::vector<uint8_t> cut(const std::vector<uint8_t> &bytes, uint16_t index)
{
	const std::size_t begin = std::size_t{ index } * kFragment;
	return { bytes.begin() + begin, bytes.begin() + std::min(bytes.size(), begin + kFragment) };
}

/* The expected coordinate codes of handModel() for codes { 256, 0, tx, ty, c0 } at quantStep 512 (all exact). */
std::vector<int32_t> handCoords(int32_t tx, int32_t ty, int32_t c0)
{
	std::vector<int32_t> c(kDims);
	for (int i = 0; i < kDims / 2; i++) {
		c[2 * i] = (16 * i * 32 + c0 * 512 * ((2 * i) % 3) + tx * 1024) / 512;
		c[2 * i + 1] = (-16 * i * 32 + c0 * 512 * ((2 * i + 1) % 3) + ty * 1024) / 512;
	}
	return c;
}

struct Sent {
	SessionTime at;
	Datagram d;
	std::vector<uint8_t> bytes;
};

/* A hand-driven v2 sender in front of a receiver with a real store. */
struct Bench {
	explicit Bench(uint32_t session = kSession) : session(session)
	{
		ReceiverConfig c;
		c.models = &store;
		c.reorderHold = 0ms;
		rx = std::make_unique<ReceiverSession>(c);
	}

	void feed(const Message &m, SessionTime t, const ModelDirectory *dir = nullptr)
	{
		auto b = encodeDatagram({ kFlagLong, session, seq++, kVersion2 }, m, dir);
		ASSERT_TRUE(b.ok());
		take(rx->onDatagram(kSender, *b, t));
	}

	void take(std::vector<ReceiverEvent> events)
	{
		for (auto &e : events) {
			if (auto *m = std::get_if<ModelReceived>(&e))
				models.push_back(m->modelId);
			else if (auto *k = std::get_if<KeyframesReceived>(&e))
				for (auto &r : k->records)
					frames.push_back(r);
		}
	}

	void poll(SessionTime t)
	{
		ReceiverPoll p = rx->poll(t);
		take(std::move(p.events));
		for (auto &o : p.send) {
			auto d = decodeDatagram(o.bytes);
			ASSERT_TRUE(d.ok());
			sent.push_back({ t, std::move(*d), o.bytes });
		}
	}

	void run(SessionTime from, SessionTime to)
	{
		for (SessionTime t = from; t < to; t += 10ms)
			poll(t);
	}

	/* SESSION, the whole texture, and the path handshake both ways: repairs flow from here on. */
	void start(const SessionParams &p, SessionTime t)
	{
		feed(Message{ p }, t);
		const auto tex = texture();
		for (uint16_t i = 0; i < 5; i++)
			feed(Message{ TextureFragment{ i, 5, cut<void>(tex, i) } }, t);
		poll(t);
		const Heartbeat *ours = lastHeartbeat();
		ASSERT_NE(ours, nullptr);
		Heartbeat h;
		h.role = PeerRole::Sender;
		h.challenge = 0x70c3;
		h.response = ours->challenge;
		feed(Message{ h }, t);
		poll(t);
		ASSERT_TRUE(rx->senderValidated());
		ASSERT_TRUE(rx->textureComplete());
	}

	void fragment(const std::vector<uint8_t> &model, uint8_t id, uint16_t index, SessionTime t)
	{
		const uint16_t count = static_cast<uint16_t>((model.size() + kFragment - 1) / kFragment);
		feed(Message{ ShapeModelFragment{ id, index, count, cut<void>(model, index) } }, t);
	}

	const Heartbeat *lastHeartbeat() const
	{
		for (auto it = sent.rbegin(); it != sent.rend(); ++it)
			if (auto *h = std::get_if<Heartbeat>(&it->d.message))
				return h;
		return nullptr;
	}

	template<typename T>
	std::vector<const Sent *> sentOf() const
	{
		std::vector<const Sent *> v;
		for (const Sent &s : sent)
			if (std::holds_alternative<T>(s.d.message))
				v.push_back(&s);
		return v;
	}

	std::vector<SessionTime> modelRequests() const
	{
		std::vector<SessionTime> v;
		for (const Sent *s : sentOf<Request>())
			if (std::get<Request>(s->d.message).what & kRequestModel)
				v.push_back(s->at);
		return v;
	}

	uint32_t session;
	uint32_t seq = 100;
	receiver::ShapeModelStore store;
	std::unique_ptr<ReceiverSession> rx;
	std::vector<Sent> sent;
	std::vector<uint8_t> models;
	std::vector<KeyframeRecord> frames;
};

ModelDirectory directoryOf(const ShapeModelObject &o, uint8_t id)
{
	ModelDirectory dir;
	dir.byTag[ModelDirectory::tagOf(id)] = o.priors;
	return dir;
}

KeyframeRecord modelRecord(uint32_t frame, uint8_t id, int32_t tx, int32_t ty, int32_t c0)
{
	KeyframeRecord r;
	r.frame = frame;
	r.coords = handCoords(tx, ty, c0);
	r.model = KeyframeModelCodes{ ModelDirectory::tagOf(id), { 256, 0, tx, ty, c0 }, {} };
	return r;
}

/* The whole object as one fragment (a fragment size at least its size). */
void feedWhole(Bench &b, const std::vector<uint8_t> &model)
{
	b.feed(Message{ ShapeModelFragment{ 1, 0, 1, model } }, 1ms);
}

} /* namespace */

TEST(ReceiverSessionModel, FragmentsOutOfOrderOneLostNackedWithObjectOne)
{
	Bench b;
	const auto model = modelBytes();
	const SessionParams p = params(1, model);
	ASSERT_EQ(p.modelFragments, 4);
	b.start(p, 0ms);
	EXPECT_EQ(b.lastHeartbeat()->state & kStateHasModel, 0);

	b.fragment(model, 1, 3, 10ms);
	b.fragment(model, 1, 0, 11ms);
	b.fragment(model, 1, 2, 12ms);
	b.run(20ms, 200ms);
	auto nacks = b.sentOf<Nack>();
	ASSERT_EQ(nacks.size(), 1u);
	const Sent &n = *nacks.front();
	EXPECT_EQ(n.d.header.version, kVersion2);
	EXPECT_FALSE(n.d.header.shortForm());
	EXPECT_EQ(std::get<Nack>(n.d.message), (Nack{ 4, { { 1, 1 } }, kNackModel }));
	/* Long v2 header (11 bytes, no CRC: the SESSION had none), then object 1, count 4, one range [1, +1). */
	ASSERT_EQ(n.bytes.size(), 11u + 8u);
	EXPECT_EQ(n.bytes[1], 0x25);
	EXPECT_EQ(n.bytes[2], kFlagLong);
	EXPECT_EQ(std::vector<uint8_t>(n.bytes.begin() + 11, n.bytes.end()),
		  (std::vector<uint8_t>{ 0x01, 0x00, 0x04, 0x01, 0x00, 0x01, 0x00, 0x01 }));
	EXPECT_TRUE(b.models.empty());

	b.fragment(model, 1, 1, 250ms);
	EXPECT_EQ(b.models, std::vector<uint8_t>{ 1 });
	EXPECT_TRUE(b.rx->hasModel());
	EXPECT_TRUE(b.store.holds(1));
	EXPECT_EQ(b.rx->stats().modelsReceived, 1u);
	EXPECT_EQ(b.rx->stats().modelErrors, 0u);

	/* The HEARTBEAT goes at once, v2, with the model bit. */
	const std::size_t before = b.sent.size();
	b.poll(251ms);
	ASSERT_GT(b.sent.size(), before);
	const Sent &hb = b.sent.back();
	ASSERT_TRUE(std::holds_alternative<Heartbeat>(hb.d.message));
	EXPECT_EQ(hb.d.header.version, kVersion2);
	EXPECT_EQ(std::get<Heartbeat>(hb.d.message).state, kStateHasSession | kStateTextureComplete | kStateHasModel | kStateSequenceRepair);
	/* Nothing more is asked for. */
	b.run(260ms, 3s);
	EXPECT_EQ(b.sentOf<Nack>().size(), 1u);
	EXPECT_TRUE(b.modelRequests().empty());
}

TEST(ReceiverSessionModel, CrcMismatchRefusedAndAskedAgain)
{
	Bench b;
	const auto model = modelBytes();
	SessionParams p = params(1, model);
	p.modelCrc ^= 1;
	b.start(p, 0ms);
	for (uint16_t i = 0; i < 4; i++)
		b.fragment(model, 1, i, 10ms);
	EXPECT_TRUE(b.models.empty());
	EXPECT_FALSE(b.rx->hasModel());
	EXPECT_FALSE(b.store.holds(1));
	EXPECT_EQ(b.rx->stats().modelErrors, 1u);
	/* Every fragment was dropped: all four are asked for again. */
	b.run(20ms, 1700ms);
	auto nacks = b.sentOf<Nack>();
	ASSERT_FALSE(nacks.empty());
	/* Those below the highest fragment taken (2: the 4th completed it and was dropped) at once, the rest once the pass stalls, as for the texture. */
	EXPECT_EQ(std::get<Nack>(nacks.front()->d.message), (Nack{ 4, { { 0, 2 } }, kNackModel }));
	std::vector<bool> asked(4, false);
	for (const Sent *n : nacks)
		for (const NackRange &r : std::get<Nack>(n->d.message).ranges)
			for (uint16_t i = r.first; i < r.first + r.length; i++)
				asked[i] = true;
	EXPECT_EQ(asked, std::vector<bool>(4, true));
	EXPECT_EQ(b.lastHeartbeat()->state & kStateHasModel, 0);
}

TEST(ReceiverSessionModel, FragmentOfAnotherModelIdRefused)
{
	Bench b;
	const auto model = modelBytes();
	b.start(params(1, model), 0ms);
	for (uint16_t i = 0; i < 4; i++)
		b.fragment(model, 2, i, 10ms);
	EXPECT_EQ(b.rx->stats().modelErrors, 4u);
	EXPECT_TRUE(b.models.empty());
	/* The right id still completes it: nothing of the other was taken. */
	for (uint16_t i = 0; i < 4; i++)
		b.fragment(model, 1, i, 20ms);
	EXPECT_EQ(b.models, std::vector<uint8_t>{ 1 });
}

TEST(ReceiverSessionModel, ModelRecordsResolveThroughTheStore)
{
	Bench b;
	const ShapeModelObject object = handModel();
	const auto model = modelBytes(object);
	b.start(params(1, model), 0ms);
	for (uint16_t i = 0; i < 4; i++)
		b.fragment(model, 1, i, 10ms);
	ASSERT_TRUE(b.rx->hasModel());

	const ModelDirectory dir = directoryOf(object, 1);
	KeyframeEncoder enc({ 70, 32, 2 });
	const std::vector<KeyframeRecord> sent = { modelRecord(3, 1, 100, 80, 1), modelRecord(6, 1, 103, 79, 2),
						   modelRecord(9, 1, 101, 82, -1) };
	SessionTime t = 20ms;
	for (const KeyframeRecord &r : sent) {
		auto m = enc.encode(r);
		ASSERT_TRUE(m);
		ASSERT_TRUE(isModelCoding(m->records.front().coding));
		b.feed(Message{ *m }, t, &dir);
		t += 100ms;
	}
	ASSERT_EQ(b.frames.size(), 3u);
	for (std::size_t i = 0; i < 3; i++) {
		EXPECT_EQ(b.frames[i].frame, sent[i].frame);
		EXPECT_EQ(b.frames[i].coords, sent[i].coords) << i;
	}
	EXPECT_EQ(b.frames[1].coords, handCoords(103, 79, 2));
	EXPECT_EQ(b.rx->stats().unknownModel, 0u);
}

TEST(ReceiverSessionModel, UnknownModelKeyframesRequestTheModelAtMostOnceASecond)
{
	Bench b;
	const ShapeModelObject object = handModel();
	const auto model = modelBytes(object);
	b.start(params(1, model), 0ms);
	const ModelDirectory dir = directoryOf(object, 1);
	KeyframeEncoder enc({ 70, 32, 1 });
	uint32_t frame = 0;
	for (SessionTime t = 0ms; t < 3500ms; t += 10ms) {
		if (t >= 500ms && t.count() % 100000 == 0) {
			auto m = enc.encode(modelRecord(frame += 3, 1, 100, 80, 1));
			ASSERT_TRUE(m);
			b.feed(Message{ *m }, t, &dir);
		}
		b.poll(t);
	}
	const auto asks = b.modelRequests();
	ASSERT_GE(asks.size(), 3u);
	/* Asked for because of the keyframes, not before them; then no more than once a second. */
	EXPECT_EQ(asks.front(), 500ms);
	for (std::size_t i = 1; i < asks.size(); i++)
		EXPECT_GE(asks[i] - asks[i - 1], 1s) << i;
	for (const Sent *s : b.sentOf<Request>()) {
		if (std::get<Request>(s->d.message).what & kRequestModel) {
			EXPECT_EQ(s->d.header.version, kVersion2);
		}
	}
	EXPECT_GE(b.rx->stats().unknownModel, 29u);
	EXPECT_TRUE(b.frames.empty());

	/* The model comes: the next records resolve, and the asking stops. */
	for (uint16_t i = 0; i < 4; i++)
		b.fragment(model, 1, i, 3500ms);
	/* The sender would answer a REQUEST INTRA: the earlier records never resolved. */
	enc.forceIntra();
	auto m = enc.encode(modelRecord(frame += 3, 1, 100, 80, 1));
	ASSERT_TRUE(m);
	b.feed(Message{ *m }, 3510ms, &dir);
	ASSERT_EQ(b.frames.size(), 1u);
	EXPECT_EQ(b.frames.back().coords, handCoords(100, 80, 1));
	b.run(3520ms, 6s);
	EXPECT_EQ(b.modelRequests().size(), asks.size());
}

TEST(ReceiverSessionModel, NoStoreNeverAsks)
{
	ReceiverSession rx{ ReceiverConfig{} };
	const auto model = modelBytes();
	auto s = encodeDatagram({ kFlagLong, kSession, 1, kVersion2 }, Message{ params(1, model) });
	ASSERT_TRUE(s);
	rx.onDatagram(kSender, *s, 0ms);
	auto f = encodeDatagram({ kFlagLong, kSession, 2, kVersion2 },
				Message{ ShapeModelFragment{ 1, 0, 4, cut<void>(model, 0) } });
	ASSERT_TRUE(f);
	rx.onDatagram(kSender, *f, 0ms);
	for (SessionTime t = 0ms; t < 3s; t += 10ms)
		for (auto &o : rx.poll(t).send) {
			auto d = decodeDatagram(o.bytes);
			ASSERT_TRUE(d);
			EXPECT_FALSE(std::holds_alternative<Nack>(d->message) && std::get<Nack>(d->message).object == kNackModel);
			if (auto *q = std::get_if<Request>(&d->message)) {
				EXPECT_EQ(q->what & kRequestModel, 0);
			}
		}
	EXPECT_EQ(rx.stats().modelErrors, 0u);
}

TEST(ReceiverSessionModel, ANewSessionClearsTheModels)
{
	Bench b;
	const auto model = modelBytes();
	b.start(params(1, model), 0ms);
	for (uint16_t i = 0; i < 4; i++)
		b.fragment(model, 1, i, 10ms);
	ASSERT_TRUE(b.store.holds(1));
	b.feed(Message{ Bye{ 0, ByeReason::Normal } }, 20ms);

	b.session = kSession + 1;
	b.start(params(1, model), 30ms);
	EXPECT_FALSE(b.store.holds(1));
	EXPECT_FALSE(b.rx->hasModel());
	EXPECT_EQ(b.lastHeartbeat()->state & kStateHasModel, 0);
	/* ... and the new session's model is reassembled afresh. */
	for (uint16_t i = 0; i < 4; i++)
		b.fragment(model, 1, i, 40ms);
	EXPECT_EQ(b.models, (std::vector<uint8_t>{ 1, 1 }));
	EXPECT_EQ(b.rx->stats().modelsReceived, 2u);
}

TEST(ReceiverSessionModel, AnUpdateKeepsThePreviousModel)
{
	Bench b;
	const ShapeModelObject first = handModel();
	ShapeModelObject second = handModel();
	second.mean[0] = 64;
	const auto m1 = modelBytes(first), m2 = modelBytes(second);
	b.start(params(1, m1), 0ms);
	for (uint16_t i = 0; i < 4; i++)
		b.fragment(m1, 1, i, 10ms);
	/* The SESSION repeat names model 2: reassembled while model 1 still resolves. */
	b.feed(Message{ params(2, m2) }, 20ms);
	EXPECT_FALSE(b.rx->hasModel());
	EXPECT_EQ(b.rx->stats().textureErrors, 0u);
	for (uint16_t i = 0; i < 4; i++)
		b.fragment(m2, 2, i, 30ms);
	EXPECT_EQ(b.models, (std::vector<uint8_t>{ 1, 2 }));
	EXPECT_TRUE(b.store.holds(1));
	EXPECT_TRUE(b.store.holds(2));

	ModelDirectory dir;
	dir.byTag[1] = first.priors;
	dir.byTag[2] = second.priors;
	KeyframeEncoder enc({ 70, 32, 1 });
	auto k = enc.encode(modelRecord(3, 1, 100, 80, 1));
	ASSERT_TRUE(k);
	b.feed(Message{ *k }, 40ms, &dir);
	ASSERT_EQ(b.frames.size(), 1u);
	EXPECT_EQ(b.frames.back().coords, handCoords(100, 80, 1));
}

TEST(ReceiverSessionModel, AtTheLargestFragmentSizeTheModelGoesInPiecesOf1178)
{
	ShapeModelObject big = handModel();
	for (int k = 0; k < 4; k++) {
		big.modes.push_back(big.modes[0]);
		big.coefficientSteps.push_back(1);
		big.sd.push_back(0);
		big.priors.coefficients.emplace_back();
	}
	const auto bigBytes = modelBytes(big);
	ASSERT_GT(bigBytes.size(), kMaxModelFragmentPayload);
	ASSERT_LT(bigBytes.size(), 2 * kMaxModelFragmentPayload);
	Bench c(kSession + 7);
	SessionParams p = params(1, bigBytes);
	/* A texture fragment of 1179 bytes: the model's pieces are 1178 (protocol.md 11.10). */
	p.fragmentSize = kMaxFragmentPayload;
	p.fragmentCount = 1;
	p.modelFragments = 2;
	c.feed(Message{ p }, 0ms);
	EXPECT_EQ(c.rx->stats().modelErrors, 0u);
	const std::vector<uint8_t> first(bigBytes.begin(), bigBytes.begin() + kMaxModelFragmentPayload);
	const std::vector<uint8_t> rest(bigBytes.begin() + kMaxModelFragmentPayload, bigBytes.end());
	c.feed(Message{ ShapeModelFragment{ 1, 1, 2, rest } }, 1ms);
	c.feed(Message{ ShapeModelFragment{ 1, 0, 2, first } }, 2ms);
	EXPECT_EQ(c.models, std::vector<uint8_t>{ 1 });
	EXPECT_EQ(c.rx->stats().modelErrors, 0u);
}
