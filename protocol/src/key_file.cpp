/* SPDX-License-Identifier: MIT */
/* Loading the pre-shared key: formats, file permissions, environment. */
#include "facewire/protocol/key_file.h"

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

Result<Key, std::string> parseHexKey(std::span<const uint8_t> text)
{
	text = stripNewline(text);
	if (text.size() != kHexKeySize)
		return unexpected("a key must be 32 raw bytes or 64 hex digits, got " +
				  std::to_string(text.size()) + " bytes");
	SecretBuffer<kKeySize> bin;
	for (std::size_t i = 0; i < kKeySize; i++) {
		unsigned v = 0;
		for (std::size_t j = 0; j < 2; j++) {
			const uint8_t c = text[2 * i + j];
			unsigned d;
			if (c >= '0' && c <= '9')
				d = c - '0';
			else if (c >= 'a' && c <= 'f')
				d = c - 'a' + 10;
			else if (c >= 'A' && c <= 'F')
				d = c - 'A' + 10;
			else
				return unexpected("a hex key has a non-hex character at offset " +
							  std::to_string(2 * i + j));
			v = (v << 4) | d;
		}
		bin.bytes[i] = static_cast<uint8_t>(v);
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
	const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY);
	if (fd < 0) {
		const int err = errno;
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
	if ((st.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
		::close(fd);
		char mode[8];
		std::snprintf(mode, sizeof(mode), "%04o", static_cast<unsigned>(st.st_mode & 07777));
		return unexpected("permissions " + std::string(mode) + " for key file '" + path +
				  "' are too open: it must not be accessible by group or others (chmod 600 '" +
				  path + "')");
	}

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
	const char *value = std::getenv(name);
	if (value == nullptr || *value == '\0')
		return unexpected(std::string("environment variable ") + name + " is not set");
	/* Raw bytes cannot travel in an environment variable; only hex is accepted. */
	auto key = parseHexKey(std::span<const uint8_t>(reinterpret_cast<const uint8_t *>(value),
						      std::strlen(value)));
	if (!key)
		return unexpected(std::string("environment variable ") + name + ": " + key.error());
	return key;
}

} /* namespace facewire::protocol */
