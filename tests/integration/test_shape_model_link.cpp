/* SPDX-License-Identifier: MIT */
/*
 * The sender's shape model coder and the receiver's model store through the
 * wire codec, on 48 real keyframes: what the receiver resolves is, bit for
 * bit, what the sender predicted from (coordinates and codes), with and
 * without residuals, across a lost datagram and a model update.
 */
#include <gtest/gtest.h>

#include "../unit/protocol/real_keyframes.h"
#include "facewire/protocol/datagram.h"
#include "facewire/protocol/keyframe_decoder.h"
#include "facewire/protocol/keyframe_encoder.h"
#include "facewire/protocol/shape_model_object.h"
#include "facewire/receiver/shape_model_store.h"
#include "facewire/sender/shape_model_coder.h"

namespace facewire {
namespace {

std::vector<common::FeatureVector> realFrames()
{
	std::vector<common::FeatureVector> frames;
	for (const auto &k : protocol::testing::kRealKeyframes) {
		common::FeatureVector f{};
		for (std::size_t i = 0; i < common::kFeaturePointCount; i++)
			f[i] = { static_cast<float>(k[1 + 2 * i]) + 0.3f, static_cast<float>(k[2 + 2 * i]) - 0.2f };
		frames.push_back(f);
	}
	return frames;
}

TEST(ShapeModelLink, ReceiverResolvesWhatTheSenderPredictedFrom)
{
	constexpr uint16_t kQuant = 512;
	sender::ShapeModelCoderConfig cfg;
	cfg.learnAfter = 16;
	cfg.relearnMinNew = 16;
	cfg.relearnWindow = 8;
	sender::ShapeModelCoder coder(cfg, kQuant);
	protocol::KeyframeEncoder enc({ protocol::kSchemeDlib68Iris2Points, 32, 2 });
	protocol::KeyframeDecoder dec;
	receiver::ShapeModelStore store;
	protocol::ModelDirectory senderDir, receiverDir;

	const auto frames = realFrames();
	std::size_t modelRecords = 0, withResidual = 0, models = 0;
	uint8_t id = 0;
	for (std::size_t i = 0; i < frames.size(); i++) {
		if (auto m = coder.observe(frames[i])) {
			/* The model goes over as its object; the receiver makes its own from the bytes. */
			auto object = protocol::decodeShapeModelObject(m->object);
			ASSERT_TRUE(object.ok());
			const uint8_t tag = protocol::ModelDirectory::tagOf(m->id);
			ASSERT_TRUE(store.load(tag, *object, kQuant));
			senderDir.byTag[tag] = m->priors;
			receiverDir.byTag[tag] = object->priors;
			id = m->id;
			models++;
		}
		const protocol::KeyframeRecord sent = coder.code(static_cast<uint32_t>(3 * i), frames[i], id);
		modelRecords += sent.model.has_value();
		withResidual += sent.model && !sent.model->residual.empty();
		auto message = enc.encode(sent);
		ASSERT_TRUE(message.ok());
		auto bytes = protocol::encodeDatagram({ 0, 7, static_cast<uint32_t>(i), protocol::kVersion2 }, *message, &senderDir);
		ASSERT_TRUE(bytes.ok()) << i;
		/* Every fifth datagram is lost: its record comes as the next one's redundant copy. */
		if (i % 5 == 4)
			continue;
		auto d = protocol::decodeDatagram(*bytes, {}, &receiverDir);
		ASSERT_TRUE(d.ok()) << i << " " << protocol::toString(d.error());
		auto got = dec.decode(std::get<protocol::KeyframeMessage>(d->message), &store);
		ASSERT_TRUE(got.ok()) << i << " " << protocol::toString(got.error());
		ASSERT_FALSE(got->empty());
		EXPECT_EQ(got->back(), sent) << i;
		if (i % 5 == 0 && i > 0) {
			ASSERT_EQ(got->size(), 2u) << i;
			EXPECT_EQ(got->front().frame, sent.frame - 3);
		}
	}
	EXPECT_GE(models, 2u);
	EXPECT_GT(modelRecords, 24u);
	EXPECT_GT(withResidual, 0u);
	EXPECT_EQ(dec.stats().missingReference, 0u);
}

} /* namespace */
} /* namespace facewire */
