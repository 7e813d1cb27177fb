#pragma once
// Scalar functions of one coordinate, as OpenSim's model files define them
// (TransformAxis functions, coupler functions). Evaluation returns value and
// first and second derivative at once: IK needs f', ID needs f''.
#include <vector>

namespace rtmsk {

struct FunctionValue {
    double f = 0, df = 0, ddf = 0;
};

class ScalarFunction {
public:
    enum class Kind { Constant, Linear, Polynomial, CubicSpline, PiecewiseLinear };

    static ScalarFunction constant(double value);
    static ScalarFunction linear(double slope, double intercept);
    // coefficients highest order first, as OpenSim's PolynomialFunction stores them.
    static ScalarFunction polynomial(std::vector<double> coefficientsHighestFirst);
    // OpenSim's SimmSpline and NaturalCubicSpline: both use the Forsythe-Malcolm-Moler
    // cubic spline, whose end conditions match the third divided differences, and
    // extrapolate linearly with the end slope.
    static ScalarFunction cubicSpline(std::vector<double> x, std::vector<double> y);
    static ScalarFunction piecewiseLinear(std::vector<double> x, std::vector<double> y);

    // MultiplierFunction: scale * inner(x). Nested multipliers compose.
    ScalarFunction scaled(double factor) const;

    FunctionValue calc(double x) const { return kind_ == Kind::Constant ? FunctionValue{scale_ * poly_[0], 0, 0} : calcVarying(x); }
    double calcValue(double x) const { return calc(x).f; }

    // True when f(x) = a*x + b with a != 0 (used to classify coordinate motion type).
    bool isLinearInArgument() const;
    bool isConstant() const { return kind_ == Kind::Constant; }

private:
    Kind kind_ = Kind::Constant;
    double scale_ = 1.0;
    std::vector<double> x_, y_, b_, c_, d_;  // knots and per-interval cubic coefficients
    std::vector<double> poly_;               // polynomial / linear / constant coefficients
    int findInterval(double x) const;
    FunctionValue calcVarying(double x) const;  // every kind but Constant
};

}  // namespace rtmsk
