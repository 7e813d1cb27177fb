#include "plugins/natnet/pcap_file.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>

namespace rtmsk::natnet {

namespace {

struct Bytes {
    const std::vector<std::uint8_t>& b;
    bool swap = false;
    std::uint32_t u32(std::size_t at) const {
        std::uint32_t v;
        std::memcpy(&v, &b[at], 4);
        return swap ? __builtin_bswap32(v) : v;
    }
    std::uint16_t u16(std::size_t at) const {
        std::uint16_t v;
        std::memcpy(&v, &b[at], 2);
        return swap ? __builtin_bswap16(v) : v;
    }
};

std::uint16_t be16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] << 8 | p[1]); }
std::uint32_t be32(const std::uint8_t* p) { return static_cast<std::uint32_t>(p[0]) << 24 | p[1] << 16 | p[2] << 8 | p[3]; }

// One captured link-layer frame -> a UDP datagram, if it is one.
void takeFrame(std::uint32_t linkType, const std::uint8_t* p, std::size_t n, double time, std::vector<UdpDatagram>& out) {
    std::size_t ip = 0;
    if (linkType == 1) {  // Ethernet
        if (n < 14) return;
        std::size_t at = 12;
        std::uint16_t ethertype = be16(p + at);
        while ((ethertype == 0x8100 || ethertype == 0x88a8) && n >= at + 6) at += 4, ethertype = be16(p + at);
        if (ethertype != 0x0800) return;
        ip = at + 2;
    } else if (linkType == 113) {  // Linux cooked
        if (n < 16 || be16(p + 14) != 0x0800) return;
        ip = 16;
    } else if (linkType == 101 || linkType == 228) {  // raw IPv4
        ip = 0;
    } else if (linkType == 0) {  // BSD loopback: 4-byte family
        ip = 4;
    } else {
        return;
    }
    if (n < ip + 20 || (p[ip] >> 4) != 4) return;
    const std::size_t ihl = static_cast<std::size_t>(p[ip] & 0x0f) * 4;
    const std::size_t total = be16(p + ip + 2);
    if (ihl < 20 || total < ihl + 8 || ip + total > n) return;
    if (p[ip + 9] != 17) return;                         // not UDP
    if ((be16(p + ip + 6) & 0x3fff) != 0) return;        // a fragment
    const std::uint8_t* udp = p + ip + ihl;
    const std::size_t udpLength = be16(udp + 4);
    if (udpLength < 8 || udpLength > total - ihl) return;
    UdpDatagram d;
    d.time = time;
    d.sourceAddress = be32(p + ip + 12);
    d.destinationAddress = be32(p + ip + 16);
    d.sourcePort = be16(udp);
    d.destinationPort = be16(udp + 2);
    d.payload.assign(udp + 8, udp + udpLength);
    out.push_back(std::move(d));
}

}  // namespace

std::vector<UdpDatagram> readUdpDatagrams(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error(path + ": cannot be opened");
    const std::vector<std::uint8_t> b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto fail = [&](std::size_t at, const std::string& what) {
        return std::runtime_error(path + ": byte " + std::to_string(at) + ": " + what);
    };
    if (b.size() < 24) throw fail(0, "too short to be a packet capture");
    std::vector<UdpDatagram> out;
    std::uint32_t magic;
    std::memcpy(&magic, b.data(), 4);
    if (magic == 0xa1b2c3d4 || magic == 0xd4c3b2a1 || magic == 0xa1b23c4d || magic == 0x4d3cb2a1) {  // classic pcap
        Bytes r{b, magic == 0xd4c3b2a1 || magic == 0x4d3cb2a1};
        const double tick = (magic == 0xa1b23c4d || magic == 0x4d3cb2a1) ? 1e-9 : 1e-6;
        const std::uint32_t link = r.u32(20);
        for (std::size_t at = 24; at < b.size();) {
            if (at + 16 > b.size()) throw fail(at, "a record header is cut short");
            const std::uint32_t captured = r.u32(at + 8);
            if (captured > b.size() - at - 16) throw fail(at, "a record is longer than the file");
            takeFrame(link, &b[at + 16], captured, r.u32(at) + r.u32(at + 4) * tick, out);
            at += 16 + captured;
        }
        return out;
    }
    if (magic != 0x0a0d0d0a) throw fail(0, "neither pcapng nor pcap (magic number)");
    Bytes r{b};
    std::vector<std::pair<std::uint32_t, double>> interfaces;  // link type, seconds per tick
    for (std::size_t at = 0; at < b.size();) {
        if (at + 12 > b.size()) throw fail(at, "a block header is cut short");
        std::uint32_t type = r.u32(at);
        if (type == 0x0a0d0d0a) {  // section header: its byte order holds until the next one
            const std::uint32_t order = r.u32(at + 8);
            if (order == 0x4d3c2b1a) r.swap = !r.swap;
            else if (order != 0x1a2b3c4d) throw fail(at, "section header with an unknown byte-order mark");
            interfaces.clear();
            type = r.u32(at);
        }
        const std::uint32_t length = r.u32(at + 4);
        if (length < 12 || length % 4 != 0 || length > b.size() - at) throw fail(at, "block length " + std::to_string(length) + " is impossible");
        if (type == 1) {  // interface description, with if_tsresol
            if (length < 20) throw fail(at, "interface block too short");
            double tick = 1e-6;
            for (std::size_t o = at + 16; o + 4 <= at + length - 4;) {
                const std::uint16_t code = r.u16(o), size = r.u16(o + 2);
                if (code == 0) break;
                if (o + 4 + size > at + length - 4) throw fail(o, "interface option beyond its block");
                if (code == 9 && size >= 1) {
                    const std::uint8_t v = b[o + 4];
                    tick = (v & 0x80) ? std::pow(2.0, -(v & 0x7f)) : std::pow(10.0, -(v & 0x7f));
                }
                o += 4 + ((size + 3u) & ~3u);
            }
            interfaces.emplace_back(r.u16(at + 8), tick);
        } else if (type == 6) {  // enhanced packet
            if (length < 32) throw fail(at, "packet block too short");
            const std::uint32_t interface = r.u32(at + 8);
            const std::uint32_t captured = r.u32(at + 20);
            if (interface >= interfaces.size()) throw fail(at, "packet on an undeclared interface");
            if (captured > length - 32) throw fail(at, "packet longer than its block");
            const std::uint64_t ticks = static_cast<std::uint64_t>(r.u32(at + 12)) << 32 | r.u32(at + 16);
            takeFrame(interfaces[interface].first, &b[at + 28], captured, static_cast<double>(ticks) * interfaces[interface].second, out);
        } else if (type == 3) {  // simple packet: no time stamp
            if (interfaces.empty()) throw fail(at, "packet before any interface");
            const std::uint32_t original = r.u32(at + 8);
            const std::uint32_t captured = original < length - 16 ? original : length - 16;
            takeFrame(interfaces[0].first, &b[at + 12], captured, out.empty() ? 0 : out.back().time, out);
        }
        at += length;
    }
    return out;
}

}  // namespace rtmsk::natnet
