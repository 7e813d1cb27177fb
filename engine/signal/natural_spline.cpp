#include "signal/natural_spline.hpp"

#include <Eigen/SparseLU>
#include <algorithm>
#include <stdexcept>

namespace rtmsk {

NaturalSpline::NaturalSpline(int degree, const Eigen::VectorXd& x, const Eigen::MatrixXd& y) : degree_(degree) {
    if (degree != 3 && degree != 5) throw std::invalid_argument("natural spline degree must be 3 or 5");
    const int n = static_cast<int>(x.size());
    const int m = (degree + 1) / 2;
    if (n < m + 1) throw std::invalid_argument("natural spline needs at least " + std::to_string(m + 1) + " samples");
    if (y.rows() != n) throw std::invalid_argument("natural spline: x and y have different lengths");
    for (int i = 1; i < n; ++i)
        if (!(x[i] > x[i - 1])) throw std::invalid_argument("natural spline: x must be strictly increasing");
    // Clamped knots: the ends repeated degree+1 times, interior data points once.
    knots_.assign(degree + 1, x[0]);
    for (int i = 1; i + 1 < n; ++i) knots_.push_back(x[i]);
    knots_.insert(knots_.end(), degree + 1, x[n - 1]);
    const int nb = static_cast<int>(knots_.size()) - degree - 1;  // = n + 2m - 2

    std::vector<Eigen::Triplet<double>> entries;
    std::vector<double> ders((degree + 1) * (degree + 1));
    int row = 0;
    auto addRow = [&](double t, int order) {
        const int span = findSpan(t);
        basisDerivatives(span, t, order, ders.data());
        for (int j = 0; j <= degree; ++j) entries.emplace_back(row, span - degree + j, ders[order * (degree + 1) + j]);
        ++row;
    };
    for (int i = 0; i < n; ++i) addRow(x[i], 0);
    for (int order = m; order <= 2 * m - 2; ++order) {
        addRow(x[0], order);
        addRow(x[n - 1], order);
    }
    Eigen::SparseMatrix<double> A(nb, nb);
    A.setFromTriplets(entries.begin(), entries.end());
    Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
    lu.compute(A);
    if (lu.info() != Eigen::Success) throw std::runtime_error("natural spline: singular system");
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(nb, y.cols());
    rhs.topRows(n) = y;
    coefficients_ = lu.solve(rhs);
}

int NaturalSpline::findSpan(double t) const {
    const int nb = static_cast<int>(knots_.size()) - degree_ - 1;
    if (t >= knots_[nb]) return nb - 1;
    if (t <= knots_[degree_]) return degree_;
    // Largest span s in [degree, nb-1] with knots[s] <= t < knots[s+1].
    const auto it = std::upper_bound(knots_.begin() + degree_, knots_.begin() + nb + 1, t);
    return static_cast<int>(it - knots_.begin()) - 1;
}

// Cox-de Boor with derivatives (Piegl & Tiller, The NURBS Book, algorithm A2.3).
void NaturalSpline::basisDerivatives(int span, double t, int order, double* ders) const {
    const int p = degree_;
    double ndu[6][6], a[2][6], left[6], right[6];
    ndu[0][0] = 1.0;
    for (int j = 1; j <= p; ++j) {
        left[j] = t - knots_[span + 1 - j];
        right[j] = knots_[span + j] - t;
        double saved = 0.0;
        for (int r = 0; r < j; ++r) {
            ndu[j][r] = right[r + 1] + left[j - r];
            const double temp = ndu[r][j - 1] / ndu[j][r];
            ndu[r][j] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        ndu[j][j] = saved;
    }
    for (int j = 0; j <= p; ++j) ders[j] = ndu[j][p];
    for (int r = 0; r <= p; ++r) {
        int s1 = 0, s2 = 1;
        a[0][0] = 1.0;
        for (int k = 1; k <= order; ++k) {
            double d = 0.0;
            const int rk = r - k, pk = p - k;
            if (r >= k) {
                a[s2][0] = a[s1][0] / ndu[pk + 1][rk];
                d = a[s2][0] * ndu[rk][pk];
            }
            const int j1 = rk >= -1 ? 1 : -rk;
            const int j2 = r - 1 <= pk ? k - 1 : p - r;
            for (int j = j1; j <= j2; ++j) {
                a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][rk + j];
                d += a[s2][j] * ndu[rk + j][pk];
            }
            if (r <= pk) {
                a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
                d += a[s2][k] * ndu[r][pk];
            }
            ders[k * (p + 1) + r] = d;
            std::swap(s1, s2);
        }
    }
    double factor = p;
    for (int k = 1; k <= order; ++k) {
        for (int j = 0; j <= p; ++j) ders[k * (p + 1) + j] *= factor;
        factor *= (p - k);
    }
}

double NaturalSpline::calc(int col, int order, double t) const {
    double ders[6 * 6];
    const int span = findSpan(t);
    basisDerivatives(span, t, order, ders);
    double v = 0;
    for (int j = 0; j <= degree_; ++j) v += ders[order * (degree_ + 1) + j] * coefficients_(span - degree_ + j, col);
    return v;
}

void NaturalSpline::calcAll(int order, double t, Eigen::Ref<Eigen::VectorXd> out) const {
    double ders[6 * 6];
    const int span = findSpan(t);
    basisDerivatives(span, t, order, ders);
    out.setZero();
    for (int j = 0; j <= degree_; ++j)
        out += ders[order * (degree_ + 1) + j] * coefficients_.row(span - degree_ + j).transpose();
}

}  // namespace rtmsk
