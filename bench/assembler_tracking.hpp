#pragma once
// The same-run baseline of bench_ik and bench_imu: Simbody's Assembler (the
// solver inside OpenSim's IK tools) tracking the frames rtmsk solved, timed
// per track() call, and how far its coordinates end from rtmsk's.
#include <chrono>
#include <cmath>
#include <vector>

#include <Eigen/Core>

#include "multibody/model.hpp"
#include "reference/simbody_system.hpp"

namespace rtmsk::bench {

struct AssemblerRun {
    std::vector<double> microseconds;  // per tracked frame
    double maxDifferenceDeg = 0;       // largest |q_Assembler - q_rtmsk| over the free rotational coordinates
};

// Assembles frame 0, then tracks frames 1..frames; load(f) moves the goal's
// observations to frame f; ours[f - 1] is rtmsk's solution of frame f.
template <class Load>
AssemblerRun trackAssembler(SimTK::Assembler& assembler, SimbodySystem& sys, SimTK::State& state, const Model& model, int frames,
                            const std::vector<Eigen::VectorXd>& ours, Load load) {
    AssemblerRun run;
    load(0);
    assembler.assemble();
    for (int f = 1; f <= frames; ++f) {
        load(f);
        const auto t0 = std::chrono::steady_clock::now();
        assembler.track(static_cast<double>(f));
        run.microseconds.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
        assembler.updateFromInternalState(state);
        const Eigen::VectorXd qa = sys.getQ(state);
        for (int c = 0; c < model.getNumCoordinates(); ++c)
            if (model.coordinates[c].motionType == MotionType::Rotational && !model.coordinates[c].locked)
                run.maxDifferenceDeg = std::max(run.maxDifferenceDeg, std::abs(qa[c] - ours[static_cast<std::size_t>(f - 1)][c]) * 180 / M_PI);
    }
    return run;
}

}  // namespace rtmsk::bench
