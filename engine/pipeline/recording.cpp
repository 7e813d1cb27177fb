#include "pipeline/recording.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>

#include "common/error.hpp"
#include "common/text.hpp"

namespace rtmsk::pipeline {

namespace fs = std::filesystem;

namespace {

constexpr int kRowsFieldWidth = 20;  // digits of the nRows placeholder
constexpr const char* kPartial = ".partial";

std::string why() { return std::strerror(errno); }

// The placeholder: "nRows=" then the count left-aligned in spaces, which
// OpenSim's and our readers take as the number.
void writeRowCount(std::FILE* f, long offset, std::size_t rows) {
    std::fseek(f, offset, SEEK_SET);
    std::fprintf(f, "%-*zu", kRowsFieldWidth, rows);
}

}  // namespace

void prepareOutputDirectory(const std::string& dir) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    struct stat st{};
    if (lstat(dir.c_str(), &st) != 0) throw Error("output directory " + dir + ": " + why());
    // A link another user planted as the folder would send our files (root's,
    // on a lab PC run as root) wherever it points: refused, as links inside it are.
    if (S_ISLNK(st.st_mode) && st.st_uid != geteuid())
        throw Error("output directory " + dir + " is a symbolic link that belongs to uid " + std::to_string(st.st_uid) + ", not to you (uid " +
                    std::to_string(geteuid()) + "): it could point anywhere. Give the folder itself (output.directory)");
    if (S_ISLNK(st.st_mode) && stat(dir.c_str(), &st) != 0) throw Error("output directory " + dir + ": " + why());
    if (!S_ISDIR(st.st_mode)) throw Error("output directory " + dir + " is not a directory");
    if (st.st_uid != geteuid())
        throw Error("output directory " + dir + " belongs to uid " + std::to_string(st.st_uid) + ", not to you (uid " + std::to_string(geteuid()) +
                    "): its owner could replace the recording's files. Record into a directory of your own (output.directory)");
    if ((st.st_mode & S_IWOTH) && !(st.st_mode & S_ISVTX))
        throw Error("output directory " + dir + " is writable by every user: record into a directory only you can write");
    // Writable in fact (a read-only mount, /proc): found now, not when the recorder starts.
    const std::string probe = (fs::path(dir) / (".rtmsk-write-check." + std::to_string(getpid()))).string();
    const int fd = open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
    if (fd < 0) throw Error("output directory " + dir + ": cannot create files there (" + why() + ")");
    close(fd);
    unlink(probe.c_str());
}

namespace {
// What a run records into its folder (the recorder's tables, the live calibration's model).
bool isRecordingFile(const fs::path& file) {
    const std::string name = file.filename().string(), ext = file.extension().string();
    return ext == ".mot" || ext == ".sto" || ext == kPartial || name == "calibrated_model.osim";
}
}  // namespace

void claimSessionDirectory(const std::string& dir, bool overwrite) {
    // Its owner and permissions first, before anything else runs (a folder the
    // recorder could not use would otherwise be found only when it starts).
    prepareOutputDirectory(dir);
    std::error_code ec;
    std::vector<fs::path> held;
    // Files only: a link planted in the folder is no recording (the recorder replaces it, never follows it).
    for (const auto& entry : fs::directory_iterator(dir, ec))
        if (entry.symlink_status(ec).type() == fs::file_type::regular && isRecordingFile(entry.path())) held.push_back(entry.path());
    if (held.empty()) return;
    if (!overwrite) {
        std::sort(held.begin(), held.end());
        std::string names;
        for (std::size_t k = 0; k < held.size() && k < 4; ++k) names += (k ? ", " : "") + held[k].filename().string();
        if (held.size() > 4) names += ", ...";
        throw Error("output directory " + dir + " already holds a recording (" + names + "): choose another output.directory, or replace it "
                    "with rtmsk run --overwrite");
    }
    for (const fs::path& f : held)
        if (!fs::remove(f, ec) && ec) throw Error("cannot replace " + f.string() + ": " + ec.message());
}

std::string createSessionDirectory(const std::string& parent) {
    prepareOutputDirectory(parent);
    char stamp[32];
    const std::time_t now = std::time(nullptr);
    std::tm local{};
    localtime_r(&now, &local);
    std::strftime(stamp, sizeof stamp, "%Y-%m-%d_%H-%M-%S", &local);
    for (int k = 1; k < 1000; ++k) {
        const std::string dir = (fs::path(parent) / (std::string(stamp) + (k > 1 ? "_" + std::to_string(k) : ""))).string();
        if (mkdir(dir.c_str(), 0755) == 0) return dir;  // created here, so no other run records into it
        if (errno != EEXIST) throw Error("cannot create the session folder " + dir + ": " + std::strerror(errno));
    }
    throw Error("cannot create a session folder in " + parent + ": 999 sessions started in one second");
}

std::string checkRecordingSpace(const std::string& dir, double bytesPerSecond) {
    std::error_code ec;
    fs::path existing = fs::absolute(dir, ec);
    while (!existing.empty() && !fs::exists(existing, ec)) existing = existing.parent_path();
    const fs::space_info space = fs::space(existing, ec);
    if (ec || !(bytesPerSecond > 0)) return {};
    const double minutes = static_cast<double>(space.available) / bytesPerSecond / 60;
    if (minutes >= kRecordingMarginMinutes) return {};
    char text[256];
    std::snprintf(text, sizeof text, "the disk holding %s has room for %.1f minutes of recording at this rate (%.0f MB free, %.1f MB/min)", dir.c_str(),
                  minutes, static_cast<double>(space.available) / 1e6, bytesPerSecond * 60 / 1e6);
    return text;
}

StreamingTable::StreamingTable(std::string path, const std::string& title, const std::vector<std::string>& labels, bool inDegrees)
    : path_(std::move(path)), numValues_(labels.size()), row_((labels.size() + 1) * (text::kMaxNumberChars + 1) + 1), buffer_(256 * 1024) {
    const std::string partial = path_ + kPartial;
    unlink(partial.c_str());  // a leftover (or a planted link): removed, never followed
    const int fd = open(partial.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd < 0) throw Error(partial + ": cannot create (" + why() + ")");
    file_ = fdopen(fd, "w");
    if (!file_) {
        close(fd);
        throw Error(partial + ": cannot write (" + why() + ")");
    }
    std::setvbuf(file_, buffer_.data(), _IOFBF, buffer_.size());  // before any output, as setvbuf requires
    std::fprintf(file_, "%s\nversion=1\nnRows=", title.c_str());
    rowsFieldOffset_ = std::ftell(file_);
    std::fprintf(file_, "%-*d\nnColumns=%zu\ninDegrees=%s\nendheader\ntime", kRowsFieldWidth, 0, labels.size() + 1, inDegrees ? "yes" : "no");
    for (const auto& l : labels) std::fprintf(file_, "\t%s", l.c_str());
    std::fprintf(file_, "\n");
    std::fflush(file_);
}

StreamingTable::~StreamingTable() {
    if (file_) std::fclose(file_);  // not finished: the .partial stays for finishRecording()
}

void StreamingTable::append(double time, const double* values, const std::vector<double>& scale) {
    // Full precision (the shortest text that reads back exactly), so files can
    // be compared with offline runs to rounding; one write per row.
    char* at = text::formatShortest(row_.data(), time);
    for (std::size_t i = 0; i < numValues_; ++i) {
        *at++ = '\t';
        at = text::formatShortest(at, values[i] * scale[i]);
    }
    *at++ = '\n';
    std::fwrite(row_.data(), 1, static_cast<std::size_t>(at - row_.data()), file_);
    ++rows_;
}

bool StreamingTable::flush() { return std::fflush(file_) == 0 && !std::ferror(file_); }

void StreamingTable::finish() {
    writeRowCount(file_, rowsFieldOffset_, rows_);
    const bool ok = std::fflush(file_) == 0 && fsync(fileno(file_)) == 0;
    std::fclose(file_);
    file_ = nullptr;
    if (!ok) throw Error(path_ + kPartial + ": writing failed (" + why() + ")");
    if (std::rename((path_ + kPartial).c_str(), path_.c_str()) != 0) throw Error(path_ + ": cannot put the recording in place (" + why() + ")");
}

long finishRecording(const std::string& dir) {
    struct Partial {
        std::string path;
        std::string text;
        std::size_t bodyStart = 0;                 // after the column labels line
        std::vector<std::size_t> rowEnds;          // offset after each complete row
        long rowsField = -1;
    };
    std::vector<Partial> tables;
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
        const std::string p = entry.path().string();
        if (p.size() <= std::strlen(kPartial) || p.compare(p.size() - std::strlen(kPartial), std::string::npos, kPartial) != 0) continue;
        if (entry.is_symlink()) continue;  // never ours
        Partial t;
        t.path = p;
        std::ifstream in(p, std::ios::binary);
        t.text.assign(std::istreambuf_iterator<char>(in), {});
        const auto rows = t.text.find("\nnRows=");
        const auto end = t.text.find("\nendheader\n");
        if (rows == std::string::npos || end == std::string::npos) continue;  // not a recorder's table
        t.rowsField = static_cast<long>(rows + 7);
        const auto labelsEnd = t.text.find('\n', end + 11);
        if (labelsEnd == std::string::npos) continue;
        t.bodyStart = labelsEnd + 1;
        for (std::size_t at = t.bodyStart; (at = t.text.find('\n', at)) != std::string::npos; ++at) t.rowEnds.push_back(at + 1);
        tables.push_back(std::move(t));
    }
    if (tables.empty()) return -1;
    // Rows agree by time, not by count: the motion tables hold no row for a
    // frame without a pose. Every table keeps the rows up to the last time
    // all the tables that have rows reached.
    double cut = std::numeric_limits<double>::infinity();
    const auto rowTime = [](const Partial& t, std::size_t row) {
        return std::strtod(t.text.c_str() + (row ? t.rowEnds[row - 1] : t.bodyStart), nullptr);
    };
    for (const Partial& t : tables)
        if (!t.rowEnds.empty()) cut = std::min(cut, rowTime(t, t.rowEnds.size() - 1));
    long mostRows = 0;
    for (Partial& t : tables) {
        std::size_t rows = t.rowEnds.size();
        while (rows > 0 && rowTime(t, rows - 1) > cut) --rows;
        mostRows = std::max(mostRows, static_cast<long>(rows));
        const std::size_t keep = rows ? t.rowEnds[rows - 1] : t.bodyStart;
        if (truncate(t.path.c_str(), static_cast<off_t>(keep)) != 0) throw Error(t.path + ": cannot cut to complete rows (" + why() + ")");
        const int fd = open(t.path.c_str(), O_RDWR | O_NOFOLLOW | O_CLOEXEC);
        std::FILE* f = fd >= 0 ? fdopen(fd, "r+") : nullptr;
        if (!f) {
            if (fd >= 0) close(fd);
            throw Error(t.path + ": cannot complete (" + why() + ")");
        }
        writeRowCount(f, t.rowsField, rows);
        std::fclose(f);
        const std::string final = t.path.substr(0, t.path.size() - std::strlen(kPartial));
        if (std::rename(t.path.c_str(), final.c_str()) != 0) throw Error(final + ": cannot put the recording in place (" + why() + ")");
    }
    return mostRows;
}

}  // namespace rtmsk::pipeline
