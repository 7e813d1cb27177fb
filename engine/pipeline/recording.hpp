#pragma once
// The recorder's files: OpenSim tables written as frames come, so whatever
// was recorded survives whichever process dies.
//
// Each table is written to <name>.partial with its complete OpenSim header,
// whose nRows field is a fixed-width placeholder; finishing patches the count
// and renames the file into place. A recorder that was killed leaves only
// .partial files, which finishRecording() completes: every table is cut to
// the last time all of them hold whole (the motion tables skip frames
// without a pose, so rows agree by time), and nRows says exactly that.
// Rows reach the disk when the recorder flushes all its tables together
// (every 0.1 s): each table buffers more than that between flushes, so the
// tables a killed recorder leaves end at the same frame, and at most the
// last 0.1 s is lost.
//
// Another user of the PC must not redirect the writes: the folder must be
// the writer's own, files are created with O_EXCL | O_NOFOLLOW (a planted
// link is never followed), and the final name is given by rename(), which
// replaces a link rather than writing through it.
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace rtmsk::pipeline {

// Creates the folder if needed; refuses one another user owns or may write into.
void prepareOutputDirectory(const std::string& dir);

// A session is never overwritten by accident: before a run, the folder is
// prepared (prepareOutputDirectory), and a folder that
// already holds a recording (any table rtmsk records, finished or .partial,
// or a calibrated model) is refused, naming it and what it holds, unless
// `overwrite` (rtmsk run --overwrite, output.overwrite), which removes
// those files first.
void claimSessionDirectory(const std::string& dir, bool overwrite);
// output.new_session: a new folder under `parent` (prepared as above),
// named by the local date and time (2026-12-23_16-58-02; "_2" and on when a
// run in the same second has one). Returns its path.
std::string createSessionDirectory(const std::string& parent);
// A warning ("" when there is room) when the disk holding dir has room for
// less than kRecordingMarginMinutes of recording at bytesPerSecond.
inline constexpr double kRecordingMarginMinutes = 30;
std::string checkRecordingSpace(const std::string& dir, double bytesPerSecond);

class StreamingTable {
public:
    StreamingTable(std::string path, const std::string& title, const std::vector<std::string>& labels, bool inDegrees);
    StreamingTable(const StreamingTable&) = delete;
    StreamingTable& operator=(const StreamingTable&) = delete;
    ~StreamingTable();
    void append(double time, const double* values, const std::vector<double>& scale);
    // The rows so far to the file; false when the write failed (a full disk:
    // errno tells why), the file then holding whole rows up to some earlier one.
    bool flush();
    const std::string& getPath() const { return path_; }
    void finish();

private:
    std::string path_;
    std::size_t numValues_;
    std::FILE* file_ = nullptr;
    long rowsFieldOffset_ = 0;
    std::size_t rows_ = 0;
    std::vector<char> row_;     // one row's text, sized for the widest numbers
    std::vector<char> buffer_;  // the FILE's: rows between flushes stay here, not half on disk
};

// Completes every .partial table in dir (see above); returns the rows kept
// by the fullest table (one per frame recorded), or -1 when there was nothing
// to complete.
long finishRecording(const std::string& dir);

}  // namespace rtmsk::pipeline
