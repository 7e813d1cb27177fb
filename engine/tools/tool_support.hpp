#pragma once
// The contract every batch tool keeps, and what it shares:
//   XToolRun runXTool(const XSetup&, const XToolOptions&)  does the work;
//   std::vector<std::string> writeXOutputs(const XToolRun&, ...)  writes
//   OpenSim's files under OpenSim's names and returns their paths.
// The setup carries what OpenSim's setup file says (with the command line's
// overrides applied); the options what no setup says (a progress callback,
// markers from a C3D). Loading the model a setup names, and refusing an
// output that would overwrite an input, live here, once.
#include <functional>
#include <string>
#include <vector>

#include "io/table_io.hpp"
#include "multibody/model.hpp"

namespace rtmsk {

using ProgressCallback = std::function<void(int framesDone, int framesTotal)>;

// The model file of a tool's setup, checked as loadToolModel checks it.
std::string findToolModelFile(const std::string& setupFile, const std::string& modelFromSetup, const std::string& override);

// The model of a tool's setup: its <model_file> as resolved, or `override`
// (rtmsk's --model) when given. A setup naming no model, or a model file
// that is not there (OpenSim's tutorial setups name files that are not in
// their folder), is refused naming the setup, the file and --model.
// The loader's warnings go to `warnings`.
Model loadToolModel(const std::string& setupFile, const std::string& modelFromSetup, const std::string& override,
                    std::vector<std::string>* warnings = nullptr);

// Before anything is written: no output may be one of the inputs (the same
// path, or the same file through another path or a link), nor a file that
// exists read-only for everyone, nor go into a folder read-only for everyone
// (a reference dataset's: root could write there, and a setup's relative
// output path can lead there). Throws naming the files.
void refuseOutputsOverInputs(const std::vector<std::string>& outputs, const std::vector<std::string>& inputs);

// Writes a table at `path`, creating its folder; returns the path.
std::string writeToolTable(const std::string& path, const Table& table);

}  // namespace rtmsk
