// rtmsk_vicon_sdk_check: built only with -DRTMSK_WITH_VICON=ON. It proves a
// lab's DataStream SDK install compiles, links and loads with this build
// (the first step of a Vicon driver plugin, see README.md), and prints the
// SDK version.
#include <DataStreamClient.h>

#include <cstdio>

int main() {
    ViconDataStreamSDK::CPP::Client client;
    const ViconDataStreamSDK::CPP::Output_GetVersion v = client.GetVersion();
    std::printf("Vicon DataStream SDK %u.%u.%u linked and loaded\n", v.Major, v.Minor, v.Point);
    return 0;
}
