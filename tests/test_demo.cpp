// The embedded demo model end to end: noise-free synthetic markers made from
// known angles must give those angles back (an identity nobody tuned), and
// the penalty form of the couplers must converge to the exact form as the
// weight grows.
#include <gtest/gtest.h>

#include "cases.hpp"
#include "tools/ik_tool.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "synthetic/synthetic_gait.hpp"
#include "test_support.hpp"

using namespace rtmsk;

TEST(DemoModel, NoiseFreeSyntheticGaitIsRecoveredExactly) {
    const Model model = loadOsimModel(RTMSK_MODELS_DIR "/rtmsk_demo.osim");
    EXPECT_EQ(model.getNumCoordinates(), 17);
    SyntheticGaitOptions o;
    o.duration = 3;
    o.noiseStdDev = 0;
    const SyntheticTrial trial = makeSyntheticGait(model, o);
    const IkTrialResult r = runIkTrial(model, trial.markers, IkTrialOptions{});
    EXPECT_EQ(r.countUnconverged(), 0);
    EXPECT_LT((r.q - trial.qTrue).cwiseAbs().maxCoeff(), 1e-5);  // the accuracy setting (1e-5 rad / m)
    EXPECT_LT(r.maxError.maxCoeff(), 1e-5);
}

// A coupler that fights the markers (left knee forced to follow the right,
// though the legs swing out of phase): the penalty violation must shrink
// steadily with the weight, and the exact form must hold to rounding.
TEST(PenaltyCouplers, ApproachExactCouplersAsWeightGrows) {
    Model model = loadOsimModel(RTMSK_MODELS_DIR "/rtmsk_demo.osim");
    SyntheticGaitOptions g;
    g.duration = 1;
    g.noiseStdDev = 0;
    const SyntheticTrial trial = makeSyntheticGait(model, g);  // made before the coupler exists
    CoordinateCoupler cc;
    cc.name = "test_knee_coupler";
    cc.independent = model.findCoordinate("knee_angle_r");
    cc.dependent = model.findCoordinate("knee_angle_l");
    cc.function = ScalarFunction::linear(1.0, 0.0);
    model.couplers.push_back(cc);
    auto worstViolation = [&](double weight) {
        IkTrialOptions o;
        o.settings.accuracy = 1e-7;
        o.settings.constraintWeight = weight;
        const IkTrialResult r = runIkTrial(model, trial.markers, o);
        EXPECT_EQ(r.countUnconverged(), 0) << weight;
        return (r.q.col(cc.dependent) - r.q.col(cc.independent)).cwiseAbs().maxCoeff();
    };
    double previous = 1e300;
    for (double w : {10.0, 1e3, 1e5}) {
        const double v = worstViolation(w);
        std::printf("constraint weight %g: worst coupler violation %.3e rad\n", w, v);
        EXPECT_GT(v, 1e-9);
        EXPECT_LT(v, 0.5 * previous);
        previous = v;
    }
    const double exact = worstViolation(INFINITY);
    std::printf("constraint weight inf: worst coupler violation %.3e rad\n", exact);
    EXPECT_LT(exact, 1e-12);
}
