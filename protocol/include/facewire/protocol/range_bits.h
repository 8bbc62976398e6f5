/* SPDX-License-Identifier: MIT */
/* v1's bit codes (Exp-Golomb, Rice, raw bits) carried as the range coder's direct bits, for KEYFRAME v2. */
#pragma once

#include <cstdint>

#include "facewire/protocol/bit_reader.h"
#include "facewire/protocol/bit_writer.h"
#include "facewire/protocol/errors.h"
#include "facewire/protocol/range_coder.h"
#include "facewire/protocol/zigzag.h"

namespace facewire::protocol {

/*
 * A v2 KEYFRAME is one range-coded stream, so that MODEL records (adaptive
 * contexts) and POINTS records (v1's codes, which already fit their values)
 * share it: a direct bit costs exactly one bit, so a POINTS record costs what
 * it did in v1, plus at most the stream's flush.
 */
class RangeBitWriter : public BitCodeWriter<RangeBitWriter>
{
public:
	explicit RangeBitWriter(RangeEncoder &enc) : enc_(enc) {}

	void bits(uint32_t v, unsigned n)
	{
		if (n > 0)
			enc_.encodeDirect(v, n);
	}

private:
	RangeEncoder &enc_;
};

/*
 * The same interface as BitReader. A range decoder never runs out (past the
 * end it reads zeros), so a read fails with Truncated once the decoder is
 * exhausted(); the caller's checkEnd() catches what is left.
 */
class RangeBitReader : public BitCodeReader<RangeBitReader>
{
public:
	explicit RangeBitReader(RangeDecoder &dec) : dec_(dec) {}

	DecodeError error() const { return error_; }

	bool bits(unsigned n, uint32_t &v)
	{
		if (failed_)
			return false;
		v = n > 0 ? dec_.decodeDirect(n) : 0;
		if (dec_.exhausted())
			return fail(DecodeError::Truncated);
		return true;
	}
	bool rice(unsigned k, uint32_t &u)
	{
		unsigned q = 0;
		for (;;) {
			bool b;
			if (!bit(b))
				return false;
			if (!b)
				break;
			if (++q == kRiceEscapePrefix)
				return bits(kRiceEscapeBits, u);
		}
		uint32_t low = 0;
		if (!bits(k, low))
			return false;
		u = (static_cast<uint32_t>(q) << k) | low;
		return true;
	}

	/* Public for BitCodeReader: records the first error, returns false. */
	bool fail(DecodeError e)
	{
		if (!failed_)
			error_ = e;
		failed_ = true;
		return false;
	}

private:
	RangeDecoder &dec_;
	bool failed_ = false;
	DecodeError error_ = DecodeError::Truncated;
};

} /* namespace facewire::protocol */
