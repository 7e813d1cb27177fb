/* rtmsk driver plugin ABI, version 1.4.
 *
 * A driver is a shared library that exports exactly one C symbol,
 *     const rtmsk_driver* rtmsk_driver_entry(void);
 * returning a static descriptor. Every struct carries its own size first, so
 * a host can read an older or newer struct safely; a host refuses a driver
 * whose abi_major differs from its own. Minor versions only append fields.
 *
 * Thread classes (CLAP style): [main] functions are called from the host's
 * control thread, never concurrently with each other; [rt] functions are
 * called from the acquisition process's real-time thread between start() and
 * stop(), and must not block longer than the timeout they are given.
 *
 * Lifecycle: open -> configure* -> start -> read* -> stop -> (start ...) -> close.
 * Errors: functions returning int return 0 on success and a negative value on
 * failure, having written a NUL-terminated message into error[error_size].
 *
 * 1.1 appended: rtmsk_driver_sample.arrival_ns and .lost_frames, and
 * rtmsk_driver.get_status. The host zeroes the sample's fields before each
 * read(), so a 1.0 driver reports "arrival unknown, nothing lost"; a host
 * calls get_status only when the descriptor's struct_size covers it.
 *
 * 1.2 appended orientations (IMUs): rtmsk_driver_info.num_orientations and
 * .orientation_names, rtmsk_driver_sample.orientations. The host zeroes them
 * before start() and each read(), so an older driver reports none.
 * Convention (OpenSense's): per sensor a unit quaternion w, x, y, z giving
 * the sensor frame S in the sensors' own world frame W (R_WS; Hamilton,
 * active); the pipeline turns W into OpenSim's ground with its configured
 * sensor-to-OpenSim rotation. NaN in any part: no orientation this sample.
 *
 * 1.3 appended the IMUs' inertial readings: rtmsk_driver_sample.angular_velocities
 * and .accelerations, per sensor 3 values in the sensor frame S, SI units
 * (rad/s; m/s^2 of specific force, as an accelerometer measures it: +9.81
 * along the sensor's up axis at rest). NULL: the driver delivers none; NaN:
 * none for that sensor this sample. The host zeroes them before each read().
 *
 * 1.4 appended the plates' every analog sample: rtmsk_driver_sample.plate_sample_count,
 * .plate_sample_interval_s and .plate_samples, so that a contact is timed to
 * one analog sample, not to a marker frame. The host zeroes them before each
 * read(): an older driver delivers plates[] alone.
 */
#ifndef RTMSK_DRIVER_H
#define RTMSK_DRIVER_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define RTMSK_DRIVER_ABI_MAJOR 1u
#define RTMSK_DRIVER_ABI_MINOR 4u
#define RTMSK_DRIVER_ENTRY_SYMBOL "rtmsk_driver_entry"

/* What the driver delivers; valid after start(). */
typedef struct rtmsk_driver_info {
    uint32_t struct_size;
    uint32_t num_markers;
    const char* const* marker_names; /* num_markers names, owned by the driver */
    uint32_t num_plates;             /* force plates (0 if none) */
    double nominal_rate_hz;          /* marker frame rate */
    /* 1.2 */
    uint32_t num_orientations;                 /* IMUs (0 if none) */
    const char* const* orientation_names;      /* num_orientations names, e.g. "pelvis_imu", owned by the driver */
} rtmsk_driver_info;

/* One marker frame with the plate loads aligned to it. */
typedef struct rtmsk_driver_sample {
    uint32_t struct_size;
    uint64_t frame_number;   /* the device's own counter */
    double device_time_s;    /* time stamp in the device's clock or file */
    const double* markers;   /* num_markers * 3, metres, NaN where a marker is missing */
    const double* plates;    /* num_plates * 9: force (N), point (m), torque about that point (N m), all in
                                ground: the load the ground applies to the subject */
    /* 1.1 */
    uint64_t arrival_ns;     /* CLOCK_MONOTONIC when the sample's data reached this host (the packet's
                                arrival); 0 when there is no such moment (a file) */
    uint64_t lost_frames;    /* device frames missed since start(), cumulative: gaps in the device's own
                                frame numbers, packets refused as broken */
    /* 1.2 */
    const double* orientations; /* num_orientations * 4: w, x, y, z (see above); NULL only when there are none */
    /* 1.3 */
    const double* angular_velocities; /* num_orientations * 3, rad/s, sensor frame; NULL when not delivered */
    const double* accelerations;      /* num_orientations * 3, m/s^2 (specific force), sensor frame; NULL when not delivered */
    /* 1.4 */
    uint32_t plate_sample_count;      /* plate samples since the previous frame, at most RTMSK_MAX_PLATE_SAMPLES; 0: none */
    double plate_sample_interval_s;   /* the time between two of them (1 / the plates' analog rate) */
    const double* plate_samples;      /* plate_sample_count * num_plates * 9, sample by sample (oldest first), each as
                                         plates[]; sample k taken (plate_sample_count - 1 - k) * plate_sample_interval_s
                                         before device_time_s: the last is the frame's own */
} rtmsk_driver_sample;

#define RTMSK_MAX_PLATE_SAMPLES 64u /* per frame: 64 analog samples a marker frame (e.g. 6.4 kHz at 100 Hz); more is refused */

/* Whether the host's sample reaches `field`: a driver newer than its host
 * writes an appended field only then (the host's struct may stop short). */
#define RTMSK_SAMPLE_HAS(sample, field) \
    ((sample).struct_size >= offsetof(rtmsk_driver_sample, field) + sizeof((sample).field))

enum { RTMSK_READ_SAMPLE = 1, RTMSK_READ_TIMEOUT = 0, RTMSK_READ_END = -1, RTMSK_READ_ERROR = -2 };

typedef struct rtmsk_driver {
    uint32_t struct_size;
    uint32_t abi_major, abi_minor;
    const char* name;    /* e.g. "file-replay" */
    const char* version; /* the driver's own version */

    /* [main] Creates an instance; NULL on failure with the reason in error. */
    void* (*open)(char* error, size_t error_size);
    /* [main] Sets one option before start(); unknown keys must be refused. */
    int (*configure)(void* self, const char* key, const char* value, char* error, size_t error_size);
    /* [main] Opens the device or file and fills info. */
    int (*start)(void* self, rtmsk_driver_info* info, char* error, size_t error_size);
    /* [rt] Waits up to timeout_ns for the next frame. Returns RTMSK_READ_*.
     * The sample's arrays stay valid until the next read() or stop(). */
    int (*read)(void* self, rtmsk_driver_sample* sample, int64_t timeout_ns, char* error, size_t error_size);
    /* [main] Stops delivering; start() may be called again. */
    void (*stop)(void* self);
    /* [main] Frees the instance. */
    void (*close)(void* self);
    /* 1.1 */
    /* [rt] What the driver is doing, in one line a person can act on ("streaming from QTM at
     * 10.0.0.2:22223", "waiting for QTM at 10.0.0.2:22223: connection refused"); NULL when it has
     * nothing to say. Valid until the next call into the driver. The host prints it when it changes. */
    const char* (*get_status)(void* self);
} rtmsk_driver;

typedef const rtmsk_driver* (*rtmsk_driver_entry_fn)(void);

#ifdef __cplusplus
}
#endif

#endif /* RTMSK_DRIVER_H */
