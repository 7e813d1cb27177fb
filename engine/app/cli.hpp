#pragma once
// Shared pieces of the rtmsk command line: flag parsing and the progress bar.
#include <algorithm>
#include <cstdio>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "multibody/model.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "parsers/setup/analyze_setup.hpp"
#include "pipeline/config.hpp"
#include "tools/ik_tool.hpp"
#include "tools/c3d_input.hpp"

namespace rtmsk::cli {

// A command line checked against its command's options (commands.hpp):
// --key value pairs, --switches ("1") and the operands (the words that are
// not options: a file, a subcommand, an instance).
struct Flags {
    std::vector<std::string> operands;
    std::map<std::string, std::vector<std::string>> values;
    bool has(const std::string& k) const { return values.count(k) > 0; }
    std::string get(const std::string& k, const std::string& fallback = {}) const {
        const auto it = values.find(k);
        return it == values.end() ? fallback : it->second.back();
    }
    // Every value of a repeatable option, in order.
    std::vector<std::string> getAll(const std::string& k) const {
        const auto it = values.find(k);
        return it == values.end() ? std::vector<std::string>{} : it->second;
    }
    // A comma-separated value as its items ("knee_r,knee_l"); none when absent.
    std::vector<std::string> getList(const std::string& k) const {
        std::vector<std::string> out;
        const std::string v = get(k);
        for (std::size_t start = 0; start < v.size();) {
            const std::size_t comma = std::min(v.find(',', start), v.size());
            out.push_back(v.substr(start, comma - start));
            start = comma + 1;
        }
        return out;
    }
    // An operand, or `fallback` when there are fewer.
    std::string getOperand(std::size_t i, const std::string& fallback = {}) const { return i < operands.size() ? operands[i] : fallback; }
};

// --key's value as a number; throws naming the option when it is not one.
double getNumber(const Flags& flags, const std::string& key);
// A finite number within [lowest, highest], else an error naming the flag and the range.
double getNumber(const Flags& flags, const std::string& key, double lowest, double highest);
// Warnings for the user: a tool's own ("warning: ..."); the model loader's
// (already "file:line: warning: ...") only unless quiet.
void printWarnings(const std::vector<std::string>& warnings, bool quiet);

// A sample's p50, p99, p99.9 and maximum (nearest rank: the value at q n,
// so p99.9 of fewer than 1,000 values is the largest); all 0 when empty.
struct Percentiles {
    double p50 = 0, p99 = 0, p999 = 0, max = 0;
};
Percentiles calcPercentiles(std::vector<double> values);

// rtmsk ik's report of a solved trial (solve rate, marker error, filled
// gaps, guessed frames, coordinates at a bound, unconverged frames), also
// for the commands that solve a trial's IK first (events, grf); with the
// motion written, how its validity column reads. Returns the frames that
// did not converge.
int printIkReport(const Model& model, const IkTrialResult& result, const std::optional<GapFillSettings>& fillGaps, bool motionWritten);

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

// A C3D as `rtmsk convert`, `ik`, `id` and `analyze delay` take it (tools/c3d_input.hpp):
// --c3d, --axes, --min-load, --bodies.
C3dInputOptions getC3dInputOptions(const Flags& flags);
// Read, the feet chosen for the plates printed unless quiet.
C3dInput readC3dInput(const Flags& flags, const Model* model, bool quiet);

int runIk(const Flags& flags);
int runConvert(const Flags& flags);
int runFill(const Flags& flags);
int runEvents(const Flags& flags);
int runGrf(const Flags& flags);
int runScale(const Flags& flags);
int runSo(const Flags& flags);
// An AnalyzeTool setup's inputs as the command line overrides them (--model, --coordinates, --external-loads, --results-dir).
void applyAnalyzeOverrides(const Flags& flags, AnalyzeToolSetup& setup);
// Runs, reports and writes a setup's StaticOptimization (rtmsk so, rtmsk analyze --setup); the exit status.
int runStaticOptimizationSetup(const StaticOptimizationSetup& setup, bool quiet);
int runImu(const Flags& flags);
int runLatency(const Flags& flags);
int runAnalyze(const Flags& flags);
int runDoctor(const Flags& flags);
int runDemo(const Flags& flags);
int runId(const Flags& flags);
int runPipelineCommand(const Flags& flags);
int runStageCommand(const Flags& flags);
int runTop(const Flags& flags);
int runSimulate(const Flags& flags);
int runProbe(const Flags& flags);
int runView(const Flags& flags);

}  // namespace rtmsk::cli
