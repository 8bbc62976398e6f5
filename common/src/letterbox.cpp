/* SPDX-License-Identifier: MIT */
/* letterbox: scale to fit, centre, black bars. */
#include "facewire/common/letterbox.h"

#include <algorithm>
#include <cstdint>

#include <opencv2/imgproc.hpp>

namespace facewire::common {

cv::Rect letterboxRect(cv::Size source, cv::Size target)
{
	if (source.width <= 0 || source.height <= 0 || target.width <= 0 || target.height <= 0)
		return {};
	/* Integer cross-multiplication decides which side touches, so equal aspects give the whole target exactly. */
	const int64_t sw = source.width, sh = source.height, tw = target.width, th = target.height;
	int64_t w, h;
	if (sw * th >= tw * sh) {
		w = tw;
		h = (sh * tw + sw / 2) / sw;
	} else {
		h = th;
		w = (sw * th + sh / 2) / sh;
	}
	w = std::clamp<int64_t>(w, 1, tw);
	h = std::clamp<int64_t>(h, 1, th);
	return { static_cast<int>((tw - w) / 2), static_cast<int>((th - h) / 2), static_cast<int>(w),
		 static_cast<int>(h) };
}

void letterbox(const cv::Mat &src, cv::Size target, cv::Mat &out)
{
	const cv::Rect r = letterboxRect(src.size(), target);
	if (src.empty() || src.dims != 2 || r.empty()) {
		out.release();
		return;
	}
	if (src.size() == target) {
		src.copyTo(out);
		return;
	}
	/* A depth cv::resize does not take would throw; this runs per frame, so it becomes an empty result. */
	try {
		out.create(target, src.type());
		out.setTo(cv::Scalar::all(0));
		cv::Mat inner = out(r);
		const bool down = r.area() < src.size().area();
		cv::resize(src, inner, r.size(), 0, 0, down ? cv::INTER_AREA : cv::INTER_LINEAR);
	} catch (const cv::Exception &) {
		out.release();
	}
}

cv::Mat letterbox(const cv::Mat &src, cv::Size target)
{
	cv::Mat out;
	letterbox(src, target, out);
	return out;
}

} /* namespace facewire::common */
