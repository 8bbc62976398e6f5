/* SPDX-License-Identifier: MIT */
/* Loading the pre-shared key: formats, file permissions, environment. */
#include "facewire/protocol/key_file.h"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstdio>
#include <cstring>

#include <fcntl.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

namespace facewire::protocol {

namespace {

constexpr std::size_t kHexKeySize = 2 * kKeySize;
/* 64 hex digits and "\r\n"; anything longer is not a key file. */
constexpr std::size_t kMaxKeyFileSize = kHexKeySize + 2;

/* Holds secret bytes on the stack and wipes them however the scope is left. */
template<std::size_t N>
struct SecretBuffer {
	uint8_t bytes[N];
	~SecretBuffer() { sodium_memzero(bytes, N); }
};

bool sodiumReady()
{
	static const bool ready = sodium_init() >= 0;
	return ready;
}

std::span<const uint8_t> stripNewline(std::span<const uint8_t> s)
{
	if (!s.empty() && s.back() == '\n')
		s = s.first(s.size() - 1);
	if (!s.empty() && s.back() == '\r')
		s = s.first(s.size() - 1);
	return s;
}

/* Whether c is a hex digit, without a branch on which digit it is (as sodium_hex2bin). */
bool isHexDigit(uint8_t c)
{
	const unsigned num = c ^ 48u;
	const unsigned num0 = (num - 10u) >> 8;
	const unsigned alpha = (c & ~32u) - 55u;
	const unsigned alpha0 = ((alpha - 10u) ^ (alpha - 16u)) >> 8;
	return ((num0 | alpha0) & 1u) != 0;
}

Result<Key, std::string> parseHexKey(std::span<const uint8_t> text)
{
	text = stripNewline(text);
	if (text.size() != kHexKeySize)
		return unexpected("a key must be 32 raw bytes or 64 hex digits, got " +
				  std::to_string(text.size()) + " bytes");
	(void)sodiumReady();
	SecretBuffer<kKeySize> bin;
	std::size_t binSize = 0;
	const char *end = nullptr;
	const char *hex = reinterpret_cast<const char *>(text.data());
	/* Constant time in the digits: no branch or table lookup on a secret one. */
	if (sodium_hex2bin(bin.bytes, kKeySize, hex, text.size(), nullptr, &binSize, &end) != 0 ||
	    binSize != kKeySize || end != hex + text.size()) {
		/* Where the first non-digit is: that it is not a digit is the only branch. */
		std::size_t at = 0;
		while (at < text.size() && isHexDigit(text[at]))
			at++;
		return unexpected("a hex key has a non-hex character at offset " + std::to_string(at));
	}
	return Key(std::span<const uint8_t, kKeySize>(bin.bytes, kKeySize));
}

} /* namespace */

Key::Key(std::span<const uint8_t, kKeySize> bytes)
{
	std::memcpy(bytes_.data(), bytes.data(), kKeySize);
}

Key::~Key()
{
	sodium_memzero(bytes_.data(), bytes_.size());
}

Key::Key(Key &&other) noexcept
{
	std::memcpy(bytes_.data(), other.bytes_.data(), kKeySize);
	sodium_memzero(other.bytes_.data(), kKeySize);
}

Key &Key::operator=(Key &&other) noexcept
{
	if (this != &other) {
		std::memcpy(bytes_.data(), other.bytes_.data(), kKeySize);
		sodium_memzero(other.bytes_.data(), kKeySize);
	}
	return *this;
}

Key Key::random()
{
	(void)sodiumReady();
	SecretBuffer<kKeySize> b;
	randombytes_buf(b.bytes, kKeySize);
	return Key(std::span<const uint8_t, kKeySize>(b.bytes, kKeySize));
}

Result<Key, std::string> parseKey(std::span<const uint8_t> contents)
{
	/* 32 bytes can only be raw: a hex key is at least 64. */
	if (contents.size() == kKeySize)
		return Key(std::span<const uint8_t, kKeySize>(contents.data(), kKeySize));
	return parseHexKey(contents);
}

Result<Key, std::string> loadKeyFile(const std::string &path)
{
	/*
	 * O_NONBLOCK: a FIFO or device given as the key file must not block the
	 * open; it is refused by the fstat below. O_NOFOLLOW: a symbolic link is
	 * refused, so the file checked is the file named.
	 */
	const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_NOFOLLOW | O_CLOEXEC | O_NOCTTY);
	if (fd < 0) {
		const int err = errno;
		if (err == ELOOP)
			return unexpected("key file '" + path +
					  "' is a symbolic link: name the file itself, not a link to it");
		return unexpected("cannot open key file '" + path + "': " + std::strerror(err));
	}
	/* fstat on the open descriptor: what is checked is what is read. */
	struct stat st;
	if (fstat(fd, &st) != 0) {
		const int err = errno;
		::close(fd);
		return unexpected("cannot stat key file '" + path + "': " + std::strerror(err));
	}
	if (!S_ISREG(st.st_mode)) {
		::close(fd);
		return unexpected("key file '" + path + "' is not a regular file");
	}
	const uid_t self = ::geteuid();
	if (st.st_uid != self) {
		::close(fd);
		return unexpected("key file '" + path + "' is owned by uid " + std::to_string(st.st_uid) +
				  ", not by uid " + std::to_string(self) + " that reads it (chown " +
				  std::to_string(self) + " '" + path + "', or run as its owner)");
	}
	if ((st.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
		::close(fd);
		char mode[8];
		std::snprintf(mode, sizeof(mode), "%04o", static_cast<unsigned>(st.st_mode & 07777));
		return unexpected("permissions " + std::string(mode) + " for key file '" + path +
				  "' are too open: it must not be accessible by group or others (chmod 600 '" +
				  path + "')");
	}

	/* One byte more than a key file may hold, so a longer one is seen, not cut. */
	SecretBuffer<kMaxKeyFileSize + 1> buf;
	std::size_t size = 0;
	while (size < sizeof(buf.bytes)) {
		const ssize_t n = ::read(fd, buf.bytes + size, sizeof(buf.bytes) - size);
		if (n < 0 && errno == EINTR)
			continue;
		if (n < 0) {
			const int err = errno;
			::close(fd);
			return unexpected("cannot read key file '" + path + "': " + std::strerror(err));
		}
		if (n == 0)
			break;
		size += static_cast<std::size_t>(n);
	}
	::close(fd);
	if (size > kMaxKeyFileSize)
		return unexpected("key file '" + path + "' is too long for a key");

	auto key = parseKey(std::span<const uint8_t>(buf.bytes, size));
	if (!key)
		return unexpected("key file '" + path + "': " + key.error());
	return key;
}

Result<Key, std::string> loadKeyFromEnv(const char *name)
{
	char *value = std::getenv(name);
	if (value == nullptr || *value == '\0')
		return unexpected(std::string("environment variable ") + name + " is not set");

	/*
	 * Take the value, then wipe it and remove the variable, so that neither
	 * child processes (ffmpeg) nor /proc/self/environ show the key any more.
	 * Whatever it held: a malformed key is still not for children to see.
	 */
	const std::size_t length = std::strlen(value);
	SecretBuffer<kMaxKeyFileSize + 1> buf;
	const std::size_t taken = std::min(length, sizeof(buf.bytes));
	std::memcpy(buf.bytes, value, taken);
	sodium_memzero(value, length);
	::unsetenv(name);

	if (length > kMaxKeyFileSize)
		return unexpected(std::string("environment variable ") + name + " is too long for a key");
	/* Raw bytes cannot travel in an environment variable; only hex is accepted. */
	auto key = parseHexKey(std::span<const uint8_t>(buf.bytes, taken));
	if (!key)
		return unexpected(std::string("environment variable ") + name + ": " + key.error());
	return key;
}

} /* namespace facewire::protocol */
