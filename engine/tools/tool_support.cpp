#include "tools/tool_support.hpp"

#include <filesystem>

#include "common/error.hpp"
#include "parsers/osim/osim_loader.hpp"

namespace rtmsk {

namespace fs = std::filesystem;

std::string findToolModelFile(const std::string& setupFile, const std::string& modelFromSetup, const std::string& override) {
    const std::string file = override.empty() ? modelFromSetup : override;
    if (file.empty())
        throw Error((setupFile.empty() ? std::string("no model given") : setupFile + " names no <model_file>") + ": give the model with --model <file.osim>");
    std::error_code ec;
    if (!fs::is_regular_file(file, ec)) {
        if (!override.empty()) throw makeError(file, 0, "--model names a file that does not exist");
        throw makeError(setupFile, 0, "its <model_file> is " + file + ", which does not exist; give the model with --model <file.osim>");
    }
    return file;
}

Model loadToolModel(const std::string& setupFile, const std::string& modelFromSetup, const std::string& override,
                    std::vector<std::string>* warnings) {
    const std::string file = findToolModelFile(setupFile, modelFromSetup, override);
    LoadReport report;
    Model model = loadOsimModel(file, &report);
    if (warnings) warnings->insert(warnings->end(), report.warnings.begin(), report.warnings.end());
    return model;
}

void refuseOutputsOverInputs(const std::vector<std::string>& outputs, const std::vector<std::string>& inputs) {
    for (const std::string& out : outputs) {
        if (out.empty()) continue;
        const fs::path o = fs::absolute(out).lexically_normal();
        for (const std::string& in : inputs) {
            if (in.empty()) continue;
            std::error_code ec;
            const bool same = o == fs::absolute(in).lexically_normal() || (fs::exists(out, ec) && fs::equivalent(out, in, ec));
            if (same)
                throw Error("the output " + out + " is the input " + in + ": writing it would destroy the input; choose another output name");
        }
        std::error_code ec;
        const fs::file_status status = fs::status(out, ec);
        constexpr fs::perms kAnyWrite = fs::perms::owner_write | fs::perms::group_write | fs::perms::others_write;
        if (!ec && fs::is_regular_file(status) && (status.permissions() & kAnyWrite) == fs::perms::none)
            throw Error("the output " + out + " exists and is read-only: rtmsk does not replace a protected file; choose another output name");
        const fs::path folder = o.parent_path();
        const fs::file_status folderStatus = fs::status(folder, ec);
        if (!ec && fs::is_directory(folderStatus) && (folderStatus.permissions() & kAnyWrite) == fs::perms::none)
            throw Error("the output " + out + " would go into " + folder.string() +
                        ", a read-only folder: rtmsk does not write into a protected folder (a setup's relative output path leads there); "
                        "give the output another folder");
    }
}

std::string writeToolTable(const std::string& path, const Table& table) {
    if (const fs::path dir = fs::path(path).parent_path(); !dir.empty()) fs::create_directories(dir);
    writeTable(path, table);
    return path;
}

}  // namespace rtmsk
