// Knee-adduction-moment biofeedback: a terminal bar of the frontal-plane knee
// moment, turning red above a threshold, as a gait-retraining display would.
//   kam_feedback [--instance rtmsk] [--joint knee_r] [--threshold 40] [--seconds 0] [--body-mass 0]
// The moment is the one the femur applies to the tibia about the knee
// centre, about the tibia's anterior (x) axis, N m (divided by body mass when
// --body-mass is given). --seconds 0 runs until the pipeline stops.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "rtmsk/reader.hpp"

int main(int argc, char** argv) {
    std::string instance = "rtmsk", joint = "knee_r";
    double threshold = 40, seconds = 0, bodyMass = 0;
    for (int i = 1; i < argc; ++i)
        if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
            std::puts("usage: kam_feedback [--instance rtmsk] [--joint knee_r] [--threshold 40] [--seconds 0] [--body-mass 0]\n  the frontal-plane knee moment of a running pipeline as a terminal bar, red above --threshold (N m,\n"
                      "  or N m/kg with --body-mass); --seconds 0 runs until the pipeline stops");
            return 0;
        }
    for (int i = 1; i + 1 < argc; i += 2) {
        if (!std::strcmp(argv[i], "--instance")) instance = argv[i + 1];
        else if (!std::strcmp(argv[i], "--joint")) joint = argv[i + 1];
        else if (!std::strcmp(argv[i], "--threshold")) threshold = std::atof(argv[i + 1]);
        else if (!std::strcmp(argv[i], "--seconds")) seconds = std::atof(argv[i + 1]);
        else if (!std::strcmp(argv[i], "--body-mass")) bodyMass = std::atof(argv[i + 1]);
    }
    try {
        rtmsk::client::Reader reader(instance);
        const int j = reader.getLabels().findJoint(joint);
        if (j < 0) {
            std::fprintf(stderr, "kam_feedback: model '%s' has no joint '%s'\n", reader.getLabels().modelName.c_str(), joint.c_str());
            return 2;
        }
        std::printf("knee adduction moment of '%s' (model %s), threshold %.1f %s\n", joint.c_str(), reader.getLabels().modelName.c_str(),
                    threshold, bodyMass > 0 ? "N m/kg" : "N m");
        const auto start = std::chrono::steady_clock::now();
        long frames = 0;
        double peak = 0;
        while (seconds <= 0 || std::chrono::steady_clock::now() - start < std::chrono::duration<double>(seconds)) {
            const rtmsk::client::Frame* f = reader.waitNext(std::chrono::milliseconds(500));
            if (!f) {
                if (!reader.isRunning()) break;
                continue;
            }
            if (f->flags & rtmsk::pipeline::kEndOfStream) break;
            double kam = reader.getLayout().get(*f, rtmsk::client::Field::JointMoment)[3 * j];
            if (bodyMass > 0) kam /= bodyMass;
            peak = std::max(peak, std::abs(kam));
            ++frames;
            const int width = std::min(50, static_cast<int>(std::abs(kam) / (2 * threshold) * 50));
            const bool over = std::abs(kam) > threshold;
            std::printf("\r%s%8.2f |%-50.*s|%s", over ? "\033[31m" : "\033[32m", kam, width,
                        "##################################################", "\033[0m");
            std::fflush(stdout);
        }
        std::printf("\n%ld frames, peak |moment| %.2f, %llu missed\n", frames, peak, static_cast<unsigned long long>(reader.getMissed()));
    } catch (const rtmsk::client::NotRunning& e) {
        std::fprintf(stderr, "kam_feedback: %s\n", e.what());
        return 1;
    }
    return 0;
}
