#pragma once
// A named POSIX shared-memory segment with a self-describing header.
//
// Name: /rtmsk.<instance>.<channel>, so two pipelines or test runs never meet.
// Creation: exclusive create, size, pre-fault every page (a memory shortage
// shows at start-up, not in the loop), write header and payload, then publish
// the layout version last; an attacher refuses a segment whose version is not
// yet published. The creator holds a shared flock on the segment for its whole
// life; the kernel drops it when the creator dies, so a later creator can tell
// a stale segment (lock free: replaced) from a live one (lock held: refused).
//
// Why shm_open/mmap rather than Boost.Interprocess: the stale-creator test
// needs flock on the segment's own descriptor, pre-faulting needs
// MAP_POPULATE, and read-only observers need PROT_READ mappings; all three
// are one call each here and hidden behind Boost's abstractions.
#include <sys/types.h>

#include <atomic>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <typeinfo>

namespace rtmsk::shm {

inline constexpr std::uint64_t kMagic = 0x6b736d7472746d72ull;  // "rmtrtmsk"
inline constexpr std::uint32_t kLayoutVersion = 2;  // 2: a queue wakes its consumers by their bit (WakeBlock::asleepMask)

enum class ChannelKind : std::uint32_t { Spsc = 1, Broadcast = 2, WorkQueue = 3, LatestValue = 4, Baton = 5, ReadersAsleep = 6 };
const char* toString(ChannelKind kind);

// What both sides must agree on, byte for byte, to share frames.
struct AbiFingerprint {
    std::uint32_t frameSize = 0, frameAlign = 0, slotSize = 0, slotAlign = 0;
    std::uint64_t frameTypeHash = 0;
    char compiler[48] = {};
    bool operator==(const AbiFingerprint& o) const;
    std::string describe() const;
};

// frameBytes: the frame as the channel carries it, at least sizeof(Frame)
// (a frame type may be a fixed header followed by arrays sized at start-up).
template <class Frame>
AbiFingerprint makeFingerprint(std::uint32_t frameBytes, std::uint32_t slotBytes, std::uint32_t slotAlign) {
    AbiFingerprint f;
    f.frameSize = frameBytes;
    f.frameAlign = alignof(Frame);
    f.slotSize = slotBytes;
    f.slotAlign = slotAlign;
    f.frameTypeHash = std::hash<std::string>{}(typeid(Frame).name());
    const char* id = "gcc " __VERSION__;
    for (std::size_t i = 0; i + 1 < sizeof(f.compiler) && id[i]; ++i) f.compiler[i] = id[i];
    return f;
}

// Bytes of one frame of `frameBytes` rounded up to whole cache lines, so no
// two slots share a line.
inline std::uint32_t roundUpToCacheLine(std::uint64_t bytes) { return static_cast<std::uint32_t>((bytes + 63) / 64 * 64); }

// A writer's next slot, brought into this core's TLB and cache as it
// publishes the last one (after the reader's wake-up, so off the frame's
// path). A ring hands every frame a slot of its own, so with thousands of
// slots each was last touched seconds ago: its page's translation is gone
// too, and under a hypervisor's nested paging that walk, not the copy, is
// what the next frame's write would wait for (tens of microseconds for a
// few-kB frame at 200 frames/s). A load per page does the walk (a prefetch
// alone may not), a prefetch per line fetches the rest; nothing is written,
// and the loads' values are discarded, so a slot a reader still holds is
// safe to touch.
inline void warmSlot(const void* slot, std::uint32_t bytes) {
    const char* p = static_cast<const char*>(slot);
    for (std::uint32_t offset = 0; offset < bytes; offset += 4096) (void)*static_cast<const volatile char*>(p + offset);
    (void)*static_cast<const volatile char*>(p + bytes - 1);
    for (std::uint32_t offset = 0; offset < bytes; offset += 64) __builtin_prefetch(p + offset, 1, 3);
}

// Refuses a frame size a channel of T cannot carry.
template <class T>
std::uint32_t checkFrameBytes(std::uint32_t frameBytes) {
    if (frameBytes < sizeof(T) || frameBytes % 8 != 0)
        throw std::invalid_argument("frame size " + std::to_string(frameBytes) + " B: must be a multiple of 8 and at least " +
                                    std::to_string(sizeof(T)));
    return frameBytes;
}

struct Geometry {
    ChannelKind kind = ChannelKind::Spsc;
    std::uint32_t capacity = 0;  // slots (a power of two for rings)
    std::uint64_t payloadBytes = 0;
};

// An attacher's check of what the creator wrote, before indexing anything by
// it: a power-of-two capacity whose slots fit in the mapped payload.
inline void checkGeometry(const std::string& name, const Geometry& g, std::uint64_t controlBytes, std::uint64_t slotBytes, bool powerOfTwo) {
    const bool shapeOk = g.capacity >= 1 && (!powerOfTwo || (g.capacity & (g.capacity - 1)) == 0);
    if (!shapeOk || controlBytes + std::uint64_t{g.capacity} * slotBytes > g.payloadBytes)
        throw std::runtime_error("shared memory " + name + " is damaged or forged: capacity " + std::to_string(g.capacity) + " of " +
                                 std::to_string(slotBytes) + "-byte slots does not fit its " + std::to_string(g.payloadBytes) + "-byte payload");
}

struct alignas(64) SegmentHeader {
    std::uint64_t magic;
    std::atomic<std::uint32_t> layoutVersion;  // 0 until the segment is complete
    std::uint32_t headerBytes;
    AbiFingerprint abi;
    Geometry geometry;
    std::int32_t creatorPid;
    std::uint64_t creatorStartTime;  // /proc/<pid>/stat start time, to tell a recycled pid
    alignas(64) std::atomic<std::uint64_t> creatorHeartbeatNs;
};
static_assert(std::atomic<std::uint64_t>::is_always_lock_free);
static_assert(std::atomic<std::uint32_t>::is_always_lock_free);

enum class Access { ReadWrite, ReadOnly };

struct CreateOptions {
    bool groupAccess = false;  // 0660 instead of 0600
    bool lockInMemory = false; // mlock the mapping (needs RLIMIT_MEMLOCK)
};

class Segment {
public:
    static std::string nameFor(const std::string& instance, const std::string& channel);

    // Creates the segment, replacing a stale one; refuses a live one.
    static Segment create(const std::string& instance, const std::string& channel, const Geometry& geometry,
                          const AbiFingerprint& abi, const CreateOptions& options = {});
    // Attaches to a complete segment and checks magic, version, kind and ABI.
    static Segment attach(const std::string& instance, const std::string& channel, ChannelKind kind, const AbiFingerprint& abi,
                          Access access);
    // The same checks but the ABI's, for a caller that learns the frame size
    // from the segment and then checks the fingerprint itself.
    static Segment attachUnchecked(const std::string& instance, const std::string& channel, ChannelKind kind, Access access);

    Segment(Segment&& other) noexcept;
    Segment& operator=(Segment&& other) noexcept;
    Segment(const Segment&) = delete;
    Segment& operator=(const Segment&) = delete;
    ~Segment();

    const std::string& getName() const { return name_; }
    SegmentHeader& updHeader() { return *static_cast<SegmentHeader*>(base_); }
    const SegmentHeader& getHeader() const { return *static_cast<const SegmentHeader*>(base_); }
    void* updPayload() { return static_cast<char*>(base_) + getHeader().headerBytes; }
    const void* getPayload() const { return static_cast<const char*>(base_) + getHeader().headerBytes; }
    bool isCreator() const { return creator_; }
    bool isReadOnly() const { return readOnly_; }

    // The creator's liveness: it calls beat() from its loop; others check staleness.
    void beat();
    std::uint64_t getHeartbeatAgeNs() const;
    // True when the creating process has exited (its flock is gone).
    bool isCreatorGone() const;

    // Creator: the last step of creation. Everything written before is visible
    // to any process whose attach() sees the version.
    void publishLayout() {
        // SYNC POINT: release pairs with the acquire load of layoutVersion in attach().
        updHeader().layoutVersion.store(kLayoutVersion, std::memory_order_release);
    }

    // Creator: removes the name now (mappings stay valid until unmapped).
    void unlink();
    // Removes a segment's name, for whoever cleans up after its creator died.
    static void unlinkName(const std::string& instance, const std::string& channel);

private:
    Segment() = default;
    std::string name_;
    int fd_ = -1;
    void* base_ = nullptr;
    std::size_t bytes_ = 0;
    bool creator_ = false, readOnly_ = false;
};

// False once pid has exited, also while it is an unreaped zombie.
bool isProcessAlive(pid_t pid);
// Stopped by a signal or a tracer (SIGSTOP, a debugger): alive, but runs nothing.
bool isProcessStopped(pid_t pid);

// Start time of a process from /proc, 0 if unknown.
std::uint64_t processStartTime(pid_t pid);

}  // namespace rtmsk::shm
