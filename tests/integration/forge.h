/* SPDX-License-Identifier: MIT */
/* An attacker in the test process: hand-built v1 datagrams, sockets that count bytes both ways, a tap. */
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include "daemon_harness.h"
#include "facewire/protocol/crc32c.h"
#include "facewire/protocol/datagram.h"
#include "../unit/protocol/synthetic_face.h"

namespace facewire_test::forge {

namespace proto = facewire::protocol;
using Bytes = std::vector<uint8_t>;
using Ms = std::chrono::milliseconds;
using SteadyClock = std::chrono::steady_clock;

/* ---- datagrams, byte by byte as docs/protocol.md draws them -------------- */

inline void put8(Bytes &b, uint8_t v) { b.push_back(v); }
inline void put16(Bytes &b, uint16_t v)
{
	b.push_back(static_cast<uint8_t>(v >> 8));
	b.push_back(static_cast<uint8_t>(v));
}
inline void put32(Bytes &b, uint32_t v)
{
	put16(b, static_cast<uint16_t>(v >> 16));
	put16(b, static_cast<uint16_t>(v));
}
inline uint32_t get32(std::span<const uint8_t> b, std::size_t at)
{
	return (uint32_t{ b[at] } << 24) | (uint32_t{ b[at + 1] } << 16) | (uint32_t{ b[at + 2] } << 8) | b[at + 3];
}
inline uint16_t get16(std::span<const uint8_t> b, std::size_t at)
{
	return static_cast<uint16_t>((b[at] << 8) | b[at + 1]);
}

/* Section 2: magic, version 1 << 4 | type, flags, session id, sequence. */
inline Bytes header(uint8_t type, uint32_t session, uint32_t sequence, uint8_t flags = 0)
{
	Bytes b;
	put8(b, 0xfc);
	put8(b, static_cast<uint8_t>(0x10 | type));
	put8(b, flags);
	put32(b, session);
	put32(b, sequence);
	return b;
}

/* The CRC-32C trailer over every byte before it. */
inline Bytes withCrc(Bytes b)
{
	put32(b, proto::crc32c(b));
	return b;
}

/* Section 3, field by field: a SESSION of any size the 16-bit fields can say. */
inline Bytes rawSession(uint32_t session, uint32_t sequence, uint16_t width, uint16_t height,
			uint32_t textureSize = 20000, uint16_t fragmentSize = 1179, uint32_t textureCrc = 0x12345678,
			uint32_t baseFrame = 0)
{
	Bytes b = header(1, session, sequence);
	put16(b, width);
	put16(b, height);
	put32(b, 30);		/* fps 30/1 */
	put32(b, 1);
	put8(b, 1);		/* scheme dlib 68 + 2 iris */
	put8(b, 70);
	put16(b, 1024);		/* 1 px step */
	put8(b, 5);		/* lookahead */
	put8(b, 0);		/* threshold in pixels */
	put8(b, 1);		/* JPEG */
	put8(b, 0);
	put32(b, 4u << 16);	/* 4 px */
	put32(b, textureSize);
	put16(b, fragmentSize);
	put16(b, static_cast<uint16_t>((textureSize + fragmentSize - 1) / fragmentSize));
	put32(b, textureCrc);
	put32(b, baseFrame);
	return withCrc(std::move(b));
}

/* Section 6: last frame, reason. */
inline Bytes rawBye(uint32_t session, uint32_t sequence, uint32_t lastFrame = 0, uint8_t reason = 0)
{
	Bytes b = header(4, session, sequence);
	put32(b, lastFrame);
	put8(b, reason);
	return withCrc(std::move(b));
}

/* Section 4: fragment index of count, length, the bytes. */
inline Bytes rawFragment(uint32_t session, uint32_t sequence, uint16_t index, uint16_t count,
			 std::span<const uint8_t> data)
{
	Bytes b = header(2, session, sequence);
	put16(b, index);
	put16(b, count);
	put16(b, static_cast<uint16_t>(data.size()));
	b.insert(b.end(), data.begin(), data.end());
	return withCrc(std::move(b));
}

/* A whole session of our own: SESSION (base frame `baseFrame`) and the texture's fragments, from `sequence` on. */
inline std::vector<Bytes> rawStream(uint32_t session, uint32_t sequence, uint16_t width, uint16_t height,
				    std::span<const uint8_t> texture, uint32_t baseFrame = 0)
{
	constexpr uint16_t kFragment = 1179;
	const auto count = static_cast<uint16_t>((texture.size() + kFragment - 1) / kFragment);
	std::vector<Bytes> out;
	out.push_back(rawSession(session, sequence++, width, height, static_cast<uint32_t>(texture.size()), kFragment,
				 proto::crc32c(texture), baseFrame));
	for (uint16_t i = 0; i < count; ++i) {
		const std::size_t at = std::size_t{ i } * kFragment;
		out.push_back(rawFragment(session, sequence++, i, count,
					  texture.subspan(at, std::min<std::size_t>(kFragment, texture.size() - at))));
	}
	return out;
}


/* A KEYFRAME of INTRA records for `frames` (newest first, strictly decreasing), through the protocol's encoder. */
inline Bytes keyframe(uint32_t session, uint32_t sequence, const std::vector<uint32_t> &frames)
{
	proto::KeyframeMessage m;
	m.pointCount = 70;
	for (uint32_t f : frames) {
		proto::CodedKeyframe k;
		k.frame = f;
		k.coding = proto::KeyframeCoding::Intra;
		k.values = proto::testing::syntheticFace(1024);
		m.records.push_back(std::move(k));
	}
	auto bytes = proto::encodeDatagram({ 0, session, sequence }, proto::Message{ m });
	return bytes ? *bytes : Bytes{};
}

inline Bytes encode(uint32_t session, uint32_t sequence, const proto::Message &m)
{
	auto bytes = proto::encodeDatagram({ 0, session, sequence }, m);
	return bytes ? *bytes : Bytes{};
}

struct Header {
	uint8_t type = 0, flags = 0;
	uint32_t session = 0, sequence = 0;
	/* v2 short form: session and sequence hold only their low 16 bits. */
	bool shortForm = false;
};

/* The clear header of a plain or sealed datagram, v1 or v2 (both forms). */
inline std::optional<Header> peek(std::span<const uint8_t> b)
{
	if (b.size() < 7 || b[0] != 0xfc)
		return std::nullopt;
	const uint8_t version = b[1] >> 4;
	if (version == 2 && (b[2] & proto::kFlagLong) == 0)
		return Header{ static_cast<uint8_t>(b[1] & 15), b[2], get16(b, 3), get16(b, 5), true };
	if (b.size() < 11 || (version != 1 && version != 2))
		return std::nullopt;
	return Header{ static_cast<uint8_t>(b[1] & 15), b[2], get32(b, 3), get32(b, 7) };
}

/* ---- a child process whose pid we need (RSS, signal timing) --------------- */

class Child
{
public:
	Child(const std::string &tool, std::vector<std::string> args, const std::string &log)
	{
		args.insert(args.begin(), (kBin / tool).string());
		std::vector<char *> argv;
		for (auto &a : args)
			argv.push_back(a.data());
		argv.push_back(nullptr);
		posix_spawn_file_actions_t fa;
		posix_spawn_file_actions_init(&fa);
		posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
		posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
		if (posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ) != 0)
			pid_ = -1;
		posix_spawn_file_actions_destroy(&fa);
	}
	~Child()
	{
		if (pid_ > 0 && !exited_) {
			kill(pid_, SIGKILL);
			waitpid(pid_, nullptr, 0);
		}
	}
	Child(const Child &) = delete;
	Child &operator=(const Child &) = delete;

	pid_t pid() const { return pid_; }
	/* Whether it has exited (reaped now if so). */
	bool exited()
	{
		if (exited_ || pid_ <= 0)
			return true;
		int status = 0;
		if (waitpid(pid_, &status, WNOHANG) == pid_) {
			exited_ = true;
			code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
		}
		return exited_;
	}
	/* The exit code, or -1 when it is still running after `limit`. */
	int wait(Ms limit)
	{
		const auto end = SteadyClock::now() + limit;
		while (!exited() && SteadyClock::now() < end)
			std::this_thread::sleep_for(Ms(10));
		return exited_ ? code_ : -1;
	}
	void signal(int sig) { kill(pid_, sig); }
	/* A line of /proc/PID/status in kB (VmRSS, VmHWM), or -1. */
	long statusKb(const std::string &field) const
	{
		std::ifstream in("/proc/" + std::to_string(pid_) + "/status");
		std::string line;
		while (std::getline(in, line))
			if (line.rfind(field + ":", 0) == 0)
				return std::stol(line.substr(field.size() + 1));
		return -1;
	}

private:
	pid_t pid_ = -1;
	bool exited_ = false;
	int code_ = -1;
};

/* A port nobody on 127.0.0.1 holds right now, for UDP and TCP alike. */
inline uint16_t pickPort()
{
	for (int attempt = 0; attempt < 50; ++attempt) {
		const int u = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
		sockaddr_in a{};
		a.sin_family = AF_INET;
		a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
		socklen_t len = sizeof(a);
		bind(u, reinterpret_cast<sockaddr *>(&a), sizeof(a));
		getsockname(u, reinterpret_cast<sockaddr *>(&a), &len);
		const int t = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
		const bool tcpFree = bind(t, reinterpret_cast<sockaddr *>(&a), sizeof(a)) == 0;
		close(t);
		close(u);
		if (tcpFree)
			return ntohs(a.sin_port);
	}
	return static_cast<uint16_t>(freePort());
}

/* Polls `ready` every 20 ms until it holds or `limit` passed. */
inline bool waitUntil(const std::function<bool()> &ready, Ms limit)
{
	const auto end = SteadyClock::now() + limit;
	while (SteadyClock::now() < end) {
		if (ready())
			return true;
		std::this_thread::sleep_for(Ms(20));
	}
	return ready();
}

inline std::string readText(const fs::path &p)
{
	std::ifstream in(p);
	return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/* The session id the sender logs at start ("[net] session 0123abcd to ..."). */
inline std::optional<uint32_t> loggedSessionId(const fs::path &senderLog)
{
	const std::string text = readText(senderLog);
	const auto at = text.find("[net] session ");
	if (at == std::string::npos || text.size() < at + 22)
		return std::nullopt;
	return static_cast<uint32_t>(std::stoul(text.substr(at + 14, 8), nullptr, 16));
}

/* Frames in a y4m file so far, from its size (frames are written whole). */
inline std::size_t y4mFrameCount(const fs::path &p)
{
	std::ifstream in(p, std::ios::binary);
	std::string head;
	if (!std::getline(in, head))
		return 0;
	int w = 0, h = 0;
	if (std::sscanf(head.c_str(), "YUV4MPEG2 W%d H%d", &w, &h) != 2 || w <= 0 || h <= 0)
		return 0;
	std::error_code ec;
	const auto size = fs::file_size(p, ec);
	if (ec || size < head.size() + 1)
		return 0;
	const std::size_t frame = 6 + static_cast<std::size_t>(w) * h * 3 / 2;
	return (size - head.size() - 1) / frame;
}

/* Every file in `dir` (a test's own directory): a numbered y4m next to the first is a truncation avoided, or a split. */
inline std::vector<std::string> filesIn(const fs::path &dir, const std::string &ext)
{
	std::vector<std::string> names;
	for (const auto &e : fs::directory_iterator(dir))
		if (e.path().extension() == ext)
			names.push_back(e.path().filename().string());
	std::sort(names.begin(), names.end());
	return names;
}

/* ---- an attacker's UDP socket on 127.0.0.1, counting bytes per remote port both ways ---- */

class UdpPeer
{
public:
	using Handler = std::function<void(uint16_t fromPort, std::span<const uint8_t> bytes)>;

	explicit UdpPeer(uint16_t port = 0)
	{
		fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
		sockaddr_in a{};
		a.sin_family = AF_INET;
		a.sin_port = htons(port);
		a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
		if (fd_ < 0 || bind(fd_, reinterpret_cast<sockaddr *>(&a), sizeof(a)) != 0) {
			if (fd_ >= 0)
				close(fd_);
			fd_ = -1;
			return;
		}
		socklen_t len = sizeof(a);
		getsockname(fd_, reinterpret_cast<sockaddr *>(&a), &len);
		port_ = ntohs(a.sin_port);
	}
	~UdpPeer()
	{
		stop();
		if (fd_ >= 0)
			close(fd_);
	}
	UdpPeer(const UdpPeer &) = delete;
	UdpPeer &operator=(const UdpPeer &) = delete;

	bool ok() const { return fd_ >= 0; }
	uint16_t port() const { return port_; }

	void sendTo(uint16_t port, std::span<const uint8_t> bytes)
	{
		sockaddr_in a{};
		a.sin_family = AF_INET;
		a.sin_port = htons(port);
		a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
		if (sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<sockaddr *>(&a), sizeof(a)) >= 0) {
			std::lock_guard lock(mutex_);
			sent_[port] += bytes.size();
		}
	}

	/* One datagram (not while draining): its source port and bytes. */
	std::optional<std::pair<uint16_t, Bytes>> receive(Ms timeout)
	{
		pollfd p{ fd_, POLLIN, 0 };
		if (poll(&p, 1, static_cast<int>(timeout.count())) <= 0)
			return std::nullopt;
		return readOne();
	}

	/*
	 * Counts (and keeps) everything that arrives, on a thread of its own,
	 * until stop(); `handler` sees each datagram on that thread.
	 */
	void drain(Handler handler = {})
	{
		handler_ = std::move(handler);
		running_ = true;
		thread_ = std::thread([this] {
			while (running_) {
				pollfd p{ fd_, POLLIN, 0 };
				if (poll(&p, 1, 20) <= 0)
					continue;
				auto d = readOne();
				if (d && handler_)
					handler_(d->first, d->second);
			}
		});
	}
	void stop()
	{
		running_ = false;
		if (thread_.joinable())
			thread_.join();
	}

	uint64_t sentTo(uint16_t port) const
	{
		std::lock_guard lock(mutex_);
		auto it = sent_.find(port);
		return it == sent_.end() ? 0 : it->second;
	}
	uint64_t receivedFrom(uint16_t port) const
	{
		std::lock_guard lock(mutex_);
		auto it = received_.find(port);
		return it == received_.end() ? 0 : it->second;
	}
	uint64_t receivedTotal() const
	{
		std::lock_guard lock(mutex_);
		uint64_t n = 0;
		for (const auto &[port, bytes] : received_)
			n += bytes;
		return n;
	}
	/* What arrived, in order (at most the first 100000 datagrams), with when. */
	std::vector<std::pair<SteadyClock::time_point, Bytes>> datagrams() const
	{
		std::lock_guard lock(mutex_);
		return kept_;
	}

private:
	std::optional<std::pair<uint16_t, Bytes>> readOne()
	{
		Bytes buf(2048);
		sockaddr_in from{};
		socklen_t len = sizeof(from);
		const ssize_t n = recvfrom(fd_, buf.data(), buf.size(), 0, reinterpret_cast<sockaddr *>(&from), &len);
		if (n < 0)
			return std::nullopt;
		buf.resize(static_cast<std::size_t>(n));
		const uint16_t port = ntohs(from.sin_port);
		std::lock_guard lock(mutex_);
		received_[port] += buf.size();
		if (kept_.size() < 100000)
			kept_.emplace_back(SteadyClock::now(), buf);
		return std::make_pair(port, std::move(buf));
	}

	int fd_ = -1;
	uint16_t port_ = 0;
	mutable std::mutex mutex_;
	std::map<uint16_t, uint64_t> sent_, received_;
	std::vector<std::pair<SteadyClock::time_point, Bytes>> kept_;
	Handler handler_;
	std::atomic<bool> running_{ false };
	std::thread thread_;
};

/*
 * A transparent relay the sender sends to (port()), forwarding to the
 * receiver and the receiver's replies back, that reads what it relays: the
 * live session id, the newest sequence, the sender's own port, its SESSION.
 * To the receiver, the tap's forwarding socket *is* the sender's address,
 * so inject() speaks as the sender would from its own address (what an
 * attacker on the path, or one who spoofs the source, can do).
 */
class Tap
{
public:
	explicit Tap(uint16_t receiverPort) : receiverPort_(receiverPort)
	{
		thread_ = std::thread([this] { run(); });
	}
	~Tap()
	{
		running_ = false;
		if (thread_.joinable())
			thread_.join();
	}

	uint16_t port() const { return towardSender_.port(); }
	uint16_t forwardingPort() const { return towardReceiver_.port(); }

	struct Live {
		uint32_t session = 0;
		uint32_t newestSequence = 0;
		uint16_t senderPort = 0;
		Bytes sessionDatagram;
		uint64_t datagrams = 0;
	};
	std::optional<Live> live() const
	{
		std::lock_guard lock(mutex_);
		if (live_.datagrams == 0)
			return std::nullopt;
		return live_;
	}
	/* Datagrams relayed from the sender, once a SESSION went through. */
	bool sawSession() const
	{
		std::lock_guard lock(mutex_);
		return !live_.sessionDatagram.empty();
	}
	/* As the sender's address, to the receiver. */
	void inject(std::span<const uint8_t> bytes) { towardReceiver_.sendTo(receiverPort_, bytes); }

private:
	void run()
	{
		while (running_) {
			if (auto d = towardSender_.receive(Ms(5))) {
				auto h = peek(d->second);
				{
					std::lock_guard lock(mutex_);
					live_.senderPort = d->first;
					/* An on-path observer extends v2's short fields as a receiver does. */
					if (h && h->shortForm) {
						if (live_.datagrams == 0 || h->session != (live_.session & 0xffff))
							h.reset();
						else
							*h = Header{ h->type, h->flags, live_.session,
								     proto::extend16(static_cast<uint16_t>(h->sequence),
										     live_.newestSequence + 1) };
					}
					if (h) {
						if (live_.datagrams == 0 || h->session != live_.session ||
						    static_cast<int32_t>(h->sequence - live_.newestSequence) > 0)
							live_.newestSequence = h->sequence;
						live_.session = h->session;
						if (h->type == 1)
							live_.sessionDatagram = d->second;
						live_.datagrams++;
					}
				}
				towardReceiver_.sendTo(receiverPort_, d->second);
			}
			while (auto back = towardReceiver_.receive(Ms(0))) {
				uint16_t to = 0;
				{
					std::lock_guard lock(mutex_);
					to = live_.senderPort;
				}
				if (to)
					towardSender_.sendTo(to, back->second);
			}
		}
	}

	uint16_t receiverPort_;
	UdpPeer towardSender_, towardReceiver_;
	mutable std::mutex mutex_;
	Live live_;
	std::atomic<bool> running_{ true };
	std::thread thread_;
};

/* ---- TCP and HTTP from the attacker's side ---------------------------------- */

/* A connected (or connecting) TCP socket to 127.0.0.1:port, or -1. */
/* `from`: the local IPv4 address to connect from (another host on 127/8), 0 = the default. */
inline int tcpConnect(uint16_t port, bool block = true, int rcvbuf = 0, uint32_t from = 0)
{
	const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | (block ? 0 : SOCK_NONBLOCK), 0);
	if (fd < 0)
		return -1;
	if (rcvbuf > 0)
		setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof(rcvbuf));
	if (from != 0) {
		sockaddr_in local{};
		local.sin_family = AF_INET;
		local.sin_addr.s_addr = htonl(from);
		if (bind(fd, reinterpret_cast<sockaddr *>(&local), sizeof(local)) != 0) {
			close(fd);
			return -1;
		}
	}
	sockaddr_in a{};
	a.sin_family = AF_INET;
	a.sin_port = htons(port);
	a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	if (connect(fd, reinterpret_cast<sockaddr *>(&a), sizeof(a)) != 0 && errno != EINPROGRESS) {
		close(fd);
		return -1;
	}
	return fd;
}

/* Reads from fd until `enough` says so, the peer closes, or the time is up. */
inline std::string readUntil(int fd, const std::function<bool(const std::string &)> &enough, Ms limit)
{
	std::string got;
	const auto end = SteadyClock::now() + limit;
	while (SteadyClock::now() < end && !enough(got)) {
		pollfd p{ fd, POLLIN, 0 };
		const auto left = std::chrono::duration_cast<Ms>(end - SteadyClock::now()).count();
		if (poll(&p, 1, static_cast<int>(std::max<long>(left, 1))) <= 0)
			continue;
		char buf[8192];
		const ssize_t n = read(fd, buf, sizeof(buf));
		if (n <= 0)
			break;
		got.append(buf, static_cast<std::size_t>(n));
	}
	return got;
}

inline void sendAll(int fd, const std::string &s)
{
	std::size_t off = 0;
	while (off < s.size()) {
		const ssize_t n = ::send(fd, s.data() + off, s.size() - off, MSG_NOSIGNAL);
		if (n <= 0)
			return;
		off += static_cast<std::size_t>(n);
	}
}

/* The status code of an HTTP response head, or 0. */
inline int httpStatus(const std::string &response)
{
	int code = 0;
	if (std::sscanf(response.c_str(), "HTTP/1.%*d %d", &code) != 1)
		return 0;
	return code;
}

} /* namespace facewire_test::forge */
