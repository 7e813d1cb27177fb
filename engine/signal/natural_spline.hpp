#pragma once
// Interpolating natural splines of odd degree 2m-1 (cubic m=2, quintic m=3),
// the splines OpenSim's GCVSpline reduces to when its error variance is 0, as
// OpenSim's ID tool (degree 5, coordinates) and ExternalForce (degree 3, loads)
// use them. "Natural": derivatives m .. 2m-2 vanish at both ends.
//
// Stored as B-spline coefficients on the data abscissae (clamped knots), so the
// fit is a banded linear solve that stays well conditioned for long trials.
#include <Eigen/Core>
#include <vector>

namespace rtmsk {

class NaturalSpline {
public:
    // Fits every column of y (rows = samples at x) at once; x strictly increasing.
    NaturalSpline(int degree, const Eigen::VectorXd& x, const Eigen::MatrixXd& y);

    int getNumColumns() const { return static_cast<int>(coefficients_.cols()); }
    // Value or derivative (order 0..3) of column `col` at t. Outside [x0, xn] the
    // spline continues as the polynomial of its end interval.
    double calc(int col, int derivativeOrder, double t) const;
    // All columns at once, into out (size = columns).
    void calcAll(int derivativeOrder, double t, Eigen::Ref<Eigen::VectorXd> out) const;

private:
    int degree_;
    std::vector<double> knots_;
    Eigen::MatrixXd coefficients_;  // basis x columns
    int findSpan(double t) const;
    // Basis functions (and derivatives up to `order`) that are non-zero at t.
    void basisDerivatives(int span, double t, int order, double* ders /* (order+1) x (degree+1) */) const;
};

}  // namespace rtmsk
