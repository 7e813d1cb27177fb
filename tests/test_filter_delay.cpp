// Delay of the real-time filter, measured on real data: case J's joint angles
// run through the causal state-space filter at their own (uneven) time stamps
// and are cross-correlated against the offline zero-phase path (OpenSim's ID
// chain) at the same cut-off. The analytic low-frequency group delay of a
// 2nd-order Butterworth is sqrt(2)/(2 pi fc); the measured delay must be close
// (within 30 %) for cut-offs below a quarter of the sampling rate.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "cases.hpp"
#include "signal/filters.hpp"
#include "tools/id_tool.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "test_support.hpp"

using namespace rtmsk;
using namespace rtmsk::test;

TEST(FilterDelay, RealtimeAgainstOfflineOnCaseJ) {
    const Model model = loadOsimModel(data(kCaseJ.model));
    const Table ik = readTable(data(kCaseJ.opensim46Ik));
    const int n = static_cast<int>(ik.time.size()), nq = model.getNumCoordinates();
    std::printf("\n%-8s %-22s %-22s\n", "cut-off", "measured delay (median)", "analytic group delay");
    for (double fc : {6.0, 15.0, 34.0}) {
        const CoordinateTrajectories offline = prepareCoordinates(model, ik, fc, "caseJ");
        RealtimeLowpass rt(nq, fc);
        Eigen::VectorXd q(nq), qd(nq), qdd(nq);
        std::vector<Eigen::VectorXd> causal;
        for (int i = 0; i < n; ++i) {
            const Eigen::VectorXd raw = qFromRow(model, ik, i);
            if (i == 0) rt.reset(raw);
            else rt.update(ik.time[i] - ik.time[i - 1], raw);
            causal.push_back(rt.getValue());
        }
        std::vector<double> delays;
        for (int c = 0; c < nq; ++c) {
            if (offline.splineColumn[c] < 0) continue;
            double range = 0;
            for (int i = 0; i < n; ++i) range = std::max(range, std::abs(causal[i][c] - causal[0][c]));
            if (range < 1e-3) continue;  // a coordinate that does not move has no measurable delay
            // Best lag in 0.5 ms steps over 0..120 ms, skipping the start-up second.
            double bestLag = 0, bestErr = 1e300;
            for (double lag = 0; lag <= 0.12; lag += 0.0005) {
                double err = 0;
                for (int i = n / 3; i < n; ++i) {
                    offline.calc(model, ik.time[i] - lag, q, qd, qdd);
                    err += std::pow(causal[i][c] - q[c], 2);
                }
                if (err < bestErr) bestErr = err, bestLag = lag;
            }
            delays.push_back(bestLag);
        }
        ASSERT_GE(delays.size(), 10u);
        std::nth_element(delays.begin(), delays.begin() + delays.size() / 2, delays.end());
        const double median = delays[delays.size() / 2];
        const double analytic = std::sqrt(2.0) / (2 * M_PI * fc);
        std::printf("%5.0f Hz %14.1f ms %21.1f ms\n", fc, 1e3 * median, 1e3 * analytic);
        // 34 Hz lies above this 60 Hz trial's Nyquist frequency (30 Hz): the offline
        // reference is then clamped by OpenSim's filter to 0.49 fs, and sample-level
        // effects dominate, so that row is reported, not asserted.
        if (fc < 0.25 / 0.0167) {
            EXPECT_NEAR(median, analytic, 0.3 * analytic + 0.001) << fc << " Hz";
        }
    }
}
