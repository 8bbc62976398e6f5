/* SPDX-License-Identifier: MIT */
/* Sender-side keyframe state: picks intra or predictive and adds redundancy. */
#pragma once

#include <cstdint>
#include <deque>
#include <optional>

#include "facewire/protocol/errors.h"
#include "facewire/protocol/messages.h"
#include "facewire/protocol/result.h"

namespace facewire::protocol {

struct KeyframeEncoderConfig {
	uint8_t pointCount = kSchemeDlib68Iris2Points;
	/* Every intraPeriod-th record is intra (the first always is); 0 = only the first. */
	unsigned intraPeriod = 32;
	/* Records per message: the new one plus redundancy - 1 earlier ones (1..kMaxRecords). */
	unsigned redundancy = 1;
	/* How PREDICTIVE records take residuals: Tree only in wire v2, and only for 70 points (else Chain). */
	PointPrediction prediction = PointPrediction::Chain;
};

/*
 * Predicts each record from the previous one it encoded, which the receiver
 * holds bit-exactly when it decoded that record. Copying is fine: the state
 * is plain values.
 */
class KeyframeEncoder
{
public:
	explicit KeyframeEncoder(const KeyframeEncoderConfig &config = {});

	/*
	 * The message to send for a new keyframe. BadOrder if its frame is not
	 * after the previous one, BadValue for a wrong coordinate count, a
	 * coordinate outside [kCoordMin, kCoordMax], slack (low, high) that is
	 * not both or neither, not around the coordinates or out of that range,
	 * or a bad config. A PREDICTIVE record with slack goes as the codes
	 * chooseWithinSlack() picks, and last() holds those. A record
	 * with model codes goes as a MODEL record (predicted from the previous
	 * one's codes when it has those of the same model), or as POINTS when
	 * its values do not fit the code; BadValue for a tag past kModelTags,
	 * fewer than 4 or more than 4 + kMaxRecordModes codes, or residual
	 * indices not increasing below the point count.
	 */
	Result<KeyframeMessage, EncodeError> encode(const KeyframeRecord &record);
	/*
	 * What encode() would refuse the record for, changing nothing: a
	 * sender that queues records and encodes them when they go checks
	 * them as they come.
	 */
	std::optional<EncodeError> check(const KeyframeRecord &record) const;
	/* The last record encoded as the receiver will hold it (none after reset()). */
	const std::optional<KeyframeRecord> &last() const { return last_; }

	/*
	 * Records per message from now on, 1..config().redundancy (clamped): the
	 * sender lowers it on a clean link and raises it when receivers report loss.
	 */
	void setRedundancy(unsigned records);
	unsigned redundancy() const { return active_; }

	/* Every period-th record intra from now on, in place of config().intraPeriod (0: only the first). */
	void setIntraPeriod(unsigned period) { period_ = period; }
	unsigned intraPeriod() const { return period_; }

	/* The next record is intra, e.g. after the receiver reported a loss. */
	void forceIntra() { forceIntra_ = true; }
	/* Forget everything, as at session start. */
	void reset();

	const KeyframeEncoderConfig &config() const { return config_; }

private:
	bool modelCodesValid(const KeyframeModelCodes &m) const;

	KeyframeEncoderConfig config_;
	std::optional<KeyframeRecord> last_;
	std::deque<CodedKeyframe> sent_;	/* newest first, at most redundancy */
	uint64_t count_ = 0;
	bool forceIntra_ = false;
	unsigned active_;
	unsigned period_;
};

} /* namespace facewire::protocol */
