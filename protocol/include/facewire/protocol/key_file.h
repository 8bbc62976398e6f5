/* SPDX-License-Identifier: MIT */
/* The pre-shared key of the secure mode and where it may come from: a file or the environment. */
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "facewire/protocol/result.h"

namespace facewire::protocol {

inline constexpr std::size_t kKeySize = 32;
/* The variable loadKeyFromEnv() reads by default. */
inline constexpr const char *kKeyEnvVar = "FACEWIRE_KEY";

/*
 * 32 secret bytes, wiped when they go out of scope. Move-only so that no
 * stray copy outlives the owner; a moved-from key is all zeros.
 */
class Key
{
public:
	explicit Key(std::span<const uint8_t, kKeySize> bytes);
	~Key();

	Key(Key &&other) noexcept;
	Key &operator=(Key &&other) noexcept;
	Key(const Key &) = delete;
	Key &operator=(const Key &) = delete;

	/* A fresh key from the system CSPRNG (libsodium's randombytes). */
	static Key random();

	std::span<const uint8_t, kKeySize> bytes() const { return bytes_; }

private:
	std::array<uint8_t, kKeySize> bytes_;
};

/*
 * The key file formats: exactly 32 raw bytes, or 64 hex digits (either case)
 * with one optional trailing "\n" or "\r\n". Anything else is an error that
 * says what was wrong, never what the bytes were.
 */
Result<Key, std::string> parseKey(std::span<const uint8_t> contents);

/*
 * Reads a key file, refusing (as ssh does) a symbolic link, anything but a
 * regular file (a FIFO or device is refused at once, never waited on), a
 * file not owned by the effective user, and one that its group or others
 * may access: a key others can read is not secret any more. The messages
 * say how to fix it (chmod 600, chown).
 */
Result<Key, std::string> loadKeyFile(const std::string &path);

/*
 * 64 hex digits from the environment variable; unset or empty is an error.
 * Once read, the value is wiped and the variable removed (unsetenv), so
 * child processes do not inherit the key: call it at startup, before any
 * thread that reads the environment.
 */
Result<Key, std::string> loadKeyFromEnv(const char *name = kKeyEnvVar);

} /* namespace facewire::protocol */
