/* SPDX-License-Identifier: MIT */
/* createSink: every scheme parses, every bad spec says what is wrong. */
#include <gtest/gtest.h>

#include "facewire/receiver/sink_factory.h"

using namespace facewire::receiver;

namespace {

std::string errorOf(const std::string &spec)
{
	auto r = createSink(spec);
	return r ? std::string() : r.error();
}

} /* namespace */

TEST(SinkFactory, EverySchemeParses)
{
	for (const char *spec : { "y4m:/tmp/x.y4m", "y4m:-", "video:/tmp/x.mp4", "video:out.mkv", "png:/tmp/frames",
				  "http://127.0.0.1:8080", "http://127.0.0.1:0/", "http://localhost:9000", "http://[::1]:8080" }) {
		auto r = createSink(spec);
		ASSERT_TRUE(r) << spec << ": " << r.error();
		EXPECT_FALSE((*r)->describe().empty());
	}
	EXPECT_EQ((*createSink("y4m:-"))->describe(), "y4m:- (stdout)");
	EXPECT_EQ((*createSink("png:/tmp/frames"))->describe(), "png:/tmp/frames");
	EXPECT_EQ((*createSink("http://127.0.0.1:8080"))->describe(), "http://127.0.0.1:8080");
}

TEST(SinkFactory, BadSpecsSayWhy)
{
	EXPECT_NE(errorOf("foo:/x").find("unknown sink 'foo'"), std::string::npos);
	EXPECT_NE(errorOf("nocolon").find("SCHEME:TARGET"), std::string::npos);
	EXPECT_NE(errorOf("").find("SCHEME:TARGET"), std::string::npos);
	EXPECT_NE(errorOf("y4m:").find("empty path"), std::string::npos);
	EXPECT_NE(errorOf("png:").find("empty path"), std::string::npos);
	EXPECT_NE(errorOf("video:").find("empty path"), std::string::npos);
	EXPECT_NE(errorOf("video:/tmp/x.txt").find("extension"), std::string::npos);
	EXPECT_NE(errorOf("http://127.0.0.1:99999").find("bad port"), std::string::npos);
	EXPECT_NE(errorOf("http://127.0.0.1:80x").find("bad port"), std::string::npos);
	EXPECT_NE(errorOf("http://127.0.0.1:").find("bad port"), std::string::npos);
	EXPECT_NE(errorOf("http://127.0.0.1").find("HOST:PORT"), std::string::npos);
	EXPECT_NE(errorOf("http:127.0.0.1:80").find("HOST:PORT"), std::string::npos);
	EXPECT_NE(errorOf("http://0.0.0.0:8080").find("not a loopback"), std::string::npos);
	EXPECT_NE(errorOf("http://192.168.1.2:8080").find("not a loopback"), std::string::npos);
	EXPECT_NE(errorOf("https://127.0.0.1:8080").find("reverse proxy"), std::string::npos);
	EXPECT_NE(errorOf("v4l2:/dev/video-facewire-absent").find("no such device"), std::string::npos);
	EXPECT_NE(errorOf("v4l2:/tmp").find("not a device node"), std::string::npos);
	EXPECT_NE(errorOf("v4l2:").find("empty path"), std::string::npos);
	/* Every error names the spec it is about. */
	EXPECT_NE(errorOf("foo:/x").find("foo:/x"), std::string::npos);
}

TEST(SinkFactory, HttpOptions)
{
	const std::string token = "0123456789abcdefGH";
	for (const std::string &spec : std::vector<std::string>{
		     "http://127.0.0.1:8080?token=" + token, "http://127.0.0.1:8080/?host=preview.example.org",
		     "http://localhost:0?host=preview.example.org&host=proxy.example.org:443&token=" + token,
		     "http://0.0.0.0:8080?host=preview.example.org&token=" + token, "http://[::]:8080?token=" + token,
		     "http://192.168.1.2:8080?token=" + token }) {
		auto r = createSink(spec);
		ASSERT_TRUE(r) << spec << ": " << r.error();
		EXPECT_EQ((*r)->describe().find(token), std::string::npos) << "describe() is logged: no token in it";
	}
	EXPECT_EQ((*createSink("http://0.0.0.0:8080?token=" + token))->describe(), "http://0.0.0.0:8080");
	EXPECT_EQ((*createSink("http://[::1]:8080"))->describe(), "http://[::1]:8080");

	EXPECT_NE(errorOf("http://0.0.0.0:8080").find("needs a token"), std::string::npos);
	EXPECT_NE(errorOf("http://0.0.0.0:8080?host=preview.example.org").find("needs a token"), std::string::npos);
	EXPECT_NE(errorOf("http://127.0.0.1:8080?foo=1").find("unknown option 'foo'"), std::string::npos);
	EXPECT_NE(errorOf("http://127.0.0.1:8080?Token=" + token).find("unknown option 'Token'"), std::string::npos);
	EXPECT_NE(errorOf("http://127.0.0.1:8080?token=").find("needs a value"), std::string::npos);
	EXPECT_NE(errorOf("http://127.0.0.1:8080?token").find("needs a value"), std::string::npos);
	EXPECT_NE(errorOf("http://127.0.0.1:8080?host=").find("needs a value"), std::string::npos);
	EXPECT_NE(errorOf("http://127.0.0.1:8080?").find("empty options"), std::string::npos);
	EXPECT_NE(errorOf("http://127.0.0.1:8080?token=SECRET").find("at least 16"), std::string::npos);
	EXPECT_NE(errorOf("http://127.0.0.1:8080?token=" + token + "%20").find("only letters"), std::string::npos);
	EXPECT_NE(errorOf("http://127.0.0.1:8080?token=" + token + "&token=" + token).find("twice"), std::string::npos);
	EXPECT_NE(errorOf("http://127.0.0.1:8080?host=evil.example/x").find("bad host name"), std::string::npos);
	EXPECT_NE(errorOf("http://127.0.0.1:8080?host=a.example:99999").find("bad host name"), std::string::npos);
	EXPECT_NE(errorOf("http://example.org:8080?token=" + token).find("not an IP address"), std::string::npos);
	EXPECT_NE(errorOf("http://127.0.0.1:8080?foo=1").find("http://127.0.0.1:8080?foo=1"), std::string::npos);
}
