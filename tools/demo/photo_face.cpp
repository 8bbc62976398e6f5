/* SPDX-License-Identifier: MIT */
/* One dlib detection on the photo, then a square crop scaled to the clip size. */
#include "photo_face.h"

#include <algorithm>
#include <filesystem>

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/opencv.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace facewire::tools {

using common::unexpected;

namespace {

/* Brows-to-chin as a fraction of the frame height; the shared clips sit near 0.5. */
constexpr float kFaceHeightFraction = 0.5f;
/* The crop centre sits this far (of the crop side) below the face centre: room for neck and shoulders. */
constexpr float kCentreDrop = 0.06f;

} /* namespace */

common::Result<PhotoFace, std::string> loadPhotoFace(const std::string &imagePath,
						     const std::string &modelPath, int size)
{
	std::error_code ec;
	if (!std::filesystem::is_regular_file(imagePath, ec))
		return unexpected(std::string("image not found: ") + imagePath);
	if (!std::filesystem::is_regular_file(modelPath, ec))
		return unexpected(std::string("landmark model not found: ") + modelPath);

	cv::Mat photo = cv::imread(imagePath, cv::IMREAD_COLOR);
	if (photo.empty())
		return unexpected(std::string("cannot decode image: ") + imagePath);

	/* dlib's detector wants faces of 80 px or more: upsample small photos first. */
	cv::Mat grey;
	cv::cvtColor(photo, grey, cv::COLOR_BGR2GRAY);
	dlib::frontal_face_detector detector = dlib::get_frontal_face_detector();
	std::vector<dlib::rectangle> faces;
	double upscale = 1.0;
	for (int attempt = 0; attempt < 3 && faces.empty(); ++attempt) {
		cv::Mat scaled;
		cv::resize(grey, scaled, cv::Size(), upscale, upscale, cv::INTER_LINEAR);
		dlib::cv_image<unsigned char> img(scaled);
		faces = detector(img);
		if (faces.empty())
			upscale *= 2.0;
		else
			for (auto &f : faces)
				f = dlib::rectangle(std::lround(f.left() / upscale), std::lround(f.top() / upscale),
						    std::lround(f.right() / upscale), std::lround(f.bottom() / upscale));
	}
	if (faces.empty())
		return unexpected(std::string("no face found in ") + imagePath);
	const dlib::rectangle face = *std::max_element(faces.begin(), faces.end(),
		[](const auto &a, const auto &b) { return a.area() < b.area(); });

	dlib::shape_predictor predictor;
	try {
		dlib::deserialize(modelPath) >> predictor;
	} catch (const std::exception &e) {
		return unexpected(std::string("cannot load landmark model ") + modelPath + ": " + e.what());
	}
	dlib::cv_image<unsigned char> img(grey);
	const dlib::full_object_detection shape = predictor(img, face);
	if (shape.num_parts() != common::kDlibPointCount)
		return unexpected(std::string("landmark model gave an unexpected point count"));

	common::FeatureVector raw{};
	for (std::size_t i = 0; i < common::kDlibPointCount; ++i)
		raw[i] = { static_cast<float>(shape.part(i).x()), static_cast<float>(shape.part(i).y()) };
	raw[common::kIrisLeft] = common::eyeCentre(raw, true);
	raw[common::kIrisRight] = common::eyeCentre(raw, false);

	const cv::Rect2f box = common::landmarkBox(raw);
	const float side = box.height / kFaceHeightFraction;
	const float cx = box.x + 0.5f * box.width;
	const float cy = box.y + 0.5f * box.height + kCentreDrop * side;
	const int x0 = cvRound(cx - 0.5f * side), y0 = cvRound(cy - 0.5f * side);
	const int s = cvRound(side);

	/* A crop running off the photo is padded by replication rather than refused. */
	cv::Mat padded;
	const int pad = s;
	cv::copyMakeBorder(photo, padded, pad, pad, pad, pad, cv::BORDER_REPLICATE);
	const cv::Mat crop = padded(cv::Rect(x0 + pad, y0 + pad, s, s));

	PhotoFace out;
	cv::resize(crop, out.image, cv::Size(size, size), 0, 0, s < size ? cv::INTER_CUBIC : cv::INTER_AREA);
	/* Same pixel-centre mapping cv::resize uses. */
	const float k = static_cast<float>(size) / static_cast<float>(s);
	for (std::size_t i = 0; i < common::kFeaturePointCount; ++i)
		out.landmarks[i] = { (raw[i].x - static_cast<float>(x0) + 0.5f) * k - 0.5f,
				     (raw[i].y - static_cast<float>(y0) + 0.5f) * k - 0.5f };
	return out;
}

} /* namespace facewire::tools */
