/* SPDX-License-Identifier: MIT */
/* CANDIDE-3 .wfm parser: counted sections, every count and index checked before use. */
#include "facewire/common/candide3_model.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

namespace facewire::common {

namespace {

/* Limits far above CANDIDE-3's (113 vertices, 184 faces, 14 AUs, 38 SUs); they stop absurd counts. */
constexpr std::size_t kMaxVertices = 65535;
constexpr std::size_t kMaxTriangles = 262144;
constexpr std::size_t kMaxUnits = 1024;
/* The file is a few tens of kilobytes; anything this big is not a model. */
constexpr std::size_t kMaxFileBytes = 16 << 20;

/* Walks the file record by record: one record is one non-comment, non-blank line. */
class Reader
{
public:
	explicit Reader(std::string_view text) : text_(text) {}

	/* The next record with exactly n numbers; sets error_ and returns false otherwise. */
	bool record(std::size_t n, double *out, const char *what)
	{
		std::string_view line;
		while (true) {
			if (pos_ >= text_.size()) {
				error_ = fmt::format("truncated: expected {} after line {}", what, line_);
				return false;
			}
			const std::size_t end = std::min(text_.find('\n', pos_), text_.size());
			line = text_.substr(pos_, end - pos_);
			pos_ = end + 1;
			++line_;
			const std::size_t first = line.find_first_not_of(" \t\r");
			if (first == std::string_view::npos)
				continue;
			line.remove_prefix(first);
			if (line[0] == '#') {
				comment_ = std::string(line.substr(1));
				const std::size_t s = comment_.find_first_not_of(' ');
				comment_ = s == std::string::npos ? std::string() : comment_.substr(s);
				while (!comment_.empty() && (comment_.back() == '\r' || comment_.back() == ' '))
					comment_.pop_back();
				continue;
			}
			break;
		}

		std::size_t count = 0;
		const char *p = line.data(), *end = line.data() + line.size();
		while (true) {
			while (p < end && (*p == ' ' || *p == '\t' || *p == '\r'))
				++p;
			if (p == end)
				break;
			if (count == n) {
				error_ = fmt::format("line {}: too many numbers for {}", line_, what);
				return false;
			}
			/* from_chars rejects a leading '+', which no .wfm writer emits. */
			auto [next, ec] = std::from_chars(p, end, out[count]);
			if (ec != std::errc() || !std::isfinite(out[count]) ||
			    (next < end && *next != ' ' && *next != '\t' && *next != '\r')) {
				error_ = fmt::format("line {}: bad number in {}", line_, what);
				return false;
			}
			++count;
			p = next;
		}
		if (count != n) {
			error_ = fmt::format("line {}: expected {} numbers for {}, got {}", line_, n, what, count);
			return false;
		}
		return true;
	}

	/* A record holding one non-negative integer no larger than max. */
	bool count(std::size_t max, std::size_t &out, const char *what)
	{
		double v;
		if (!record(1, &v, what))
			return false;
		if (v < 0 || v != std::floor(v) || v > static_cast<double>(max)) {
			error_ = fmt::format("line {}: {} {} out of range (0..{})", line_, what, v, max);
			return false;
		}
		out = static_cast<std::size_t>(v);
		return true;
	}

	bool index(double v, std::size_t limit, std::uint16_t &out, const char *what)
	{
		if (v < 0 || v != std::floor(v) || v >= static_cast<double>(limit)) {
			error_ = fmt::format("line {}: {} index {} out of range (0..{})", line_, what, v, limit - 1);
			return false;
		}
		out = static_cast<std::uint16_t>(v);
		return true;
	}

	const std::string &comment() const { return comment_; }
	const std::string &error() const { return error_; }

private:
	std::string_view text_;
	std::size_t pos_ = 0;
	std::size_t line_ = 0;
	std::string comment_;
	std::string error_;
};

bool readUnits(Reader &r, std::size_t vertexCount, std::vector<Candide3Unit> &units, const char *what)
{
	std::size_t n;
	if (!r.count(kMaxUnits, n, what))
		return false;
	units.resize(n);
	for (Candide3Unit &u : units) {
		std::size_t k;
		if (!r.count(kMaxVertices, k, "displacement count"))
			return false;
		u.name = r.comment();
		u.displacements.resize(k);
		for (auto &[vertex, d] : u.displacements) {
			double v[4];
			if (!r.record(4, v, "displacement") || !r.index(v[0], vertexCount, vertex, "displacement"))
				return false;
			d = cv::Point3f(static_cast<float>(v[1]), static_cast<float>(v[2]), static_cast<float>(v[3]));
		}
	}
	return true;
}

bool readParameters(Reader &r, std::size_t n, std::vector<float> &out, const char *what)
{
	out.resize(n);
	for (float &p : out) {
		double v;
		if (!r.record(1, &v, what))
			return false;
		p = static_cast<float>(v);
	}
	return true;
}

} /* namespace */

Result<Candide3Model, std::string> Candide3Model::load(const std::string &path)
{
	std::ifstream file(path, std::ios::binary);
	if (!file)
		return unexpected(fmt::format("cannot open {}", path));
	file.seekg(0, std::ios::end);
	const std::streamoff size = file.tellg();
	if (size < 0)
		return unexpected(fmt::format("cannot read {}", path));
	if (static_cast<std::size_t>(size) > kMaxFileBytes)
		return unexpected(fmt::format("{}: larger than {} bytes", path, kMaxFileBytes));
	file.seekg(0, std::ios::beg);
	std::string text(static_cast<std::size_t>(size), '\0');
	file.read(text.data(), size);
	if (file.gcount() != size)
		return unexpected(fmt::format("cannot read {}", path));
	auto model = parse(text);
	if (!model)
		return unexpected(fmt::format("{}: {}", path, model.error()));
	return model;
}

Result<Candide3Model, std::string> Candide3Model::parse(std::string_view text)
{
	if (text.find('\0') != std::string_view::npos)
		return unexpected(std::string("binary data, not a .wfm text file"));

	Reader r(text);
	Candide3Model m;
	std::size_t n;
	if (!r.count(kMaxVertices, n, "vertex count"))
		return unexpected(r.error());
	if (n < 3)
		return unexpected(std::string("fewer than 3 vertices"));
	m.vertices_.resize(n);
	for (cv::Point3f &p : m.vertices_) {
		double v[3];
		if (!r.record(3, v, "vertex"))
			return unexpected(r.error());
		p = cv::Point3f(static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2]));
	}

	std::size_t f;
	if (!r.count(kMaxTriangles, f, "face count"))
		return unexpected(r.error());
	if (f == 0)
		return unexpected(std::string("no faces"));
	m.triangles_.resize(f);
	for (Triangle &t : m.triangles_) {
		double v[3];
		if (!r.record(3, v, "face"))
			return unexpected(r.error());
		for (int k = 0; k < 3; ++k) {
			if (!r.index(v[k], n, t[k], "face"))
				return unexpected(r.error());
		}
		if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2])
			return unexpected(fmt::format("face {} {} {} repeats a vertex", t[0], t[1], t[2]));
	}

	if (!readUnits(r, n, m.animationUnits_, "animation unit count") ||
	    !readUnits(r, n, m.shapeUnits_, "shape unit count") ||
	    !readParameters(r, m.animationUnits_.size(), m.animationParameters_, "animation parameter") ||
	    !readParameters(r, m.shapeUnits_.size(), m.shapeParameters_, "shape parameter"))
		return unexpected(r.error());
	return m;
}

std::vector<cv::Point3f> Candide3Model::deformedVertices() const
{
	std::vector<cv::Point3f> out = vertices_;
	const auto apply = [&](const std::vector<Candide3Unit> &units, const std::vector<float> &params) {
		for (std::size_t u = 0; u < units.size() && u < params.size(); ++u) {
			for (const auto &[vertex, d] : units[u].displacements)
				out[vertex] += d * params[u];
		}
	};
	apply(shapeUnits_, shapeParameters_);
	apply(animationUnits_, animationParameters_);
	return out;
}

} /* namespace facewire::common */
