/* rtmsk client C API: read a running pipeline from any language with a C FFI.
 *
 * The same read-only reader as the C++ rtmsk::client::Reader. All functions
 * are for one thread per reader. Arrays in rtmsk_client_frame point into the
 * reader's own copy of the frame and stay valid until the next wait/poll on
 * that reader. Errors are NUL-terminated messages written into error[size].
 */
#ifndef RTMSK_CLIENT_H
#define RTMSK_CLIENT_H
#include <stddef.h>
#include <stdint.h>
#ifdef __cplusplus
extern "C" {
#endif

typedef struct rtmsk_client rtmsk_client;

typedef struct rtmsk_client_frame {
    uint32_t struct_size;        /* set by the caller: sizeof(rtmsk_client_frame) */
    uint64_t sequence;           /* acquisition's frame counter */
    double time;                 /* device time, s */
    uint32_t num_stamps;         /* the pipeline's time stamps, in path order */
    const uint64_t* stamps_ns;   /* num_stamps, CLOCK_MONOTONIC; names: rtmsk_client_stamp_name() */
    uint32_t num_coordinates, num_joints, num_plates;
    uint32_t converged;          /* IK converged on this frame */
    const double* q_ik;          /* num_coordinates, the IK solution before filtering */
    const double* q;             /* num_coordinates, rad or m (filtered) */
    const double* qd;
    const double* qdd;
    const double* tau;           /* num_coordinates, N m or N */
    const double* joint_moment;  /* 3 * num_joints, child frame, N m */
    const double* joint_center;  /* 3 * num_joints, ground, m */
    const double* plate_loads;   /* 6 * num_plates, filtered force (N) and moment about the ground origin (N m) */
    /* Appended (filled when struct_size holds them; a reader built before them still works): */
    uint32_t valid;              /* 0: too few markers to determine the model; q, qd, qdd, tau, joint loads are NaN */
    uint32_t markers_used, markers_rejected;  /* markers the IK fitted; rejected as outliers */
    double marker_error_rms, marker_error_max;  /* over the markers used, m */
    /* Appended with [muscles] (static optimisation): */
    uint32_t num_actuators;      /* the muscles, then the reserves; 0 when muscles are off */
    uint32_t muscles_converged;  /* 0: static optimisation did not converge on this frame (values are its last iterate) */
    const double* activation;    /* num_actuators: muscle activations, then reserve controls */
    const double* actuator_force; /* num_actuators: N for muscles, N m or N for reserves */
    /* Appended with [joint_reactions]: */
    uint32_t num_reactions;      /* joint reactions; names: rtmsk_client_reaction_name(); 0 when off */
    const double* reactions;     /* 9 * num_reactions: force (N), moment (N m) about the point, the point (m), in the reaction's frame */
    uint32_t num_contacts;       /* knee compartments (medial, lateral per knee); names: rtmsk_client_contact_name() */
    const double* contacts;      /* num_contacts: contact force, N, compressive positive */
    uint32_t end_of_stream;      /* 1: the run's last frame, which carries no values: the pipeline stops */
    /* Appended with [gaps]: */
    uint32_t markers_filled;     /* markers placed by gap filling rather than seen this frame */
    const double* marker_fill;   /* per marker task: 0 seen, 1 filled, 2 missing */
    /* Appended with [gait] and loads.source = "predicted" (doc/kinetics.md): */
    uint32_t num_feet;           /* 2 (right, left; names: rtmsk_client_foot_name()) with gait events, else 0 */
    const double* gait;          /* 3 * num_feet: 1 stance / 0 swing / -1 unknown, s since its last event (-1: none), 1 if its load is predicted */
    const double* foot_loads;    /* 9 * num_feet: predicted force (N), centre of pressure (m), free moment (N m), ground; NaN if not */
} rtmsk_client_frame;

enum { RTMSK_CLIENT_FRAME = 1, RTMSK_CLIENT_TIMEOUT = 0, RTMSK_CLIENT_ERROR = -1 };

/* NULL, with the reason, when no pipeline runs under that instance name. */
rtmsk_client* rtmsk_client_open(const char* instance, char* error, size_t error_size);
void rtmsk_client_close(rtmsk_client* client);

const char* rtmsk_client_model_name(const rtmsk_client* client);
uint32_t rtmsk_client_num_coordinates(const rtmsk_client* client);
const char* rtmsk_client_coordinate_name(const rtmsk_client* client, uint32_t index); /* NULL if out of range */
const char* rtmsk_client_coordinate_unit(const rtmsk_client* client, uint32_t index);
const char* rtmsk_client_force_name(const rtmsk_client* client, uint32_t index);
const char* rtmsk_client_force_unit(const rtmsk_client* client, uint32_t index);
uint32_t rtmsk_client_num_joints(const rtmsk_client* client);
const char* rtmsk_client_joint_name(const rtmsk_client* client, uint32_t index);
uint32_t rtmsk_client_num_stamps(const rtmsk_client* client);
const char* rtmsk_client_stamp_name(const rtmsk_client* client, uint32_t index);
uint32_t rtmsk_client_num_plates(const rtmsk_client* client);
const char* rtmsk_client_plate_body(const rtmsk_client* client, uint32_t index);
int rtmsk_client_find_coordinate(const rtmsk_client* client, const char* name); /* -1 if absent */
int rtmsk_client_find_joint(const rtmsk_client* client, const char* name);
uint32_t rtmsk_client_num_actuators(const rtmsk_client* client);
const char* rtmsk_client_actuator_name(const rtmsk_client* client, uint32_t index);
uint32_t rtmsk_client_num_reactions(const rtmsk_client* client);
const char* rtmsk_client_reaction_name(const rtmsk_client* client, uint32_t index); /* <joint>_on_<body>_in_<frame> */
int rtmsk_client_find_reaction(const rtmsk_client* client, const char* name);
uint32_t rtmsk_client_num_contacts(const rtmsk_client* client);
const char* rtmsk_client_contact_name(const rtmsk_client* client, uint32_t index); /* <knee>_medial, <knee>_lateral */
int rtmsk_client_find_contact(const rtmsk_client* client, const char* name);
uint32_t rtmsk_client_num_feet(const rtmsk_client* client);
const char* rtmsk_client_foot_name(const rtmsk_client* client, uint32_t index); /* "right", "left" */

/* RTMSK_CLIENT_FRAME with the next frame in order, RTMSK_CLIENT_TIMEOUT. */
int rtmsk_client_wait(rtmsk_client* client, rtmsk_client_frame* frame, int64_t timeout_ns);
/* The newest frame, skipping older ones; RTMSK_CLIENT_TIMEOUT if none is new. */
int rtmsk_client_poll_latest(rtmsk_client* client, rtmsk_client_frame* frame);
uint64_t rtmsk_client_missed(const rtmsk_client* client);
int rtmsk_client_is_running(const rtmsk_client* client);

#ifdef __cplusplus
}
#endif
#endif /* RTMSK_CLIENT_H */
