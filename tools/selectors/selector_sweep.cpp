/* SPDX-License-Identifier: MIT */
/* Scoring keyframe selectors against the measured landmarks. */
#include "selector_sweep.h"

#include <algorithm>
#include <cmath>

#include "facewire/common/even_selector.h"
#include "facewire/common/quantile.h"
#include "facewire/common/quantization.h"
#include "facewire/protocol/datagram.h"
#include "facewire/protocol/keyframe_encoder.h"
#include "facewire/receiver/feature_track.h"
#include "facewire/sender/keyframe_pipeline.h"

namespace facewire::tools {

namespace {

/* Bytes of UDP/IPv4 header a daemon pays per datagram. */
constexpr std::size_t kUdpIpv4Header = 28;

} /* namespace */

double quantile(std::vector<double> v, double p)
{
	return common::quantile(std::move(v), p);
}

namespace {

/* Scores keyframes (in frame order) that were decided at the given pushes. */
SelectorScore scoreKeyframes(const LandmarkTrack &track, const std::vector<sender::Keyframe> &keys,
			     const std::vector<int64_t> &decidedAt, float quantStep)
{
	SelectorScore s;
	const std::size_t n = track.points.size();

	/* The wire: quantised, predictively coded, as facewire-eval sends them. */
	protocol::KeyframeEncoder encoder;
	protocol::DatagramHeader header;
	std::size_t bytes = 0;
	receiver::FeatureTrack received;
	for (const auto &k : keys) {
		protocol::KeyframeRecord record;
		record.frame = static_cast<uint32_t>(k.frame);
		record.coords = common::quantise(k.points, quantStep);
		if (auto msg = encoder.encode(record)) {
			if (auto dg = protocol::encodeDatagram(header, *msg))
				bytes += dg->size() + kUdpIpv4Header;
			++header.sequence;
		}
		common::FeatureVector fv;
		if (common::dequantise(record.coords, quantStep, fv))
			received.addKeyframe(k.frame, fv);
		s.keyframeNumbers.push_back(k.frame);
	}
	s.keyframes = static_cast<int64_t>(keys.size());

	/* Receiver: every face frame as eq. 2 shows it, against what was measured. */
	std::vector<double> px, iod, frameWorst;
	px.reserve(n * common::kFeaturePointCount);
	iod.reserve(n * common::kFeaturePointCount);
	double sumPx = 0, sumIod = 0;
	for (std::size_t f = 0; f < n; ++f) {
		if (!track.faceFound[f])
			continue;
		++s.faceFrames;
		common::FeatureVector shown;
		const receiver::TrackStatus st = received.featuresAt(static_cast<int64_t>(f), shown);
		if (st == receiver::TrackStatus::Before)
			continue; /* cannot happen: every face run starts with a keyframe */
		const double scale = 100.0 / std::max(1e-6f, common::interOcularDistance(track.points[f]));
		double worst = 0;
		for (std::size_t p = 0; p < common::kFeaturePointCount; ++p) {
			const double dx = static_cast<double>(shown[p].x) - track.points[f][p].x;
			const double dy = static_cast<double>(shown[p].y) - track.points[f][p].y;
			const double e = std::sqrt(dx * dx + dy * dy);
			px.push_back(e);
			iod.push_back(e * scale);
			sumPx += e;
			sumIod += e * scale;
			worst = std::max(worst, e);
		}
		frameWorst.push_back(worst);
	}
	if (!px.empty()) {
		s.meanPx = sumPx / static_cast<double>(px.size());
		s.meanIod = sumIod / static_cast<double>(iod.size());
		s.maxPx = *std::max_element(px.begin(), px.end());
		s.maxIod = *std::max_element(iod.begin(), iod.end());
		s.p99Px = quantile(std::move(px), 0.99);
		s.p99Iod = quantile(std::move(iod), 0.99);
		s.frameWorstP99Px = quantile(frameWorst, 0.99);
	}
	s.volumeRatio = s.faceFrames ? static_cast<double>(s.keyframes) / static_cast<double>(s.faceFrames) : 0;
	const double seconds = track.fps > 0 ? static_cast<double>(n) / track.fps : 0;
	s.keyframeKbps = seconds > 0 ? static_cast<double>(bytes) * 8.0 / seconds / 1000.0 : 0;

	/* Frame k waits for the decision of the first keyframe at or after it. */
	int64_t waitSum = 0, waited = 0;
	std::size_t next = 0;
	for (std::size_t f = 0; f < n; ++f) {
		if (!track.faceFound[f])
			continue;
		while (next < keys.size() && keys[next].frame < static_cast<int64_t>(f))
			++next;
		if (next == keys.size())
			break;
		const int64_t w = decidedAt[next] - static_cast<int64_t>(f);
		s.waitMaxFrames = std::max(s.waitMaxFrames, w);
		waitSum += w;
		++waited;
	}
	s.waitMeanFrames = waited ? static_cast<double>(waitSum) / static_cast<double>(waited) : 0;
	return s;
}

} /* namespace */

SelectorScore scoreSelector(const LandmarkTrack &track, const common::SelectorConfig &selector, float quantStep)
{
	const std::size_t n = track.points.size();
	/* Sender: the real pipeline, noting at which push each keyframe was decided. */
	sender::KeyframePipeline pipeline(selector, sender::KeyframeMode::Interp);
	std::vector<sender::Keyframe> keys;
	std::vector<int64_t> decidedAt;
	for (std::size_t f = 0; f < n; ++f) {
		pipeline.push(static_cast<int64_t>(f), track.faceFound[f], track.points[f], keys);
		decidedAt.resize(keys.size(), static_cast<int64_t>(f));
	}
	pipeline.finish(keys);
	decidedAt.resize(keys.size(), n ? static_cast<int64_t>(n) - 1 : 0);
	SelectorScore s = scoreKeyframes(track, keys, decidedAt, quantStep);
	s.framesOverBound = pipeline.framesOverBound();
	return s;
}

int64_t countKeyframes(const LandmarkTrack &track, const common::SelectorConfig &selector)
{
	sender::KeyframePipeline pipeline(selector, sender::KeyframeMode::Interp);
	std::vector<sender::Keyframe> keys;
	for (std::size_t f = 0; f < track.points.size(); ++f)
		pipeline.push(static_cast<int64_t>(f), track.faceFound[f], track.points[f], keys);
	pipeline.finish(keys);
	return static_cast<int64_t>(keys.size());
}

SelectorScore scoreEven(const LandmarkTrack &track, double period, float quantStep)
{
	const std::size_t n = track.points.size();
	common::EvenSelector sel(period);
	std::vector<sender::Keyframe> keys;
	std::vector<int64_t> decidedAt;
	int64_t lastFace = -1;
	auto take = [&](const std::optional<common::KeyframeDecision> &d, int64_t at) {
		if (!d || d->frame < 0 || static_cast<std::size_t>(d->frame) >= n)
			return;
		keys.push_back({ d->frame, track.points[static_cast<std::size_t>(d->frame)], d->reason });
		decidedAt.push_back(at);
	};
	for (std::size_t f = 0; f < n; ++f) {
		const int64_t frame = static_cast<int64_t>(f);
		if (!track.faceFound[f]) {
			if (lastFace >= 0)
				take(sel.flush(), frame);
			lastFace = -1;
			continue;
		}
		take(sel.push(frame), frame);
		lastFace = frame;
	}
	take(sel.flush(), n ? static_cast<int64_t>(n) - 1 : 0);
	return scoreKeyframes(track, keys, decidedAt, quantStep);
}

} /* namespace facewire::tools */
