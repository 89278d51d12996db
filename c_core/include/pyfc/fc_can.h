/* fc_can.h - the pyfc CAN protocol: frame IDs, value encodings and the codec.
 *
 * Every tick the master sends SYNC (0x080, the CANopen convention) and the
 * reference frames; each agent sends its state frames:
 *
 *   SYNC        0x080                          classic, 1 byte: the counter
 *   reference   0x0F0 + part                   y_r^(k) for the values of the part
 *   state       0x100 + 0x80 part + agent      x_(k+1) of agent 1..113
 *
 * Processor-in-the-loop adds two frames between one agent's controller and the
 * host that simulates its plant (docs/pil.md); they are not network traffic:
 *
 *   sensor      0x200 + agent                  the agent's own x_1..x_n (host -> agent)
 *   actuator    0x280 + agent                  q(u) and u of the agent's step (agent -> host)
 *
 * Both always CAN FD with float32 values (sensor: n values, actuator: q(u)
 * then u), counter, padding, CRC-16, as the float32 encoding lays a group out:
 * the controller must get float32(x), the measurement a float build gets, not
 * x rounded to a network lsb. With CRC-16 no two 11-bit IDs share a check, so
 * the CRC-8 caveat below does not reach them; their IDs sit above every
 * network ID (0x080, 0x0F0-0x0F1, 0x101-0x1F1).
 *
 * A group of values (an agent's n states, or the n + 1 reference derivatives)
 * travels in one of three encodings (fc_can_layout), chosen per group:
 *
 *   FC_CAN_INT16    classic CAN, DLC 8: 3 values per frame, int16 LE, value = raw * lsb[k]
 *   FC_CAN_INT24    classic CAN, DLC 8: 2 values per frame, int24 LE, value = raw * lsb[k]
 *   FC_CAN_FLOAT32  CAN FD, one frame: every value as IEEE-754 binary32 LE
 *
 * Frame layout: the values from byte 0, then the 8-bit tick counter, then
 * zero padding, then the check in the last byte(s). Classic frames: bytes
 * 0..5 values, 6 counter, 7 CRC-8 SAE J1850 (poly 0x1D, init 0xFF, xorout
 * 0xFF). FD frames: 4 n values, the counter, padding, and a CRC-16/CCITT-FALSE
 * (poly 0x1021, init 0xFFFF, xorout 0; AUTOSAR E2E profile 5's CRC) little-
 * endian in the last two bytes; the length is the smallest FD length >= 4 n + 3.
 * Each check covers the 11-bit ID (low byte, then high byte) and every byte
 * before it, so a frame delivered under another ID fails too. (CRC-8 is
 * affine: REFERENCE_0/1 would collide with the classic state IDs of agents
 * 115/114, which is why agents stop at 113.)
 *
 * Out of range (J1939-style reserved code): a value whose raw code does not
 * fit is sent as the reserved code, -2^15 (int16) or -2^23 (int24), outside
 * the symmetric range +-(2^(bits-1) - 1) lsb, or 0xFFFFFFFF (a NaN; J1939's
 * "not available") in float32. The frame still goes out. A receiver decodes
 * the reserved code, and any non-finite float32, as "not available": the
 * value reads 0 and its bit is set in fc_can_message.invalid; it is never a
 * clamped number. A non-finite value to send is a divergence: FC_E_NONFINITE_INPUT. */
#ifndef PYFC_FC_CAN_H
#define PYFC_FC_CAN_H

#include "fc_config.h"
#include "fc_status.h"

#define FC_CAN_ID_SYNC 0x080
#define FC_CAN_ID_REFERENCE 0x0F0
#define FC_CAN_ID_STATE 0x100
#define FC_CAN_STATE_PART_STRIDE 0x80
#define FC_CAN_MAX_AGENT 113
#define FC_CAN_ID_SENSOR 0x200
#define FC_CAN_ID_ACTUATOR 0x280
#define FC_CAN_MAX_PARTS 2
/* values in one group: n <= 4 states, n + 1 <= 5 reference derivatives (int16: 2 frames of 3) */
#define FC_CAN_MAX_VALUES 6
#define FC_CAN_CLASSIC_DLC 8
/* Payload bytes a frame buffer holds: 64 for CAN FD; 8 makes a classic-CAN-only
 * build (a float32 layout then gives FC_E_CAN_FD). */
#ifndef FC_CAN_MAX_DATA
#define FC_CAN_MAX_DATA 64
#endif
#if FC_CAN_MAX_DATA < 8 || FC_CAN_MAX_DATA > 64
#error "FC_CAN_MAX_DATA must be in 8..64"
#endif

typedef enum {
    FC_CAN_KIND_SYNC = 1,
    FC_CAN_KIND_REFERENCE = 2,
    FC_CAN_KIND_STATE = 3,
    FC_CAN_KIND_SENSOR = 4,  /* processor-in-the-loop: fc_can_unpack_pil only */
    FC_CAN_KIND_ACTUATOR = 5
} fc_can_kind;

typedef enum {
    FC_CAN_INT16 = 1,  /* classic, 3 values per frame */
    FC_CAN_INT24 = 2,  /* classic, 2 values per frame, n_values <= 4 */
    FC_CAN_FLOAT32 = 3 /* CAN FD, the whole group in one frame */
} fc_can_encoding;

typedef struct {
    uint32_t id;
    uint8_t dlc; /* data bytes: 0..8 classic, an FD length 0..8, 12, 16, 20, 24, 32, 48, 64 */
    uint8_t fd;  /* 1: a CAN FD frame */
    uint8_t data[FC_CAN_MAX_DATA];
} fc_can_frame;

/* How one group of values is encoded: the caller fills it. */
typedef struct {
    int encoding;                   /* fc_can_encoding */
    int n_values;                   /* 1..FC_CAN_MAX_VALUES (FC_CAN_INT24: 1..4) */
    fc_real lsb[FC_CAN_MAX_VALUES]; /* fixed point: value of one count of value k, finite > 0; float32: unused */
} fc_can_layout;

/* A layout with what init derives from it. */
typedef struct {
    fc_can_layout layout;
    int per_frame; /* values per frame */
    int parts;     /* frames per group: 1..FC_CAN_MAX_PARTS */
    int dlc;       /* data bytes of each frame */
    int fd;        /* 1: CAN FD frames */
} fc_can_group;

typedef struct {
    fc_can_group state;     /* one agent's n states */
    fc_can_group reference; /* y_r .. y_r^(n) */
} fc_can_codec;

/* What a received frame carried. */
typedef struct {
    int kind;        /* fc_can_kind */
    int agent;       /* 1..113 for state frames, else 0 */
    int part;        /* 0..parts-1 for reference and state frames */
    int first;       /* the group's index of value[0] */
    int count;       /* values in this frame */
    uint8_t counter;
    uint8_t invalid; /* bit k: value[k] arrived as "not available" (reads 0) */
    fc_real value[FC_CAN_MAX_VALUES];
} fc_can_message;

/* Validates both layouts (encoding, n_values, lsb, frame length against
 * FC_CAN_MAX_DATA) and derives parts, frame length and format. */
fc_status fc_can_codec_init(fc_can_codec *c, const fc_can_layout *state, const fc_can_layout *reference);

/* The protocol's CRC-8 over the ID and the first len bytes (classic frames); with
 * NULL data or len <= 0, over the ID alone. */
uint8_t fc_can_crc8(uint32_t id, const uint8_t *data, int len);
/* The protocol's CRC-16 over the ID and the first len bytes (FD frames). */
uint16_t fc_can_crc16(uint32_t id, const uint8_t *data, int len);

fc_status fc_can_pack_sync(uint8_t counter, fc_can_frame *out);

/* Frame `part` of a group: yr holds the reference's n + 1 values, x the
 * agent's n states (the layout's n_values). *out_of_range (may be NULL) gets
 * bit k set for each value of the frame sent as "not available". A non-finite
 * value gives FC_E_NONFINITE_INPUT; on any error *out is untouched. */
fc_status fc_can_pack_reference(const fc_can_codec *c, int part, const fc_real *yr, uint8_t counter,
                                fc_can_frame *out, unsigned *out_of_range);
fc_status fc_can_pack_state(const fc_can_codec *c, int agent, int part, const fc_real *x, uint8_t counter,
                            fc_can_frame *out, unsigned *out_of_range);

/* Processor-in-the-loop frames (above). Sensor: x[0..n) of agent 1..113, n in
 * 1..FC_MAX_ORDER; actuator: q(u) and u. A non-finite value gives
 * FC_E_NONFINITE_INPUT, a build without FD buffers of the length FC_E_CAN_FD;
 * *out is untouched on error. */
fc_status fc_can_pack_sensor(int agent, int n, const fc_real *x, uint8_t counter, fc_can_frame *out);
fc_status fc_can_pack_actuator(int agent, fc_real qu, fc_real u, uint8_t counter, fc_can_frame *out);
/* Decodes and checks a sensor frame of n values or an actuator frame:
 * kind, agent, counter and value[] (actuator: value[0] = q(u), value[1] = u);
 * a NaN or infinity reads as "not available" (0, its bit in invalid). Another
 * ID -> FC_E_CAN_ID, wrong length or format -> FC_E_CAN_DLC, failed CRC ->
 * FC_E_CAN_CRC, n outside 1..FC_MAX_ORDER -> FC_E_CAN_VALUES; *msg untouched on error. */
fc_status fc_can_unpack_pil(int n, const fc_can_frame *f, fc_can_message *msg);

/* Decodes and checks a frame: unknown ID -> FC_E_CAN_ID, wrong length or
 * format (classic/FD) -> FC_E_CAN_DLC, failed CRC -> FC_E_CAN_CRC; *msg is
 * untouched on error. */
fc_status fc_can_unpack(const fc_can_codec *c, const fc_can_frame *f, fc_can_message *msg);

/* *tick = the latest tick <= now with that counter modulo 256; FC_E_CAN_TICK
 * (and *tick untouched) when that tick is below LONG_MIN. */
fc_status fc_can_counter_tick(uint8_t counter, long now, long *tick);

#endif /* PYFC_FC_CAN_H */
