#include "multibody/function.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace rtmsk {

ScalarFunction ScalarFunction::constant(double value) {
    ScalarFunction fn;
    fn.kind_ = Kind::Constant;
    fn.poly_ = {value};
    return fn;
}

ScalarFunction ScalarFunction::linear(double slope, double intercept) {
    ScalarFunction fn;
    fn.kind_ = Kind::Linear;
    fn.poly_ = {slope, intercept};
    return fn;
}

ScalarFunction ScalarFunction::polynomial(std::vector<double> coefficientsHighestFirst) {
    if (coefficientsHighestFirst.empty()) throw std::invalid_argument("polynomial needs at least one coefficient");
    ScalarFunction fn;
    fn.kind_ = Kind::Polynomial;
    fn.poly_ = std::move(coefficientsHighestFirst);
    return fn;
}

namespace {
void checkKnots(const std::vector<double>& x, const std::vector<double>& y, std::size_t minimum) {
    if (x.size() != y.size()) throw std::invalid_argument("x and y have different lengths");
    if (x.size() < minimum) throw std::invalid_argument("needs at least " + std::to_string(minimum) + " points");
    for (std::size_t i = 1; i < x.size(); ++i)
        if (!(x[i] > x[i - 1])) throw std::invalid_argument("x values must be strictly increasing");
}
}  // namespace

ScalarFunction ScalarFunction::cubicSpline(std::vector<double> x, std::vector<double> y) {
    checkKnots(x, y, 2);
    ScalarFunction fn;
    fn.kind_ = Kind::CubicSpline;
    const std::size_t n = x.size();
    std::vector<double> b(n, 0.0), c(n, 0.0), d(n, 0.0);
    if (n == 2) {
        b[0] = b[1] = (y[1] - y[0]) / (x[1] - x[0]);
    } else {
        // Unknowns sigma_i = s''(x_i)/6. Interior rows are the usual continuity
        // equations; the end rows make s''' at each end equal the third divided
        // difference of the four nearest points (Forsythe, Malcolm & Moler 1977).
        std::vector<double> h(n - 1), slope(n - 1), diag(n), rhs(n);
        for (std::size_t i = 0; i + 1 < n; ++i) {
            h[i] = x[i + 1] - x[i];
            slope[i] = (y[i + 1] - y[i]) / h[i];
        }
        for (std::size_t i = 1; i + 1 < n; ++i) {
            diag[i] = 2.0 * (h[i - 1] + h[i]);
            rhs[i] = slope[i] - slope[i - 1];
        }
        diag[0] = -h[0];
        diag[n - 1] = -h[n - 2];
        rhs[0] = rhs[n - 1] = 0.0;
        if (n > 3) {
            const double third0 = (rhs[2] / (x[3] - x[1]) - rhs[1] / (x[2] - x[0])) / (x[3] - x[0]);
            const double thirdN = (rhs[n - 2] / (x[n - 1] - x[n - 3]) - rhs[n - 3] / (x[n - 2] - x[n - 4])) /
                                  (x[n - 1] - x[n - 4]);
            rhs[0] = third0 * h[0] * h[0];
            rhs[n - 1] = -thirdN * h[n - 2] * h[n - 2];
        }
        // Symmetric tridiagonal solve; the off-diagonal of row i is h[i].
        for (std::size_t i = 1; i < n; ++i) {
            const double m = h[i - 1] / diag[i - 1];
            diag[i] -= m * h[i - 1];
            rhs[i] -= m * rhs[i - 1];
        }
        std::vector<double> sigma(n);
        sigma[n - 1] = rhs[n - 1] / diag[n - 1];
        for (std::size_t k = n - 1; k-- > 0;) sigma[k] = (rhs[k] - h[k] * sigma[k + 1]) / diag[k];

        for (std::size_t i = 0; i + 1 < n; ++i) {
            b[i] = slope[i] - h[i] * (sigma[i + 1] + 2.0 * sigma[i]);
            c[i] = 3.0 * sigma[i];
            d[i] = (sigma[i + 1] - sigma[i]) / h[i];
        }
        b[n - 1] = slope[n - 2] + h[n - 2] * (sigma[n - 2] + 2.0 * sigma[n - 1]);
        c[n - 1] = 3.0 * sigma[n - 1];
        d[n - 1] = d[n - 2];
    }
    fn.x_ = std::move(x);
    fn.y_ = std::move(y);
    fn.b_ = std::move(b);
    fn.c_ = std::move(c);
    fn.d_ = std::move(d);
    return fn;
}

ScalarFunction ScalarFunction::piecewiseLinear(std::vector<double> x, std::vector<double> y) {
    checkKnots(x, y, 2);
    ScalarFunction fn;
    fn.kind_ = Kind::PiecewiseLinear;
    const std::size_t n = x.size();
    fn.b_.resize(n);
    for (std::size_t i = 0; i + 1 < n; ++i) fn.b_[i] = (y[i + 1] - y[i]) / (x[i + 1] - x[i]);
    fn.b_[n - 1] = fn.b_[n - 2];
    fn.x_ = std::move(x);
    fn.y_ = std::move(y);
    return fn;
}

ScalarFunction ScalarFunction::scaled(double factor) const {
    ScalarFunction fn = *this;
    fn.scale_ *= factor;
    return fn;
}

bool ScalarFunction::isLinearInArgument() const {
    return kind_ == Kind::Linear && poly_[0] != 0.0;
}

int ScalarFunction::findInterval(double x) const {
    // Largest k with x_[k] <= x, limited to the last interval.
    const auto it = std::upper_bound(x_.begin(), x_.end(), x);
    int k = static_cast<int>(it - x_.begin()) - 1;
    return std::clamp(k, 0, static_cast<int>(x_.size()) - 2);
}

FunctionValue ScalarFunction::calcVarying(double x) const {
    FunctionValue v;
    switch (kind_) {
        case Kind::Constant:  // calc's inline case; here for completeness
            v.f = poly_[0];
            break;
        case Kind::Linear:
            v.f = poly_[0] * x + poly_[1];
            v.df = poly_[0];
            break;
        case Kind::Polynomial: {
            // Horner for value and both derivatives together.
            for (double a : poly_) {
                v.ddf = v.ddf * x + 2.0 * v.df;
                v.df = v.df * x + v.f;
                v.f = v.f * x + a;
            }
            break;
        }
        case Kind::CubicSpline:
        case Kind::PiecewiseLinear: {
            const std::size_t n = x_.size();
            // Outside the knots both continue as a straight line with the end slope.
            if (x < x_[0]) {
                v.f = y_[0] + (x - x_[0]) * b_[0];
                v.df = b_[0];
            } else if (x > x_[n - 1]) {
                v.f = y_[n - 1] + (x - x_[n - 1]) * b_[n - 1];
                v.df = b_[n - 1];
            } else if (kind_ == Kind::CubicSpline) {
                const int k = findInterval(x);
                const double dx = x - x_[k];
                v.f = y_[k] + dx * (b_[k] + dx * (c_[k] + dx * d_[k]));
                v.df = b_[k] + dx * (2.0 * c_[k] + 3.0 * dx * d_[k]);
                v.ddf = 2.0 * c_[k] + 6.0 * dx * d_[k];
            } else {
                const int k = findInterval(x);
                v.f = y_[k] + (x - x_[k]) * b_[k];
                v.df = b_[k];
            }
            break;
        }
    }
    v.f *= scale_;
    v.df *= scale_;
    v.ddf *= scale_;
    return v;
}

}  // namespace rtmsk
