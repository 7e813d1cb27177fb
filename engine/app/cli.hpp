#pragma once
// Shared pieces of the rtmsk command line: flag parsing and the progress bar.
#include <cstdio>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "multibody/model.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "pipeline/config.hpp"
#include "trial/lab_trial.hpp"

namespace rtmsk::cli {

// --key value pairs and bare --switches; anything else is an error.
struct Flags {
    std::map<std::string, std::string> values;
    bool has(const std::string& k) const { return values.count(k) > 0; }
    std::string get(const std::string& k, const std::string& fallback = {}) const {
        const auto it = values.find(k);
        return it == values.end() ? fallback : it->second;
    }
};

Flags parseFlags(int argc, char** argv, const std::vector<std::string>& valueFlags, const std::vector<std::string>& switches);

// A sample's p50, p99, p99.9 and maximum (nearest rank: the value at q n,
// so p99.9 of fewer than 1,000 values is the largest); all 0 when empty.
struct Percentiles {
    double p50 = 0, p99 = 0, p999 = 0, max = 0;
};
Percentiles calcPercentiles(std::vector<double> values);

// --time-range 't0,t1', if given.
std::optional<std::pair<double, double>> parseTimeRange(const Flags& flags);

// Redraws one line on stderr; on a non-terminal it prints every 10 %.
class ProgressBar {
public:
    explicit ProgressBar(std::string label);
    void update(int done, int total);
    void finish();

private:
    std::string label_;
    bool tty_;
    int lastDecile_ = -1;
};

// The installed layout, found from the binary's own location.
std::string getPluginDir();
// A driver plugin by path, or by name in this install's plugin folder:
// "qualisys" or "rtmsk_driver_qualisys.so" -> <plugins>/rtmsk_driver_qualisys.so.
std::string findDriverPlugin(const std::string& name);
// A pipeline file with its driver plugin found as above.
pipeline::PipelineConfig readConfig(const std::string& path);
std::string getModelsDir();

// A C3D as `rtmsk convert`, `ik` and `id` take it: --c3d, --axes, --min-load
// (N: below it a plate's point is its centre), --bodies (the body of each
// plate; else, with a model, the foot nearest each plate's centre of
// pressure, printed unless quiet).
struct C3dInput {
    C3dTrial trial;
    Eigen::Matrix3d labToModel;
    MarkerTrajectories markers;    // metres, model axes
    Table grf;                     // makeGroundReactionTable
    std::vector<std::string> plateBodies;  // per plate; "" = left out; empty = unknown
};
C3dInput readC3dInput(const Flags& flags, const Model* model, bool quiet);

int runIk(int argc, char** argv);
int runConvert(int argc, char** argv);
int runScale(int argc, char** argv);
int runSo(int argc, char** argv);
int runImu(int argc, char** argv);
int runLatency(int argc, char** argv);
int runAnalyze(int argc, char** argv);
int runDoctor(int argc, char** argv);
int runDemo(int argc, char** argv);
int runId(int argc, char** argv);
int runPipelineCommand(int argc, char** argv);
int runStageCommand(int argc, char** argv);
int runTop(int argc, char** argv);
int runSimulate(int argc, char** argv);
int runProbe(int argc, char** argv);
int runView(int argc, char** argv);

}  // namespace rtmsk::cli
