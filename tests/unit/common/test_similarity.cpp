/* SPDX-License-Identifier: MIT */
/* Similarity transform algebra and least-squares estimation. */
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "facewire/common/similarity_transform.h"

using namespace facewire::common;

TEST(Similarity, RecoversKnownTransformExactly)
{
	const SimilarityTransform truth = SimilarityTransform::fromParams(1.3f, 0.25f, { 12.0f, -7.5f });
	std::mt19937 rng(7);
	std::uniform_real_distribution<float> u(0.0f, 500.0f);
	std::vector<Point> src, dst;
	for (int i = 0; i < 30; ++i) {
		src.emplace_back(u(rng), u(rng));
		dst.push_back(truth.apply(src.back()));
	}
	const auto est = estimateSimilarity(src, dst);
	ASSERT_TRUE(est);
	EXPECT_NEAR(est->scale(), 1.3f, 1e-4f);
	EXPECT_NEAR(est->angle(), 0.25f, 1e-4f);
	EXPECT_NEAR(est->tx, 12.0f, 1e-2f);
	EXPECT_NEAR(est->ty, -7.5f, 1e-2f);
}

TEST(Similarity, LeastSquaresUnderNoise)
{
	const SimilarityTransform truth = SimilarityTransform::fromParams(0.8f, -0.4f, { 100.0f, 40.0f });
	std::mt19937 rng(3);
	std::uniform_real_distribution<float> u(0.0f, 400.0f);
	std::normal_distribution<float> noise(0.0f, 1.0f);
	std::vector<Point> src, dst;
	for (int i = 0; i < 200; ++i) {
		src.emplace_back(u(rng), u(rng));
		dst.push_back(truth.apply(src.back()) + Point(noise(rng), noise(rng)));
	}
	const auto est = estimateSimilarity(src, dst);
	ASSERT_TRUE(est);
	EXPECT_NEAR(est->scale(), 0.8f, 5e-3f);
	EXPECT_NEAR(est->angle(), -0.4f, 5e-3f);
}

TEST(Similarity, InverseAndCompose)
{
	const SimilarityTransform t = SimilarityTransform::fromParams(2.0f, 1.0f, { 3.0f, 4.0f });
	const SimilarityTransform id = t.compose(t.inverse());
	const Point p(17.0f, -5.0f);
	const Point q = id.apply(p);
	EXPECT_NEAR(q.x, p.x, 1e-4f);
	EXPECT_NEAR(q.y, p.y, 1e-4f);
	const Point r = t.compose(t).apply(p), s = t.apply(t.apply(p));
	EXPECT_NEAR(r.x, s.x, 1e-3f);
	EXPECT_NEAR(r.y, s.y, 1e-3f);
}

TEST(Similarity, RejectsDegenerateInput)
{
	const std::vector<Point> one{ { 1.0f, 1.0f } };
	EXPECT_FALSE(estimateSimilarity(one, one));
	const std::vector<Point> same{ { 2.0f, 2.0f }, { 2.0f, 2.0f }, { 2.0f, 2.0f } };
	EXPECT_FALSE(estimateSimilarity(same, same));
	const std::vector<Point> two{ { 0.0f, 0.0f }, { 1.0f, 0.0f } };
	EXPECT_FALSE(estimateSimilarity(two, one));
}
