/* The C API in a dozen lines: print each frame's sequence and first moment. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rtmsk/client.h"

int main(int argc, char** argv) {
    if (argc > 1 && (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h"))) {
        puts("usage: c_reader [instance (rtmsk)] [frames (10)]\n  prints each frame's sequence, time and first generalized force");
        return 0;
    }
    char error[256];
    rtmsk_client* c = rtmsk_client_open(argc > 1 ? argv[1] : "rtmsk", error, sizeof error);
    if (!c) {
        fprintf(stderr, "c_reader: %s\n", error);
        return 1;
    }
    const int frames = argc > 2 ? atoi(argv[2]) : 10;
    printf("model %s, %u coordinates\n", rtmsk_client_model_name(c), rtmsk_client_num_coordinates(c));
    rtmsk_client_frame f;
    memset(&f, 0, sizeof f);
    f.struct_size = sizeof f;
    for (int n = 0; n < frames && rtmsk_client_wait(c, &f, 2000000000) == RTMSK_CLIENT_FRAME;) {
        if (f.end_of_stream) break;
        printf("%llu %.4f %s=%.3f\n", (unsigned long long)f.sequence, f.time, rtmsk_client_force_name(c, 0), f.tau[0]);
        ++n;
    }
    rtmsk_client_close(c);
    return 0;
}
