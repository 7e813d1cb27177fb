#pragma once
// rtmsk::client::Reader: a feedback process's read-only view of a running
// pipeline. It maps the pipeline's "output" broadcast ring and its "info"
// labels read-only (a write through them faults), keeps its own cursor in its
// own memory, and so can neither slow nor corrupt the pipeline: a reader that
// stalls is lapped and told how many frames it missed.
//
// It survives the pipeline restarting: when the pipeline that wrote its
// segments is gone, the next wait or poll attaches to a new one under the
// same instance name (getLabels() and getLayout() may then change; see
// getGeneration()). Frames are sized when the pipeline starts: a frame is a
// FrameHeader followed by arrays that getLayout().get(frame, Field::Q) finds.
#include <chrono>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "rtmsk/frame_layout.hpp"
#include "rtmsk/pipeline_info.hpp"

namespace rtmsk::client {

using Frame = pipeline::FrameHeader;
using pipeline::Field;
using pipeline::Labels;

// No pipeline runs under that instance name (or it stopped).
class NotRunning : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};


class Reader {
public:
    // Attaches to instance `instance` (as in the TOML's `instance`); throws
    // NotRunning with a message saying so when no pipeline runs.
    explicit Reader(std::string instance);
    ~Reader();
    Reader(Reader&&) noexcept;
    Reader& operator=(Reader&&) noexcept;

    const Labels& getLabels() const;
    // Where each array of an output frame lies; sized by the running pipeline.
    const pipeline::FrameLayout& getLayout() const;
    // Changes every time the reader attaches to a (re)started pipeline.
    std::uint64_t getGeneration() const;

    // The next frame in order, copied; nullptr when none came within
    // `timeout` (or the pipeline is gone and none has started again).
    const Frame* waitNext(std::chrono::nanoseconds timeout);
    // The newest frame, skipping older ones; nullptr if there is none new.
    const Frame* pollLatest();
    // Zero-copy: the next frame in shared memory itself, and its position.
    // Valid while isIntact(position): the writer reuses the slot one ring
    // (4 x channels.capacity frames) later.
    const Frame* peekNext(std::chrono::nanoseconds timeout, std::uint64_t& position);
    bool isIntact(std::uint64_t position) const;

    // Frames the pipeline overwrote before this reader took them.
    std::uint64_t getMissed() const;
    // The pipeline that wrote the attached segments is still running.
    bool isRunning() const;
    const std::string& getInstance() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace rtmsk::client
