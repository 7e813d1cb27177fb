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
// which adds whatever fill the order does cause, and lists where every
// update of the numeric step lands); factorize and solveInPlace then only do
// arithmetic on storage sized once, and allocate nothing. Each column's
// entries are contiguous, its diagonal first. The matrices are 20-40 wide,
// far below the size where CHOLMOD's set-up would pay for itself.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <vector>

namespace rtmsk {

class SparseCholesky {
public:
    // pattern(i, j) != 0 where the matrix may be non-zero (symmetric; the
    // diagonal is always); order[position] = the row eliminated at that position.
    SparseCholesky(const std::vector<std::vector<char>>& pattern, const std::vector<int>& order) : order_(order) {
        const int n = static_cast<int>(order.size());
        const auto at = [](auto& v, int i) -> auto& { return v[static_cast<std::size_t>(i)]; };
        std::vector<std::vector<char>> filled(static_cast<std::size_t>(n), std::vector<char>(static_cast<std::size_t>(n), 0));
        for (int i = 0; i < n; ++i)
            for (int k = 0; k < n; ++k) at(at(filled, i), k) = at(at(pattern, at(order, i)), at(order, k));
        // Symbolic: column j's rows, in elimination positions, fill included.
        std::vector<std::vector<int>> rows(static_cast<std::size_t>(n));
        for (int j = 0; j < n; ++j) {
            for (int i = j + 1; i < n; ++i)
                if (at(at(filled, j), i)) at(rows, j).push_back(i);
            // Eliminating j couples every pair of its later neighbours: that is the fill.
            for (int a : at(rows, j))
                for (int b : at(rows, j)) at(at(filled, a), b) = 1;
        }
        // Storage: column j at columnStart_[j], its diagonal, then its rows in order.
        std::vector<std::vector<int>> slot(static_cast<std::size_t>(n), std::vector<int>(static_cast<std::size_t>(n), -1));  // (row, column) -> index
        for (int j = 0; j < n; ++j) {
            columnStart_.push_back(static_cast<int>(row_.size()));
            at(at(slot, j), j) = static_cast<int>(row_.size());
            row_.push_back(j);
            for (int i : at(rows, j)) {
                at(at(slot, i), j) = static_cast<int>(row_.size());
                row_.push_back(i);
            }
        }
        columnStart_.push_back(static_cast<int>(row_.size()));
        for (int j = 0; j < n; ++j)
            for (int b = 0; b < static_cast<int>(at(rows, j).size()); ++b)
                for (int a = b; a < static_cast<int>(at(rows, j).size()); ++a) update_.push_back(at(at(slot, at(at(rows, j), a)), at(at(rows, j), b)));
        for (int e = 0; e < static_cast<int>(row_.size()); ++e) originalRow_.push_back(at(order_, at(row_, e)));
        value_.assign(row_.size(), 0.0);
        permuted_.setZero(n);
        inversePivot_.setZero(n);
    }

    int getSize() const { return static_cast<int>(order_.size()); }
    // Entries below the diagonal of the factor, fill included (for tests and reports).
    int getNumFactorEntries() const { return static_cast<int>(row_.size()) - getSize(); }

    // Factors A + diag(shift) with the rows and columns of the `held`
    // variables replaced by the identity's (only A's pattern entries are
    // read, so A itself is never copied or changed). False when that matrix is
    // not positive definite to rounding: the factor is then unusable.
    bool factorize(const Eigen::MatrixXd& A, const Eigen::VectorXd& shift, const std::vector<char>& held) {
        const int n = getSize();
        for (int j = 0; j < n; ++j) {
            const int begin = columnStart_[static_cast<std::size_t>(j)], end = columnStart_[static_cast<std::size_t>(j) + 1];
            const int oj = originalRow_[static_cast<std::size_t>(begin)];
            const bool heldColumn = held[static_cast<std::size_t>(oj)];
            value_[static_cast<std::size_t>(begin)] = heldColumn ? 1.0 : A(oj, oj) + shift[oj];
            for (int e = begin + 1; e < end; ++e) {
                const int oi = originalRow_[static_cast<std::size_t>(e)];
                value_[static_cast<std::size_t>(e)] = heldColumn || held[static_cast<std::size_t>(oi)] ? 0.0 : A(oi, oj);
            }
        }
        // Right-looking: column j scales, then updates the later columns its rows reach.
        smallestPivotRatio_ = 1;
        const int* target = update_.data();
        double* v = value_.data();
        for (int j = 0; j < n; ++j) {
            const int begin = columnStart_[static_cast<std::size_t>(j)], end = columnStart_[static_cast<std::size_t>(j) + 1];
            const double d = v[begin];
            if (!(d > 0) || !std::isfinite(d)) return false;
            const int oj = originalRow_[static_cast<std::size_t>(begin)];
            if (!held[static_cast<std::size_t>(oj)]) smallestPivotRatio_ = std::min(smallestPivotRatio_, d / (A(oj, oj) + shift[oj]));
            const double pivot = std::sqrt(d), inverse = 1 / pivot;
            v[begin] = pivot;
            inversePivot_[j] = inverse;
            for (int e = begin + 1; e < end; ++e) v[e] *= inverse;
            for (int b = begin + 1; b < end; ++b) {
                const double lkj = v[b];
                for (int a = b; a < end; ++a) v[*target++] -= v[a] * lkj;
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
            for (int e = columnStart_[static_cast<std::size_t>(j)] + 1; e < columnStart_[static_cast<std::size_t>(j) + 1]; ++e)
                permuted_[row_[static_cast<std::size_t>(e)]] -= value_[static_cast<std::size_t>(e)] * y;
        }
        for (int j = n - 1; j >= 0; --j) {
            double y = permuted_[j];
            for (int e = columnStart_[static_cast<std::size_t>(j)] + 1; e < columnStart_[static_cast<std::size_t>(j) + 1]; ++e)
                y -= value_[static_cast<std::size_t>(e)] * permuted_[row_[static_cast<std::size_t>(e)]];
            permuted_[j] = y * inversePivot_[j];
        }
        for (int j = 0; j < n; ++j) b[order_[static_cast<std::size_t>(j)]] = permuted_[j];
    }

private:
    std::vector<int> order_;
    std::vector<int> columnStart_;  // column j: entries columnStart_[j] (its diagonal) .. columnStart_[j + 1]
    std::vector<int> row_;          // per entry: its row, in elimination positions
    std::vector<int> originalRow_;  // per entry: its row in the matrix factored
    std::vector<int> update_;       // per update of the numeric step, in its order: the entry it lands on
    std::vector<double> value_;     // L, entry by entry
    Eigen::VectorXd permuted_, inversePivot_;
    double smallestPivotRatio_ = 1;
};

}  // namespace rtmsk
