/* SPDX-License-Identifier: MIT */
/* Names of the error classes, for logs. */
#include "facewire/protocol/errors.h"

namespace facewire::protocol {

const char *toString(DecodeError error)
{
	switch (error) {
	case DecodeError::Truncated: return "Truncated";
	case DecodeError::BadMagic: return "BadMagic";
	case DecodeError::BadVersion: return "BadVersion";
	case DecodeError::UnknownType: return "UnknownType";
	case DecodeError::BadFlags: return "BadFlags";
	case DecodeError::BadChecksum: return "BadChecksum";
	case DecodeError::LengthMismatch: return "LengthMismatch";
	case DecodeError::TooLarge: return "TooLarge";
	case DecodeError::BadValue: return "BadValue";
	case DecodeError::MissingReference: return "MissingReference";
	case DecodeError::Inconsistent: return "Inconsistent";
	case DecodeError::NoSession: return "NoSession";
	case DecodeError::NotEncrypted: return "NotEncrypted";
	case DecodeError::BadTag: return "BadTag";
	case DecodeError::Replayed: return "Replayed";
	case DecodeError::NoSessionKey: return "NoSessionKey";
	case DecodeError::UnknownModel: return "UnknownModel";
	}
	return "Unknown";
}

const char *toString(EncodeError error)
{
	switch (error) {
	case EncodeError::BadValue: return "BadValue";
	case EncodeError::TooLarge: return "TooLarge";
	case EncodeError::BadOrder: return "BadOrder";
	case EncodeError::SequenceExhausted: return "SequenceExhausted";
	case EncodeError::SequenceReused: return "SequenceReused";
	}
	return "Unknown";
}

} /* namespace facewire::protocol */
