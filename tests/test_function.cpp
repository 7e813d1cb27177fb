// Joint functions against analytic references: a cubic spline with the
// Forsythe-Malcolm-Moler end conditions reproduces any cubic exactly, and
// every derivative must agree with central finite differences.
#include <gtest/gtest.h>

#include <cmath>

#include "multibody/function.hpp"

using rtmsk::ScalarFunction;

namespace {
double cubic(double x) { return 0.3 * x * x * x - 1.2 * x * x + 0.7 * x - 0.25; }
double cubicD(double x) { return 0.9 * x * x - 2.4 * x + 0.7; }
double cubicDD(double x) { return 1.8 * x - 2.4; }
}  // namespace

TEST(CubicSpline, ReproducesACubicExactlyOnUnevenKnots) {
    const std::vector<double> x = {-1.0, -0.4, 0.1, 0.9, 1.3, 2.2, 3.0};
    std::vector<double> y;
    for (double v : x) y.push_back(cubic(v));
    const auto s = ScalarFunction::cubicSpline(x, y);
    for (double t = -1.0; t <= 3.0; t += 0.01) {
        const auto v = s.calc(t);
        EXPECT_NEAR(v.f, cubic(t), 1e-12) << t;
        EXPECT_NEAR(v.df, cubicD(t), 1e-11) << t;
        EXPECT_NEAR(v.ddf, cubicDD(t), 1e-10) << t;
    }
}

TEST(CubicSpline, InterpolatesKnotsAndMatchesFiniteDifferences) {
    // The gait2392 knee translation spline (tibia x vs knee angle).
    const std::vector<double> x = {-2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066, -0.174533, 0.197344, 0.337395, 0.490178, 1.52146, 2.0944};
    const std::vector<double> y = {-0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227, -0.005435, -0.005574, -0.005435, -0.00525};
    const auto s = ScalarFunction::cubicSpline(x, y);
    for (std::size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(s.calcValue(x[i]), y[i], 1e-15);
    const double h = 1e-6;
    for (double t = -2.0; t < 2.0; t += 0.0137) {
        const auto v = s.calc(t);
        EXPECT_NEAR(v.df, (s.calcValue(t + h) - s.calcValue(t - h)) / (2 * h), 1e-7) << t;
        EXPECT_NEAR(v.ddf, (s.calc(t + h).df - s.calc(t - h).df) / (2 * h), 1e-6) << t;
    }
}

TEST(CubicSpline, ExtrapolatesLinearlyWithTheEndSlope) {
    const auto s = ScalarFunction::cubicSpline({0, 1, 2, 3, 4}, {0, 1, 0, 1, 0});
    const double slopeLeft = s.calc(0).df, slopeRight = s.calc(4).df;
    EXPECT_NEAR(s.calcValue(-0.5), -0.5 * slopeLeft, 1e-14);
    EXPECT_NEAR(s.calcValue(4.5), 0.5 * slopeRight, 1e-14);
    EXPECT_EQ(s.calc(-0.5).ddf, 0.0);
    EXPECT_EQ(s.calc(-0.5).df, slopeLeft);
}

TEST(CubicSpline, TwoAndThreePoints) {
    const auto two = ScalarFunction::cubicSpline({1, 3}, {2, 6});
    EXPECT_DOUBLE_EQ(two.calcValue(2), 4);
    EXPECT_DOUBLE_EQ(two.calc(2).df, 2);
    // Three points: the end conditions make the spline the parabola through them.
    const auto three = ScalarFunction::cubicSpline({0, 1, 3}, {0, 1, 9});
    for (double t = 0; t <= 3; t += 0.25) EXPECT_NEAR(three.calcValue(t), t * t, 1e-12) << t;
}

TEST(CubicSpline, RejectsBadKnots) {
    EXPECT_THROW(ScalarFunction::cubicSpline({0, 1, 1}, {0, 1, 2}), std::invalid_argument);
    EXPECT_THROW(ScalarFunction::cubicSpline({0, 1}, {0}), std::invalid_argument);
    EXPECT_THROW(ScalarFunction::cubicSpline({0}, {0}), std::invalid_argument);
}

TEST(Polynomial, ValueAndDerivatives) {
    const auto p = ScalarFunction::polynomial({0.3, -1.2, 0.7, -0.25});  // highest power first
    for (double t = -2; t <= 2; t += 0.1) {
        const auto v = p.calc(t);
        EXPECT_NEAR(v.f, cubic(t), 1e-13);
        EXPECT_NEAR(v.df, cubicD(t), 1e-13);
        EXPECT_NEAR(v.ddf, cubicDD(t), 1e-13);
    }
}

TEST(PiecewiseLinear, InterpolatesAndExtrapolates) {
    const auto f = ScalarFunction::piecewiseLinear({0, 1, 3}, {0, 2, 3});
    EXPECT_DOUBLE_EQ(f.calcValue(0.5), 1.0);
    EXPECT_DOUBLE_EQ(f.calcValue(2.0), 2.5);
    EXPECT_DOUBLE_EQ(f.calc(2.0).df, 0.5);
    EXPECT_DOUBLE_EQ(f.calcValue(-1.0), -2.0);
    EXPECT_DOUBLE_EQ(f.calcValue(5.0), 4.0);
}

TEST(Multiplier, ScalesValueAndDerivatives) {
    const auto base = ScalarFunction::linear(2.0, 1.0);
    const auto m = base.scaled(3.0).scaled(0.5);
    EXPECT_DOUBLE_EQ(m.calcValue(2.0), 7.5);
    EXPECT_DOUBLE_EQ(m.calc(2.0).df, 3.0);
    EXPECT_TRUE(base.isLinearInArgument());
    EXPECT_FALSE(ScalarFunction::constant(1).isLinearInArgument());
}
