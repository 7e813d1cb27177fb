#pragma once
// Cholesky factorisation of a small symmetric positive-definite matrix whose
// zeros are known in advance, as IK's normal equations are: coordinates on
// different branches of the skeleton (one leg and the other, a leg and the
// trunk) never share a marker, so their entry is zero. Eliminated leaves
// first (deepest coordinate first, pelvis last), a tree's pattern fills in
// nothing, and the work falls from n^3/6 to the sum over coordinates of
// (their ancestors)^2 / 2: about a third for gait2392's 23.
//
// The pattern and the order are fixed at construction (the symbolic step,
// which adds whatever fill the order does cause); factorize and solveInPlace
// then only do arithmetic on storage sized once, and allocate nothing. The
// matrices are 20-40 wide: a dense n x n store indexed through per-column row
// lists is simpler and faster here than a compressed one, and far below the
// size where CHOLMOD's set-up would pay for itself.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <vector>

namespace rtmsk {

class SparseCholesky {
public:
    SparseCholesky() = default;
    // pattern(i, j) != 0 where the matrix may be non-zero (symmetric; the
    // diagonal is always); order[position] = the row eliminated at that position.
    SparseCholesky(const std::vector<std::vector<char>>& pattern, const std::vector<int>& order) : order_(order) {
        const int n = static_cast<int>(order.size());
        std::vector<std::vector<char>> filled(static_cast<std::size_t>(n), std::vector<char>(static_cast<std::size_t>(n), 0));
        for (int i = 0; i < n; ++i)
            for (int k = 0; k < n; ++k)
                filled[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)] =
                    pattern[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])][static_cast<std::size_t>(order[static_cast<std::size_t>(k)])];
        columnStart_.push_back(0);
        for (int j = 0; j < n; ++j) {
            const auto& column = filled[static_cast<std::size_t>(j)];
            for (int i = j + 1; i < n; ++i)
                if (column[static_cast<std::size_t>(i)]) rows_.push_back(i);
            const int begin = columnStart_.back(), end = static_cast<int>(rows_.size());
            columnStart_.push_back(end);
            // Eliminating j couples every pair of its later neighbours: that is the fill.
            for (int a = begin; a < end; ++a)
                for (int b = begin; b < end; ++b) filled[static_cast<std::size_t>(rows_[static_cast<std::size_t>(a)])][static_cast<std::size_t>(rows_[static_cast<std::size_t>(b)])] = 1;
        }
        factor_.setZero(n, n);
        permuted_.setZero(n);
        inversePivot_.setZero(n);
    }

    int getSize() const { return static_cast<int>(order_.size()); }
    // Entries below the diagonal of the factor, fill included (for tests and reports).
    int getNumFactorEntries() const { return static_cast<int>(rows_.size()); }

    // Factors A + diag(shift) with the rows and columns of the `held`
    // variables replaced by the identity's (only A's pattern entries are
    // read, so A itself is never copied or changed). False when that matrix is
    // not positive definite to rounding: the factor is then unusable.
    bool factorize(const Eigen::MatrixXd& A, const Eigen::VectorXd& shift, const std::vector<char>& held) {
        const int n = getSize();
        for (int j = 0; j < n; ++j) {
            const int oj = order_[static_cast<std::size_t>(j)];
            const bool heldColumn = held[static_cast<std::size_t>(oj)];
            factor_(j, j) = heldColumn ? 1.0 : A(oj, oj) + shift[oj];
            for (int a = columnStart_[j]; a < columnStart_[j + 1]; ++a) {
                const int i = rows_[static_cast<std::size_t>(a)];
                const int oi = order_[static_cast<std::size_t>(i)];
                factor_(i, j) = heldColumn || held[static_cast<std::size_t>(oi)] ? 0.0 : A(oi, oj);
            }
        }
        // Right-looking: column j scales, then updates the later columns its rows reach.
        smallestPivotRatio_ = 1;
        for (int j = 0; j < n; ++j) {
            const double d = factor_(j, j);
            if (!(d > 0) || !std::isfinite(d)) return false;
            const int oj = order_[static_cast<std::size_t>(j)];
            if (!held[static_cast<std::size_t>(oj)]) smallestPivotRatio_ = std::min(smallestPivotRatio_, d / (A(oj, oj) + shift[oj]));
            const double pivot = std::sqrt(d), inverse = 1 / pivot;
            factor_(j, j) = pivot;
            inversePivot_[j] = inverse;
            const int begin = columnStart_[j], end = columnStart_[j + 1];
            for (int a = begin; a < end; ++a) factor_(rows_[static_cast<std::size_t>(a)], j) *= inverse;
            for (int b = begin; b < end; ++b) {
                const int k = rows_[static_cast<std::size_t>(b)];
                const double lkj = factor_(k, j);
                for (int a = b; a < end; ++a) {
                    const int i = rows_[static_cast<std::size_t>(a)];
                    factor_(i, k) -= factor_(i, j) * lkj;
                }
            }
        }
        return true;
    }

    // Of the last factorisation: the smallest pivot^2 over its diagonal entry,
    // i.e. how little of a variable's curvature is its own rather than shared
    // with the variables eliminated before it. Near 0: a direction the matrix
    // barely determines (a coordinate no marker observes).
    double getSmallestPivotRatio() const { return smallestPivotRatio_; }

    // b := A^-1 b with the last factorisation.
    void solveInPlace(Eigen::VectorXd& b) {
        const int n = getSize();
        for (int j = 0; j < n; ++j) permuted_[j] = b[order_[static_cast<std::size_t>(j)]];
        for (int j = 0; j < n; ++j) {
            const double y = permuted_[j] *= inversePivot_[j];
            for (int a = columnStart_[j]; a < columnStart_[j + 1]; ++a) {
                const int i = rows_[static_cast<std::size_t>(a)];
                permuted_[i] -= factor_(i, j) * y;
            }
        }
        for (int j = n - 1; j >= 0; --j) {
            double y = permuted_[j];
            for (int a = columnStart_[j]; a < columnStart_[j + 1]; ++a) {
                const int i = rows_[static_cast<std::size_t>(a)];
                y -= factor_(i, j) * permuted_[i];
            }
            permuted_[j] = y * inversePivot_[j];
        }
        for (int j = 0; j < n; ++j) b[order_[static_cast<std::size_t>(j)]] = permuted_[j];
    }

private:
    std::vector<int> order_;
    std::vector<int> columnStart_;  // column j's rows below the diagonal: rows_[columnStart_[j] .. columnStart_[j + 1])
    std::vector<int> rows_;
    Eigen::MatrixXd factor_;  // L in elimination positions, lower triangle at the pattern's entries
    Eigen::VectorXd permuted_, inversePivot_;
    double smallestPivotRatio_ = 1;
};

}  // namespace rtmsk
