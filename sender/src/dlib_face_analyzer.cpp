/* SPDX-License-Identifier: MIT */
/* FaceAnalyzer over dlib: HOG detection, 68-point shape predictor, tracking, iris locator. */
#include "facewire/sender/dlib_face_analyzer.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <vector>

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/opencv/cv_image.h>
#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "facewire/common/log.h"
#include "facewire/sender/iris_locator.h"

namespace facewire::sender {

namespace {

using common::FeatureVector;
using common::Point;

/*
 * Box the HOG detector would give for a face, from the extent (w, h, centre) of
 * its 68 landmarks: least squares over 507 detections (1/2 scale, every 4th of
 * the first 400 frames of the six clips). Residual 4-7% of the box width, the
 * detector's own scale quantisation; the predictor is trained on that noise.
 */
constexpr float kBoxFromWidth = 0.805f;
constexpr float kBoxFromHeight = 0.277f;
constexpr float kBoxCentreYFromHeight = -0.187f;
constexpr float kBoxCentreYFromWidth = 0.113f;
/* The verification region: the tracked box grown by this around its centre. */
constexpr float kVerifyRegionGrowth = 1.6f;
/* Intersection over union of the verifying detection and the tracked box
 * under which the track has drifted; detector boxes alone vary by ~0.7-1. */
constexpr double kMinVerifyOverlap = 0.4;
/* Side of the face thumbnails compared between frames. */
constexpr int kThumbnailSize = 16;
/* Mean grey-level change of the thumbnail that triggers a verification at
 * once. On the six clips the change is 1-6 levels a frame (median), up to 29
 * on fast head moves; a trigger then costs only one cheap verification. */
constexpr double kMaxAppearanceChange = 30.0;
/* Plausible face geometry, in inter-ocular distances: landmark extent, and
 * the distance from the eyes' midpoint to the mouth's centre (frontal ~1.1). */
constexpr float kMinExtentIod = 1.2f, kMaxExtentIod = 4.5f;
constexpr float kMinMouthIod = 0.5f, kMaxMouthIod = 2.2f;
/* The mouth lies across the eye axis: |cos| of the angle between them under this. */
constexpr float kMaxMouthAxisCos = 0.5f;
/* 68 (x, y) pairs in the model. */
constexpr long kModelShapeSize = 2 * static_cast<long>(common::kDlibPointCount);

enum class Verdict { Ok, OutsideFrame, IodJump, Collapsed, Misshapen };

const char *verdictName(Verdict v)
{
	switch (v) {
	case Verdict::Ok: return "ok";
	case Verdict::OutsideFrame: return "landmarks outside the frame";
	case Verdict::IodJump: return "inter-ocular distance jump";
	case Verdict::Collapsed: return "shape collapsed";
	case Verdict::Misshapen: return "implausible face geometry";
	}
	return "?";
}

/*
 * dlib's shape_predictor with the same model file and the same cascade, but
 * keeping the landmark positions as floats: dlib rounds them to integer
 * pixels when it builds its full_object_detection. Sub-pixel output is free
 * this way, and the model layout is checked before use.
 */
class FloatShapePredictor
{
public:
	/* Throws (dlib::serialization_error, std::bad_alloc) on a bad file: startup only. */
	void load(const std::string &path)
	{
		std::ifstream in(path, std::ios::binary);
		if (!in)
			throw std::runtime_error("cannot open the file");
		int version = 0;
		dlib::deserialize(version, in);
		if (version != 1)
			throw std::runtime_error(fmt::format("unknown shape predictor version {}", version));
		dlib::deserialize(initialShape_, in);
		dlib::deserialize(forests_, in);
		dlib::deserialize(anchorIdx_, in);
		dlib::deserialize(deltas_, in);
		validate();
	}

	void fit(const dlib::cv_image<unsigned char> &img, const dlib::rectangle &rect, FeatureVector &out)
	{
		shape_ = initialShape_;
		for (std::size_t iter = 0; iter < forests_.size(); ++iter) {
			dlib::impl::extract_feature_pixel_values(img, rect, shape_, initialShape_, anchorIdx_[iter],
								 deltas_[iter], features_);
			unsigned long leaf;
			for (const auto &tree : forests_[iter])
				shape_ += tree(features_, leaf);
		}
		const dlib::point_transform_affine toImage = dlib::impl::unnormalizing_tform(rect);
		for (std::size_t i = 0; i < common::kDlibPointCount; ++i) {
			const dlib::vector<double, 2> p = toImage(dlib::impl::location(shape_, i));
			out[i] = Point(static_cast<float>(p.x()), static_cast<float>(p.y()));
		}
	}

private:
	/* The cascade indexes by these values unchecked: refuse a model that would go out of bounds. */
	void validate() const
	{
		if (initialShape_.size() != kModelShapeSize)
			throw std::runtime_error(fmt::format("model has {} coordinates, not a 68-point model",
							     initialShape_.size()));
		if (forests_.empty() || forests_.size() != anchorIdx_.size() || forests_.size() != deltas_.size())
			throw std::runtime_error("model cascade sizes disagree");
		for (std::size_t iter = 0; iter < forests_.size(); ++iter) {
			const std::size_t features = deltas_[iter].size();
			if (anchorIdx_[iter].size() != features)
				throw std::runtime_error("model feature tables disagree");
			for (unsigned long a : anchorIdx_[iter])
				if (a >= common::kDlibPointCount)
					throw std::runtime_error("model anchor out of range");
			for (const auto &tree : forests_[iter]) {
				const std::size_t leaves = tree.leaf_values.size();
				if (leaves == 0 || (leaves & (leaves - 1)) || tree.splits.size() + 1 != leaves)
					throw std::runtime_error("model tree is not a full binary tree");
				for (const auto &s : tree.splits)
					if (s.idx1 >= features || s.idx2 >= features)
						throw std::runtime_error("model split feature out of range");
				for (const auto &leaf : tree.leaf_values)
					if (leaf.size() != kModelShapeSize)
						throw std::runtime_error("model leaf size mismatch");
			}
		}
	}

	dlib::matrix<float, 0, 1> initialShape_;
	std::vector<std::vector<dlib::impl::regression_tree>> forests_;
	std::vector<std::vector<unsigned long>> anchorIdx_;
	std::vector<std::vector<dlib::vector<float, 2>>> deltas_;
	/* Per-frame scratch, kept to avoid allocations. */
	dlib::matrix<float, 0, 1> shape_;
	std::vector<float> features_;
};

class DlibFaceAnalyzer : public FaceAnalyzer
{
public:
	explicit DlibFaceAnalyzer(const DlibAnalyzerConfig &config)
		: config_(config), detector_(dlib::get_frontal_face_detector())
	{
	}

	DlibFaceAnalyzer(const DlibFaceAnalyzer &) = delete;
	DlibFaceAnalyzer &operator=(const DlibFaceAnalyzer &) = delete;

	void loadModel() { predictor_.load(config_.modelPath); }

	AnalysisResult analyze(const cv::Mat &bgr) override
	{
		/* dlib may throw std::bad_alloc; it must not cross the per-frame path. */
		try {
			return analyzeFrame(bgr);
		} catch (const std::exception &e) {
			FW_LOG(Analysis, error, "analysis failed: {}", e.what());
		}
		reset();
		return {};
	}

	void reset() override
	{
		tracking_ = false;
		previousThumb_.release();
		framesSinceVerify_ = 0;
	}

private:
	AnalysisResult analyzeFrame(const cv::Mat &frame)
	{
		AnalysisResult result;
		if (frame.empty())
			return result;
		if (frame.type() == CV_8UC3) {
			cv::cvtColor(frame, grey_, cv::COLOR_BGR2GRAY);
		} else if (frame.type() == CV_8UC1) {
			frame.copyTo(grey_);
		} else {
			FW_LOG(Analysis, warn, "unsupported frame type {}", frame.type());
			return result;
		}
		const dlib::cv_image<unsigned char> image(grey_);

		bool fitted = false;
		if (tracking_) {
			result.faceBox = boxFromLandmarks(previous_);
			bool verifyNow = ++framesSinceVerify_ >= config_.verifyInterval && config_.verifyInterval > 0;
			/* The predictor fits a plausible mean face to anything, even a
			 * blank wall: a sudden change of what the box holds (a cut, an
			 * occlusion, the face gone) is checked at once, not frames later. */
			thumbnail(result.faceBox, thumb_);
			if (thumb_.empty() || previousThumb_.empty()) {
				verifyNow = true;
			} else {
				const double change = cv::norm(thumb_, previousThumb_, cv::NORM_L1) / thumb_.total();
				if (change > kMaxAppearanceChange) {
					FW_LOG(Analysis, debug, "face box content changed by {:.1f} levels", change);
					verifyNow = true;
				}
			}
			if (verifyNow) {
				framesSinceVerify_ = 0;
				if (!verify(result.faceBox)) {
					FW_LOG(Analysis, debug, "verification found no face at the tracked box");
					tracking_ = false;
				}
			}
			if (tracking_) {
				fitBox(image, result.faceBox, result.points);
				const Verdict v = check(result.points, true);
				if (v == Verdict::Ok)
					fitted = true;
				else
					FW_LOG(Analysis, debug, "tracking lost: {}", verdictName(v));
			}
		}

		if (!fitted) {
			result.detectorRan = true;
			tracking_ = false;
			std::optional<cv::Rect> box = detect();
			if (!box)
				return result;
			result.faceBox = *box;
			thumbnail(result.faceBox, thumb_);
			fitBox(image, result.faceBox, result.points);
			const Verdict v = check(result.points, false);
			if (v != Verdict::Ok) {
				FW_LOG(Analysis, debug, "detected face rejected: {}", verdictName(v));
				return result;
			}
		}

		result.faceFound = true;
		std::swap(previousThumb_, thumb_);
		locateIrises(result);
		previous_ = result.points;
		previousIod_ = common::interOcularDistance(result.points);
		if (!tracking_) {
			tracking_ = config_.track;
			framesSinceVerify_ = 0;
		}
		return result;
	}

	void fitBox(const dlib::cv_image<unsigned char> &image, const cv::Rect &box, FeatureVector &points)
	{
		const dlib::rectangle rect(box.x, box.y, box.x + box.width - 1, box.y + box.height - 1);
		predictor_.fit(image, rect, points);
	}

	/* A tiny grey image of what the box holds, the part inside the frame. */
	void thumbnail(const cv::Rect &box, cv::Mat &out) const
	{
		const cv::Rect inside = box & cv::Rect(0, 0, grey_.cols, grey_.rows);
		if (inside.width < kThumbnailSize || inside.height < kThumbnailSize) {
			out.release();
			return;
		}
		cv::resize(grey_(inside), out, cv::Size(kThumbnailSize, kThumbnailSize), 0, 0, cv::INTER_AREA);
	}

	void locateIrises(AnalysisResult &result) const
	{
		for (int eye = 0; eye < 2; ++eye) {
			const bool left = eye == 0;
			const std::size_t index = left ? common::kIrisLeft : common::kIrisRight;
			bool found = false;
			if (config_.locateIrises)
				result.points[index] = locateIris(grey_, result.points, left, &found);
			else
				result.points[index] = common::eyeCentre(result.points, left);
			result.irisFound[eye] = found;
		}
	}

	/* The detector's box for the landmarks' face (see kBoxFromWidth). */
	static cv::Rect boxFromLandmarks(const FeatureVector &fv)
	{
		const cv::Rect2f ext = common::landmarkBox(fv);
		const float size = kBoxFromWidth * ext.width + kBoxFromHeight * ext.height;
		const float cx = ext.x + ext.width / 2;
		const float cy = ext.y + ext.height / 2 + kBoxCentreYFromHeight * ext.height +
				 kBoxCentreYFromWidth * ext.width;
		const int side = std::max(1, static_cast<int>(std::lround(size)));
		return { static_cast<int>(std::lround(cx - (size - 1) / 2)),
			 static_cast<int>(std::lround(cy - (size - 1) / 2)), side, side };
	}

	/* Runs HOG on the grey frame scaled by `scale`; the largest face, in frame pixels. */
	std::optional<cv::Rect> detectAt(const cv::Mat &grey, double scale)
	{
		const cv::Mat *img = &grey;
		if (scale != 1.0) {
			cv::resize(grey, small_, cv::Size(), scale, scale, scale < 1.0 ? cv::INTER_AREA : cv::INTER_LINEAR);
			img = &small_;
		}
		const std::vector<dlib::rectangle> faces = detector_(dlib::cv_image<unsigned char>(*img));
		if (faces.empty())
			return std::nullopt;
		const auto largest = std::max_element(faces.begin(), faces.end(),
						      [](const auto &a, const auto &b) { return a.area() < b.area(); });
		/* Pixel edges scale, not pixel centres: right edge (r + 1) / s. */
		const double inv = 1.0 / scale;
		const int l = static_cast<int>(std::lround(largest->left() * inv));
		const int t = static_cast<int>(std::lround(largest->top() * inv));
		const int r = static_cast<int>(std::lround((largest->right() + 1) * inv));
		const int b = static_cast<int>(std::lround((largest->bottom() + 1) * inv));
		return cv::Rect(l, t, std::max(1, r - l), std::max(1, b - t));
	}

	std::optional<cv::Rect> detect()
	{
		std::optional<cv::Rect> box = detectAt(grey_, config_.detectScale);
		if (!box && config_.fallbackDetectScale > 0 && config_.fallbackDetectScale != config_.detectScale)
			box = detectAt(grey_, config_.fallbackDetectScale);
		return box;
	}

	/* Cheap HOG run on a region around the tracked box, downscaled so the face is ~verifyFaceSize. */
	bool verify(const cv::Rect &box)
	{
		const float grow = (kVerifyRegionGrowth - 1) / 2;
		cv::Rect region(box.x - static_cast<int>(box.width * grow), box.y - static_cast<int>(box.height * grow),
				static_cast<int>(box.width * kVerifyRegionGrowth),
				static_cast<int>(box.height * kVerifyRegionGrowth));
		region &= cv::Rect(0, 0, grey_.cols, grey_.rows);
		if (region.area() <= 0)
			return false;
		const double scale = std::min(1.0, static_cast<double>(config_.verifyFaceSize) / box.width);
		std::optional<cv::Rect> found = detectAt(grey_(region), scale);
		if (!found)
			return false;
		/* The detection must be the tracked face, not another one in the region,
		 * and the tracked box must not have slid off it. */
		const cv::Rect detected = *found + region.tl();
		const double overlap = (detected & box).area();
		const double together = static_cast<double>(detected.area()) + box.area() - overlap;
		return overlap >= kMinVerifyOverlap * together;
	}

	Verdict check(const FeatureVector &fv, bool tracked) const
	{
		int outside = 0;
		for (std::size_t i = 0; i < common::kDlibPointCount; ++i) {
			const Point &p = fv[i];
			if (!(p.x >= 0 && p.y >= 0 && p.x <= grey_.cols - 1 && p.y <= grey_.rows - 1))
				++outside;
		}
		if (outside > config_.maxOutsideFraction * common::kDlibPointCount)
			return Verdict::OutsideFrame;

		const float iod = common::interOcularDistance(fv);
		if (!(iod >= config_.minIodPx))
			return Verdict::Collapsed;
		if (tracked && std::abs(iod / previousIod_ - 1) > config_.maxIodChange)
			return Verdict::IodJump;

		const cv::Rect2f ext = common::landmarkBox(fv);
		const float extent = std::max(ext.width, ext.height) / iod;
		if (extent < kMinExtentIod || extent > kMaxExtentIod)
			return Verdict::Misshapen;

		const Point eyeL = common::eyeCentre(fv, true), eyeR = common::eyeCentre(fv, false);
		Point mouth(0, 0);
		for (std::size_t i = common::lm::kMouthOuterFirst; i <= common::lm::kMouthOuterLast; ++i)
			mouth += fv[i];
		mouth *= 1.0f / (common::lm::kMouthOuterLast - common::lm::kMouthOuterFirst + 1);
		const Point axis = eyeR - eyeL;
		const Point down = mouth - (eyeL + eyeR) * 0.5f;
		const float downLen = std::hypot(down.x, down.y);
		if (downLen < kMinMouthIod * iod || downLen > kMaxMouthIod * iod)
			return Verdict::Misshapen;
		if (std::abs(axis.dot(down)) > kMaxMouthAxisCos * iod * downLen)
			return Verdict::Misshapen;
		return Verdict::Ok;
	}

	DlibAnalyzerConfig config_;
	dlib::frontal_face_detector detector_;
	FloatShapePredictor predictor_;

	bool tracking_ = false;
	int framesSinceVerify_ = 0;
	FeatureVector previous_{};
	float previousIod_ = 0;

	/* Per-frame scratch, kept to avoid allocations. */
	cv::Mat grey_;
	cv::Mat small_;
	cv::Mat thumb_;
	cv::Mat previousThumb_; /* of the last frame with a face */
};

} /* namespace */

common::Result<std::unique_ptr<FaceAnalyzer>, std::string> createDlibAnalyzer(const DlibAnalyzerConfig &config)
{
	const auto badScale = [](double s) { return !(s > 0 && s <= 4); };
	if (badScale(config.detectScale))
		return common::unexpected(fmt::format("detectScale {} is not in (0, 4]", config.detectScale));
	if (config.fallbackDetectScale != 0 && badScale(config.fallbackDetectScale))
		return common::unexpected(
			fmt::format("fallbackDetectScale {} is not 0 or in (0, 4]", config.fallbackDetectScale));
	if (config.verifyFaceSize < 40)
		return common::unexpected(fmt::format("verifyFaceSize {} is below the HOG window", config.verifyFaceSize));

	auto analyzer = std::make_unique<DlibFaceAnalyzer>(config);
	/* dlib reports a bad model by throwing: catch it here, at creation only. */
	try {
		analyzer->loadModel();
	} catch (const std::exception &e) {
		return common::unexpected(fmt::format("cannot load shape model {}: {}", config.modelPath, e.what()));
	}
	FW_LOG(Analysis, info, "loaded shape model {}", config.modelPath);
	return std::unique_ptr<FaceAnalyzer>(std::move(analyzer));
}

} /* namespace facewire::sender */
