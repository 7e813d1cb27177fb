#pragma once
// UDP datagrams from a packet capture (pcapng, as Wireshark writes it, or
// classic pcap), read without libpcap: the container is small and reading it
// ourselves keeps one less dependency. Ethernet (with VLAN tags), Linux
// cooked, raw IPv4 and BSD loopback links; IPv4 only; fragments and anything
// that is not UDP are skipped. Every length is checked; a broken file throws
// naming the file and the byte offset.
#include <cstdint>
#include <string>
#include <vector>

namespace rtmsk::natnet {

struct UdpDatagram {
    double time = 0;  // capture time, s (the capture's own clock)
    std::uint32_t sourceAddress = 0, destinationAddress = 0;  // host byte order
    std::uint16_t sourcePort = 0, destinationPort = 0;
    std::vector<std::uint8_t> payload;
};

std::vector<UdpDatagram> readUdpDatagrams(const std::string& path);

}  // namespace rtmsk::natnet
