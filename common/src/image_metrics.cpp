/* SPDX-License-Identifier: MIT */
/* Image quality metrics: MSE1/4/9, GLCM differences, PSNR, SSIM. */
#include "facewire/common/image_metrics.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace facewire::common {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/* rgb2gray's coefficients, see the header. */
constexpr double kGreyR = 0.298936021293775;
constexpr double kGreyG = 0.587043074451121;
constexpr double kGreyB = 0.114020904255103;

/* BT.601 luma scaled by 255000 so that every term is an integer. */
constexpr std::int32_t kLumaScale = 255000;
constexpr std::int32_t kLumaR = 65481, kLumaG = 128553, kLumaB = 24966;
constexpr std::int32_t kLumaOffset = 16 * kLumaScale + kLumaScale / 2;

constexpr double kSsimSigma = 1.5;
constexpr double kSsimC1 = (0.01 * 255) * (0.01 * 255);
constexpr double kSsimC2 = (0.03 * 255) * (0.03 * 255);

bool sameShape(const cv::Mat &a, const cv::Mat &b)
{
	return !a.empty() && a.size() == b.size() && a.type() == b.type() &&
	       a.depth() == CV_8U;
}

/* Round half away from zero for non-negative x, exactly (x - floor(x) is exact here). */
inline int roundHalfUp(double x)
{
	const int i = static_cast<int>(x);
	return i + (x - i >= 0.5 ? 1 : 0);
}

struct GreyTables {
	std::array<double, 256> r, g, b;
	GreyTables()
	{
		for (int v = 0; v < 256; ++v) {
			r[v] = kGreyR * v;
			g[v] = kGreyG * v;
			b[v] = kGreyB * v;
		}
	}
};

struct LumaTables {
	std::array<std::int32_t, 256> r, g, b;
	LumaTables()
	{
		for (int v = 0; v < 256; ++v) {
			r[v] = kLumaR * v;
			g[v] = kLumaG * v;
			b[v] = kLumaB * v;
		}
	}
};

/*
 * Sum over tiles of (sum of a - b inside the tile)^2, in exact integers;
 * with block 1 this is the plain sum of squared differences.
 */
double blockSquaredSums(const cv::Mat &a, const cv::Mat &b, int block, std::int64_t &tiles)
{
	const int channels = a.channels();
	const int tilesX = a.cols / block, tilesY = a.rows / block;
	tiles = static_cast<std::int64_t>(tilesX) * tilesY * channels;
	if (tiles == 0)
		return 0.0;

	const int width = tilesX * block * channels;
	std::vector<std::int32_t> columns(width);
	std::int64_t total = 0;
	for (int ty = 0; ty < tilesY; ++ty) {
		std::fill(columns.begin(), columns.end(), 0);
		for (int r = 0; r < block; ++r) {
			const std::uint8_t *pa = a.ptr<std::uint8_t>(ty * block + r);
			const std::uint8_t *pb = b.ptr<std::uint8_t>(ty * block + r);
			for (int x = 0; x < width; ++x)
				columns[x] += static_cast<int>(pa[x]) - static_cast<int>(pb[x]);
		}
		for (int tx = 0; tx < tilesX; ++tx) {
			for (int c = 0; c < channels; ++c) {
				std::int64_t s = 0;
				for (int k = 0; k < block; ++k)
					s += columns[(tx * block + k) * channels + c];
				total += s * s;
			}
		}
	}
	return static_cast<double>(total);
}

/*
 * Scratch planes for ssimPlane. Fresh 1 MB planes per call cost more in page
 * faults than the filtering itself (measured 8 ms against 1.5 ms at 512x512),
 * so each thread keeps its own and create() reuses them while sizes match.
 */
struct SsimWorkspace {
	cv::Mat a, b, product, muA, muB, eAA, eBB, eAB;
};

double ssimPlane(const cv::Mat &a8, const cv::Mat &b8)
{
	const int h = a8.rows, w = a8.cols;
	if (h < kSsimWindow || w < kSsimWindow)
		return kNaN;

	static const cv::Mat kernel = cv::getGaussianKernel(kSsimWindow, kSsimSigma, CV_32F);
	thread_local SsimWorkspace ws;

	/*
	 * Only the "valid" part of each filtered map is read, so the border
	 * rule never matters; filtering the whole plane costs ~4% more than
	 * the valid part and keeps OpenCV's vectorised path.
	 */
	const auto blur = [](const cv::Mat &src, cv::Mat &dst) {
		cv::sepFilter2D(src, dst, CV_32F, kernel, kernel, cv::Point(-1, -1), 0,
				cv::BORDER_REPLICATE);
	};
	a8.convertTo(ws.a, CV_32F);
	b8.convertTo(ws.b, CV_32F);
	blur(ws.a, ws.muA);
	blur(ws.b, ws.muB);
	cv::multiply(ws.a, ws.a, ws.product);
	blur(ws.product, ws.eAA);
	cv::multiply(ws.b, ws.b, ws.product);
	blur(ws.product, ws.eBB);
	cv::multiply(ws.a, ws.b, ws.product);
	blur(ws.product, ws.eAB);
	const cv::Mat &muA = ws.muA, &muB = ws.muB, &eAA = ws.eAA, &eBB = ws.eBB, &eAB = ws.eAB;

	constexpr int kHalf = kSsimWindow / 2;
	double sum = 0.0;
	for (int y = kHalf; y < h - kHalf; ++y) {
		const float *ma = muA.ptr<float>(y), *mb = muB.ptr<float>(y);
		const float *saa = eAA.ptr<float>(y), *sbb = eBB.ptr<float>(y);
		const float *sab = eAB.ptr<float>(y);
		double rowSum = 0.0;
		for (int x = kHalf; x < w - kHalf; ++x) {
			const float mab = ma[x] * mb[x];
			const float ma2 = ma[x] * ma[x], mb2 = mb[x] * mb[x];
			const float varA = saa[x] - ma2, varB = sbb[x] - mb2;
			const float cov = sab[x] - mab;
			const float num = (2.0f * mab + static_cast<float>(kSsimC1)) *
					  (2.0f * cov + static_cast<float>(kSsimC2));
			const float den = (ma2 + mb2 + static_cast<float>(kSsimC1)) *
					  (varA + varB + static_cast<float>(kSsimC2));
			rowSum += num / den;
		}
		sum += rowSum;
	}
	const double count = static_cast<double>(h - 2 * kHalf) * (w - 2 * kHalf);
	return sum / count;
}

/*
 * rgb2gray and BT.601 luma of a BGR 8UC3 image in one pass over it, into
 * planes that are reused when they already have the right size.
 */
template<bool kGrey, bool kLuma>
void convertRows(const cv::Mat &bgr, cv::Mat *grey, cv::Mat *luma)
{
	static const GreyTables g;
	static const LumaTables l;
	for (int y = 0; y < bgr.rows; ++y) {
		const std::uint8_t *src = bgr.ptr<std::uint8_t>(y);
		std::uint8_t *dg = kGrey ? grey->ptr<std::uint8_t>(y) : nullptr;
		std::uint8_t *dl = kLuma ? luma->ptr<std::uint8_t>(y) : nullptr;
		for (int x = 0; x < bgr.cols; ++x, src += 3) {
			const int b = src[0], gr = src[1], r = src[2];
			if constexpr (kGrey) {
				/* MATLAB's order of summation: R, then G, then B. */
				const int i = roundHalfUp(g.r[r] + g.g[gr] + g.b[b]);
				dg[x] = static_cast<std::uint8_t>(i > 255 ? 255 : i);
			}
			if constexpr (kLuma) {
				/* At most 235: always fits a byte. */
				const std::int32_t v = kLumaOffset + l.r[r] + l.g[gr] + l.b[b];
				dl[x] = static_cast<std::uint8_t>(v / kLumaScale);
			}
		}
	}
}

void greyAndLuma(const cv::Mat &bgr, cv::Mat *grey, cv::Mat *luma)
{
	if (grey)
		grey->create(bgr.size(), CV_8UC1);
	if (luma)
		luma->create(bgr.size(), CV_8UC1);
	if (grey && luma)
		convertRows<true, true>(bgr, grey, luma);
	else if (grey)
		convertRows<true, false>(bgr, grey, luma);
	else if (luma)
		convertRows<false, true>(bgr, grey, luma);
}

FrameMetrics nanMetrics()
{
	return { kNaN, kNaN, kNaN, kNaN, kNaN, kNaN, kNaN, kNaN, kNaN, kNaN, kNaN, kNaN };
}

} /* namespace */

cv::Mat toGrey(const cv::Mat &bgr)
{
	if (bgr.type() == CV_8UC1)
		return bgr;
	if (bgr.type() != CV_8UC3)
		return {};
	cv::Mat grey;
	greyAndLuma(bgr, &grey, nullptr);
	return grey;
}

cv::Mat toLuma(const cv::Mat &bgr)
{
	if (bgr.type() == CV_8UC1)
		return bgr;
	if (bgr.type() != CV_8UC3)
		return {};
	cv::Mat luma;
	greyAndLuma(bgr, nullptr, &luma);
	return luma;
}

double mse(const cv::Mat &a, const cv::Mat &b)
{
	if (!sameShape(a, b))
		return kNaN;
	/* L2SQR over 8-bit data is summed in integers by OpenCV: exact. */
	const double sse = cv::norm(a, b, cv::NORM_L2SQR);
	return sse / (static_cast<double>(a.total()) * a.channels());
}

double mseBlockMeans(const cv::Mat &a, const cv::Mat &b, int block)
{
	if (!sameShape(a, b) || block < 1)
		return kNaN;
	std::int64_t tiles = 0;
	const double total = blockSquaredSums(a, b, block, tiles);
	if (tiles == 0)
		return kNaN;
	const double n = static_cast<double>(block) * block;
	/* Tile mean difference = tile sum / n, squared: sum^2 / n^2. */
	return total / (n * n) / static_cast<double>(tiles);
}

double psnrFromMse(double mse, double peak)
{
	constexpr double kCapDb = 100.0;
	if (std::isnan(mse))
		return kNaN;
	if (mse <= 0.0)
		return kCapDb;
	return std::min(kCapDb, 10.0 * std::log10(peak * peak / mse));
}

double psnr(const cv::Mat &a, const cv::Mat &b)
{
	return psnrFromMse(mse(a, b));
}

double ssim(const cv::Mat &a, const cv::Mat &b)
{
	if (!sameShape(a, b))
		return kNaN;
	if (a.channels() == 1)
		return ssimPlane(a, b);

	std::vector<cv::Mat> pa, pb;
	cv::split(a, pa);
	cv::split(b, pb);
	double sum = 0.0;
	for (std::size_t c = 0; c < pa.size(); ++c)
		sum += ssimPlane(pa[c], pb[c]);
	return sum / static_cast<double>(pa.size());
}

ReferenceFrame makeReferenceFrame(const cv::Mat &bgr)
{
	ReferenceFrame ref;
	ref.bgr = bgr;
	if (bgr.type() == CV_8UC3)
		greyAndLuma(bgr, &ref.grey, &ref.luma);
	ref.glcm = glcmProperties(ref.grey);
	return ref;
}

FrameMetrics compareFrames(const ReferenceFrame &input, const cv::Mat &output, const cv::Rect &faceBox)
{
	if (input.bgr.type() != CV_8UC3 || !sameShape(input.bgr, output) ||
	    input.grey.size() != output.size() || input.luma.size() != output.size())
		return nanMetrics();

	/* Per-thread planes: fresh ones per frame cost page faults (see SsimWorkspace). */
	thread_local cv::Mat grey, luma;
	greyAndLuma(output, &grey, &luma);

	FrameMetrics m;
	m.mse1 = mse(input.grey, grey);
	m.mse4 = mseBlockMeans(input.grey, grey, 2);
	m.mse9 = mseBlockMeans(input.grey, grey, 3);

	const GlcmProperties g = glcmProperties(grey);
	m.dEnergy = std::abs(input.glcm.energy - g.energy);
	m.dCorrelation = std::abs(input.glcm.correlation - g.correlation);
	m.dContrast = std::abs(input.glcm.contrast - g.contrast);
	m.dHomogeneity = std::abs(input.glcm.homogeneity - g.homogeneity);

	m.psnrDb = psnr(input.bgr, output);
	m.psnrYDb = psnr(input.luma, luma);

	const cv::Rect face = faceBox & cv::Rect(0, 0, output.cols, output.rows);
	if (face.empty()) {
		m.psnrFaceDb = kNaN;
		m.psnrFaceYDb = kNaN;
	} else {
		m.psnrFaceDb = psnr(input.bgr(face), output(face));
		m.psnrFaceYDb = psnr(input.luma(face), luma(face));
	}

	m.ssim = ssim(input.luma, luma);
	return m;
}

FrameMetrics compareFrames(const cv::Mat &input, const cv::Mat &output, const cv::Rect &faceBox)
{
	if (input.type() != CV_8UC3 || !sameShape(input, output))
		return nanMetrics();
	return compareFrames(makeReferenceFrame(input), output, faceBox);
}

} /* namespace facewire::common */
