#include "segment.hpp"

#include <errno.h>
#include <fcntl.h>
#include <pwd.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "clock.hpp"

namespace rtmsk::shm {

namespace {
std::runtime_error sysError(const std::string& what) { return std::runtime_error(what + ": " + std::strerror(errno)); }
constexpr std::size_t kHeaderBytes = 4096;
}  // namespace

const char* toString(ChannelKind kind) {
    switch (kind) {
        case ChannelKind::Spsc: return "SPSC ring";
        case ChannelKind::Broadcast: return "broadcast ring";
        case ChannelKind::WorkQueue: return "work-distribution queue";
        case ChannelKind::LatestValue: return "latest-value slot";
        case ChannelKind::Baton: return "baton";
        case ChannelKind::ReadersAsleep: return "broadcast readers' sleep count";
    }
    return "unknown channel";
}

bool AbiFingerprint::operator==(const AbiFingerprint& o) const {
    return frameSize == o.frameSize && frameAlign == o.frameAlign && slotSize == o.slotSize && slotAlign == o.slotAlign &&
           frameTypeHash == o.frameTypeHash && std::strncmp(compiler, o.compiler, sizeof(compiler)) == 0;
}

std::string AbiFingerprint::describe() const {
    std::ostringstream s;
    s << "frame " << frameSize << " B (align " << frameAlign << "), slot " << slotSize << " B (align " << slotAlign << "), type hash "
      << std::hex << frameTypeHash << std::dec << ", " << std::string(compiler, strnlen(compiler, sizeof(compiler)));
    return s.str();
}

namespace {
// The state letter in /proc/<pid>/stat, after the command name (which may
// itself hold a ')'); 0 without such a process, '?' when unreadable.
char readProcessState(pid_t pid) {
    std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
    std::string stat;
    if (!std::getline(in, stat)) return 0;
    const auto close = stat.rfind(')');
    if (close == std::string::npos || close + 2 >= stat.size()) return '?';
    return stat[close + 2];
}
}  // namespace

bool isProcessAlive(pid_t pid) {
    if (pid <= 0) return false;
    if (kill(pid, 0) != 0 && errno == ESRCH) return false;
    const char state = readProcessState(pid);
    return state != 0 && state != 'Z' && state != 'X';
}

bool isProcessStopped(pid_t pid) {
    const char state = pid > 0 ? readProcessState(pid) : 0;
    return state == 'T' || state == 't';
}

std::uint64_t processStartTime(pid_t pid) {
    std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
    std::string stat;
    if (!std::getline(in, stat)) return 0;
    // Field 22 (starttime), counted after the ')' that closes the command name.
    const auto close = stat.rfind(')');
    if (close == std::string::npos) return 0;
    std::istringstream rest(stat.substr(close + 2));
    std::string field;
    for (int i = 3; i <= 22 && rest >> field; ++i)
        if (i == 22) return std::stoull(field);
    return 0;
}

std::string Segment::nameFor(const std::string& instance, const std::string& channel) {
    auto valid = [](const std::string& s) {
        if (s.empty() || s.size() > 100) return false;
        for (char c : s)
            if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
        return true;
    };
    if (!valid(instance) || !valid(channel))
        throw std::invalid_argument("shm names take letters, digits, '_' and '-' only: instance '" + instance + "', channel '" + channel + "'");
    return "/rtmsk." + instance + "." + channel;
}

namespace {
// Who may have created a segment this process trusts: itself, or the user
// named in RTMSK_PIPELINE_USER (a name or a uid) when the pipeline runs as
// another account. Anything else could be forged by another user of the PC.
bool isTrustedOwner(uid_t owner) {
    if (owner == geteuid()) return true;
    const char* configured = std::getenv("RTMSK_PIPELINE_USER");
    if (!configured || !*configured) return false;
    if (const passwd* pw = getpwnam(configured)) return pw->pw_uid == owner;
    char* end = nullptr;
    const unsigned long uid = std::strtoul(configured, &end, 10);
    return end && *end == '\0' && uid == owner;
}

std::string describeUser(uid_t uid) {
    const passwd* pw = getpwuid(uid);
    return "uid " + std::to_string(uid) + (pw ? " (" + std::string(pw->pw_name) + ")" : std::string());
}

std::runtime_error ownedByOtherUser(const std::string& name, uid_t owner) {
    return std::runtime_error("shared memory " + name + " is owned by " + describeUser(owner) + ", not by you (" + describeUser(geteuid()) +
                              "): another user's pipeline uses that instance name. Choose another `instance` in the configuration, "
                              "or have that user (or root) remove /dev/shm" + name + "; set RTMSK_PIPELINE_USER if the pipeline "
                              "deliberately runs as that user");
}

// Owner of a name in /dev/shm without opening it (we may not be allowed to).
bool findOwner(const std::string& name, uid_t& owner) {
    struct stat st{};
    if (stat(("/dev/shm" + name).c_str(), &st) != 0) return false;
    owner = st.st_uid;
    return true;
}
}  // namespace

Segment Segment::create(const std::string& instance, const std::string& channel, const Geometry& geometry, const AbiFingerprint& abi,
                        const CreateOptions& options) {
    Segment s;
    s.name_ = nameFor(instance, channel);
    s.creator_ = true;
    const mode_t mode = options.groupAccess ? 0660 : 0600;
    for (int attempt = 0; attempt < 2; ++attempt) {
        s.fd_ = shm_open(s.name_.c_str(), O_RDWR | O_CREAT | O_EXCL | O_NOFOLLOW, mode);
        if (s.fd_ >= 0) break;
        if (errno != EEXIST) throw sysError("shm_open(" + s.name_ + ")");
        // It exists: another user's (refused), stale (its creator died, lock gone) or live (lock held)?
        uid_t owner = 0;
        if (findOwner(s.name_, owner) && owner != geteuid()) throw ownedByOtherUser(s.name_, owner);
        const int old = shm_open(s.name_.c_str(), O_RDWR | O_NOFOLLOW, 0);
        if (old < 0) continue;  // vanished meanwhile: retry
        if (flock(old, LOCK_EX | LOCK_NB) == 0) {
            close(old);
            shm_unlink(s.name_.c_str());  // stale: its creator is gone
            continue;
        }
        std::string holder = "another process";
        struct stat st{};
        if (fstat(old, &st) == 0 && static_cast<std::size_t>(st.st_size) >= sizeof(SegmentHeader)) {
            if (void* p = mmap(nullptr, sizeof(SegmentHeader), PROT_READ, MAP_SHARED, old, 0); p != MAP_FAILED) {
                // Its header is written after its lock is taken: a creator caught in between has no pid there yet.
                if (const auto pid = static_cast<const SegmentHeader*>(p)->creatorPid; pid > 0) holder = "pid " + std::to_string(pid);
                else holder = "process (one that is still creating it)";
                munmap(p, sizeof(SegmentHeader));
            }
        }
        close(old);
        throw std::runtime_error("shared memory " + s.name_ + " is in use by live " + holder + "; refusing to replace it");
    }
    if (s.fd_ < 0) throw std::runtime_error("shared memory " + s.name_ + ": could not create it");
    // From here on a failure removes the half-made segment: a refused start leaves nothing behind.
    struct UnlinkUnlessDone {
        const std::string& name;
        bool done = false;
        ~UnlinkUnlessDone() {
            if (!done) shm_unlink(name.c_str());
        }
    } cleanup{s.name_};
    if (options.groupAccess) fchmod(s.fd_, mode);  // not reduced by the umask
    // SYNC POINT: this shared lock is released by the kernel when we exit; a
    // later creator's LOCK_EX|LOCK_NB succeeding is how it learns we are gone.
    if (flock(s.fd_, LOCK_SH) != 0) throw sysError("flock(" + s.name_ + ")");
    s.bytes_ = kHeaderBytes + geometry.payloadBytes;
    if (ftruncate(s.fd_, static_cast<off_t>(s.bytes_)) != 0) throw sysError("ftruncate(" + s.name_ + ", " + std::to_string(s.bytes_) + " bytes)");
    // Reserve every page now: tmpfs allocates on first write, and a shortage
    // must be an error at start-up, not a SIGBUS in the loop.
    if (const int rc = posix_fallocate(s.fd_, 0, static_cast<off_t>(s.bytes_)); rc != 0)
        throw std::runtime_error("shared memory " + s.name_ + ": cannot reserve " + std::to_string(s.bytes_ >> 20) + " MiB in /dev/shm (" +
                                 std::strerror(rc) + ")");
    s.base_ = mmap(nullptr, s.bytes_, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_POPULATE, s.fd_, 0);
    if (s.base_ == MAP_FAILED) {
        s.base_ = nullptr;
        throw sysError("mmap(" + s.name_ + ")");
    }
    if (options.lockInMemory && mlock(s.base_, s.bytes_) != 0) throw sysError("mlock(" + s.name_ + ")");
    auto* h = new (s.base_) SegmentHeader{};
    h->magic = kMagic;
    h->headerBytes = kHeaderBytes;
    h->abi = abi;
    h->geometry = geometry;
    h->creatorPid = getpid();
    h->creatorStartTime = processStartTime(getpid());
    h->creatorHeartbeatNs.store(monotonicNanos(), std::memory_order_relaxed);
    cleanup.done = true;
    return s;  // the channel constructs its payload, then calls publishLayout via Channel::create
}

Segment Segment::attach(const std::string& instance, const std::string& channel, ChannelKind kind, const AbiFingerprint& abi,
                        Access access) {
    Segment s = attachUnchecked(instance, channel, kind, access);
    if (!(s.getHeader().abi == abi))
        throw std::runtime_error("shared memory " + s.name_ + " was made for " + s.getHeader().abi.describe() + "; this reader expects " +
                                 abi.describe());
    return s;
}

Segment Segment::attachUnchecked(const std::string& instance, const std::string& channel, ChannelKind kind, Access access) {
    Segment s;
    s.name_ = nameFor(instance, channel);
    s.readOnly_ = access == Access::ReadOnly;
    s.fd_ = shm_open(s.name_.c_str(), (s.readOnly_ ? O_RDONLY : O_RDWR) | O_NOFOLLOW, 0);
    if (s.fd_ < 0) {
        uid_t owner = 0;
        if (errno == EACCES && findOwner(s.name_, owner)) throw ownedByOtherUser(s.name_, owner);
        if (errno == ENOENT) throw std::runtime_error("shared memory " + s.name_ + " does not exist: is the pipeline running?");
        throw sysError("shm_open(" + s.name_ + ")");
    }
    struct stat st{};
    if (fstat(s.fd_, &st) != 0) throw sysError("fstat(" + s.name_ + ")");
    if (!isTrustedOwner(st.st_uid)) throw ownedByOtherUser(s.name_, st.st_uid);
    if (static_cast<std::size_t>(st.st_size) < kHeaderBytes)
        throw std::runtime_error("shared memory " + s.name_ + " is too small to be an rtmsk segment (" + std::to_string(st.st_size) + " bytes)");
    s.bytes_ = static_cast<std::size_t>(st.st_size);
    s.base_ = mmap(nullptr, s.bytes_, s.readOnly_ ? PROT_READ : PROT_READ | PROT_WRITE, MAP_SHARED, s.fd_, 0);
    if (s.base_ == MAP_FAILED) {
        s.base_ = nullptr;
        throw sysError("mmap(" + s.name_ + ")");
    }
    const SegmentHeader& h = s.getHeader();
    if (h.magic != kMagic) throw std::runtime_error("shared memory " + s.name_ + " is not an rtmsk segment (bad magic)");
    // SYNC POINT: acquire pairs with the creator's release store of the version.
    const std::uint32_t version = h.layoutVersion.load(std::memory_order_acquire);
    if (version == 0) throw std::runtime_error("shared memory " + s.name_ + " is still being created");
    if (version != kLayoutVersion)
        throw std::runtime_error("shared memory " + s.name_ + " has layout version " + std::to_string(version) + ", this build reads version " +
                                 std::to_string(kLayoutVersion));
    if (h.geometry.kind != kind)
        throw std::runtime_error("shared memory " + s.name_ + " holds a " + toString(h.geometry.kind) + ", not a " + toString(kind));
    if (h.headerBytes != kHeaderBytes || h.geometry.payloadBytes > s.bytes_ - kHeaderBytes)
        throw std::runtime_error("shared memory " + s.name_ + " is truncated or its header is damaged (" + std::to_string(h.geometry.payloadBytes) +
                                 " payload bytes announced in a mapping of " + std::to_string(s.bytes_) + ")");
    return s;
}

Segment::Segment(Segment&& o) noexcept { *this = std::move(o); }

Segment& Segment::operator=(Segment&& o) noexcept {
    if (this != &o) {
        this->~Segment();
        name_ = std::move(o.name_);
        fd_ = o.fd_;
        base_ = o.base_;
        bytes_ = o.bytes_;
        creator_ = o.creator_;
        readOnly_ = o.readOnly_;
        o.fd_ = -1;
        o.base_ = nullptr;
    }
    return *this;
}

Segment::~Segment() {
    if (base_) munmap(base_, bytes_);
    if (fd_ >= 0) close(fd_);
    base_ = nullptr;
    fd_ = -1;
}

void Segment::beat() { updHeader().creatorHeartbeatNs.store(monotonicNanos(), std::memory_order_relaxed); }

std::uint64_t Segment::getHeartbeatAgeNs() const {
    const std::uint64_t last = getHeader().creatorHeartbeatNs.load(std::memory_order_relaxed), now = monotonicNanos();
    return now > last ? now - last : 0;
}

bool Segment::isCreatorGone() const {
    // A second descriptor's LOCK_EX succeeds only if no creator holds LOCK_SH.
    const int probe = shm_open(name_.c_str(), O_RDONLY, 0);
    if (probe < 0) return true;
    // The name may now belong to a successor's segment: then ours is orphaned.
    struct stat ours{}, named{};
    if (fd_ >= 0 && fstat(fd_, &ours) == 0 && fstat(probe, &named) == 0 && (ours.st_ino != named.st_ino || ours.st_dev != named.st_dev)) {
        close(probe);
        return true;
    }
    const bool gone = flock(probe, LOCK_EX | LOCK_NB) == 0;
    close(probe);  // drops our probe lock at once
    return gone;
}

void Segment::unlinkName(const std::string& instance, const std::string& channel) { shm_unlink(nameFor(instance, channel).c_str()); }

void Segment::unlink() {
    if (creator_) shm_unlink(name_.c_str());
}

}  // namespace rtmsk::shm
