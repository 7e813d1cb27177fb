#include "signal/filters.hpp"

#include <unsupported/Eigen/MatrixFunctions>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace rtmsk {

std::vector<double> padOddReflection(const std::vector<double>& s, int pad) {
    const int n = static_cast<int>(s.size());
    if (pad < 0 || pad >= n) throw std::invalid_argument("pad must be in [0, number of samples)");
    std::vector<double> out(n + 2 * pad);
    for (int i = 0; i < pad; ++i) out[i] = 2.0 * s[0] - s[pad - i];
    for (int i = 0; i < n; ++i) out[pad + i] = s[i];
    for (int k = 0; k < pad; ++k) out[pad + n + k] = 2.0 * s[n - 1] - s[n - 2 - k];
    return out;
}

std::vector<double> butterworth3ZeroPhase(const std::vector<double>& s, double dt, double fc) {
    const int n = static_cast<int>(s.size());
    if (n < 4) throw std::invalid_argument("the 3rd-order Butterworth needs at least 4 samples");
    if (!(dt > 0) || !(fc > 0)) throw std::invalid_argument("sample interval and cut-off must be positive");
    fc = std::min(fc, 0.49 / dt);  // OpenSim clamps the cut-off below Nyquist the same way
    const double wa = std::tan(M_PI * fc * dt), wa2 = wa * wa, wa3 = wa2 * wa;
    const double den = (wa + 1) * (wa2 + wa + 1);
    const double a[4] = {wa3 / den, 3 * wa3 / den, 3 * wa3 / den, wa3 / den};
    const double b[4] = {1, (3 * wa3 + 2 * wa2 - 2 * wa - 3) / den, (3 * wa3 - 2 * wa2 - 2 * wa + 3) / den,
                         (wa - 1) * (wa2 - wa + 1) / den};
    auto pass = [&](const std::vector<double>& in) {
        std::vector<double> out(in.begin(), in.begin() + 3);
        out.resize(n);
        for (int i = 3; i < n; ++i)
            out[i] = a[0] * in[i] + a[1] * in[i - 1] + a[2] * in[i - 2] + a[3] * in[i - 3] - b[1] * out[i - 1] -
                     b[2] * out[i - 2] - b[3] * out[i - 3];
        return std::vector<double>(out.rbegin(), out.rend());
    };
    return pass(pass(s));
}

RealtimeLowpass::RealtimeLowpass(int channels, double cutoffHz)
    : cutoffHz_(cutoffHz), omega_(2 * M_PI * cutoffHz), y_(Eigen::VectorXd::Zero(channels)), dy_(y_), ddy_(y_), uPrev_(y_) {
    if (!(cutoffHz > 0)) throw std::invalid_argument("real-time filter cut-off must be positive");
}

void RealtimeLowpass::reset(const Eigen::VectorXd& u) {
    y_ = u;
    dy_.setZero();
    ddy_.setZero();
    uPrev_ = u;
    started_ = true;
}

void RealtimeLowpass::discretize(double dt) {
    // Augmented state [y, y', u, u'] with u' constant over the step.
    Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
    M(0, 1) = 1;
    M(1, 0) = -omega_ * omega_;
    M(1, 1) = -std::sqrt(2.0) * omega_;
    M(1, 2) = omega_ * omega_;
    M(2, 3) = 1;
    const Eigen::Matrix4d E = (M * dt).exp();
    phi_ = E.topLeftCorner<2, 2>();
    gamma_ = E.block<2, 1>(0, 2);
    lambda_ = E.block<2, 1>(0, 3);
    lastDt_ = dt;
}

void RealtimeLowpass::saveState(double* to) const {
    for (const Eigen::VectorXd* v : {&y_, &dy_, &ddy_, &uPrev_}) to = std::copy(v->data(), v->data() + v->size(), to);
    to = std::copy(phi_.data(), phi_.data() + 4, to);
    to = std::copy(gamma_.data(), gamma_.data() + 2, to);
    to = std::copy(lambda_.data(), lambda_.data() + 2, to);
    to[0] = lastDt_;
    to[1] = started_ ? 1 : 0;
}

void RealtimeLowpass::restoreState(const double* from) {
    for (Eigen::VectorXd* v : {&y_, &dy_, &ddy_, &uPrev_}) {
        std::copy(from, from + v->size(), v->data());
        from += v->size();
    }
    std::copy(from, from + 4, phi_.data());
    std::copy(from + 4, from + 6, gamma_.data());
    std::copy(from + 6, from + 8, lambda_.data());
    lastDt_ = from[8];
    started_ = from[9] != 0;
}

void RealtimeLowpass::update(double dt, const Eigen::VectorXd& u) {
    if (!started_) {
        reset(u);
        return;
    }
    if (!(dt > 0)) return;  // a repeated timestamp carries no new information
    if (dt != lastDt_) discretize(dt);
    const double w2 = omega_ * omega_, c = std::sqrt(2.0) * omega_;
    for (Eigen::Index i = 0; i < y_.size(); ++i) {
        const double rate = (u[i] - uPrev_[i]) / dt;
        const double y = phi_(0, 0) * y_[i] + phi_(0, 1) * dy_[i] + gamma_[0] * uPrev_[i] + lambda_[0] * rate;
        const double dy = phi_(1, 0) * y_[i] + phi_(1, 1) * dy_[i] + gamma_[1] * uPrev_[i] + lambda_[1] * rate;
        y_[i] = y;
        dy_[i] = dy;
        ddy_[i] = w2 * (u[i] - y) - c * dy;
    }
    uPrev_ = u;
}

}  // namespace rtmsk
