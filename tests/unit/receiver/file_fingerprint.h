/* SPDX-License-Identifier: MIT */
/* Test helper: a file's size and a hash of its bytes, to show a recording was left byte for byte intact. */
#pragma once

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <ostream>
#include <string>

namespace facewire::receiver::test_support {

struct FileFingerprint {
	bool exists = false;
	std::size_t size = 0;
	uint64_t hash = 0; /* FNV-1a 64 */
	bool operator==(const FileFingerprint &) const = default;
};

inline FileFingerprint fingerprint(const std::string &path)
{
	std::ifstream f(path, std::ios::binary);
	if (!f)
		return {};
	const std::string data{ std::istreambuf_iterator<char>(f), {} };
	uint64_t h = 1469598103934665603ull;
	for (unsigned char c : data)
		h = (h ^ c) * 1099511628211ull;
	return { true, data.size(), h };
}

/* So a failed EXPECT_EQ says which size changed. */
inline std::ostream &operator<<(std::ostream &os, const FileFingerprint &f)
{
	return os << (f.exists ? "" : "missing, ") << f.size << " bytes, fnv " << std::hex << f.hash << std::dec;
}

} /* namespace facewire::receiver::test_support */
