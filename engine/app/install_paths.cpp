// Where the binary's plugins and models are: relative to the binary itself,
// so a build tree, an install prefix and the Debian package all work, and a
// moved tree keeps working.
#include <unistd.h>

#include <algorithm>
#include <filesystem>

#include "cli.hpp"
#include "common/error.hpp"
#include "pipeline/config_resolution.hpp"

namespace rtmsk::cli {

namespace {
std::filesystem::path findBesideBinary(const char* subdir, const char* what) {
    std::error_code ec;
    const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (ec) throw Error(std::string("cannot find this program's own location to look for its ") + what + ": " + ec.message());
    const std::filesystem::path dir = (exe.parent_path().parent_path() / subdir).lexically_normal();
    if (!std::filesystem::is_directory(dir, ec))
        throw Error(std::string("this rtmsk's ") + what + " should be in " + dir.string() + ", which does not exist (a broken install?)");
    return dir;
}
}  // namespace

std::string getPluginDir() { return findBesideBinary(RTMSK_PLUGIN_SUBDIR, "driver plugins").string(); }
std::string findDriverPlugin(const std::string& name) { return pipeline::findDriverPlugin(name, getPluginDir()); }

pipeline::PipelineConfig readConfig(const std::string& path) {
    pipeline::PipelineConfig c = pipeline::readPipelineConfig(path);
    pipeline::resolvePipelineConfig(c, getPluginDir());
    return c;
}

std::string getModelsDir() { return findBesideBinary(RTMSK_MODELS_SUBDIR, "models").string(); }

}  // namespace rtmsk::cli
