/* fc_can.h - the pyfc CAN protocol: frame IDs and the codec (classic CAN 2.0A).
 *
 * Every tick: the master sends SYNC (0x080, CANopen convention) and the
 * reference frames; each agent sends its state frames. A value frame is 8
 * bytes: three signed 16-bit little-endian values (value = raw * lsb), an
 * 8-bit tick counter, and a CRC-8 (SAE J1850: poly 0x1D, init 0xFF, xorout
 * 0xFF) over the 11-bit ID (low byte, high byte) and bytes 0..6, so a frame
 * delivered under another of the protocol's IDs fails its check too. (The CRC
 * is affine: REFERENCE_0/1 would collide with the state IDs of agents 115/114,
 * which is why agents stop at 113.)
 *
 *   SYNC        0x080                          1 byte: the counter
 *   reference   0x0F0 + part                   y_r^(3 part .. 3 part + 2)
 *   state       0x100 + 0x80 part + agent      x_(3 part + 1 .. 3 part + 3) of agent 1..113
 *
 * So n <= 3 needs one state frame per agent and tick, n = 4 two; the
 * reference (n + 1 values) needs one frame for n <= 2, two for n = 3, 4. */
#ifndef PYFC_FC_CAN_H
#define PYFC_FC_CAN_H

#include "fc_config.h"
#include "fc_status.h"

#define FC_CAN_ID_SYNC 0x080
#define FC_CAN_ID_REFERENCE 0x0F0
#define FC_CAN_ID_STATE 0x100
#define FC_CAN_STATE_PART_STRIDE 0x80
#define FC_CAN_MAX_AGENT 113
#define FC_CAN_VALUES_PER_FRAME 3
#define FC_CAN_MAX_PARTS 2

typedef enum {
    FC_CAN_KIND_SYNC = 1,
    FC_CAN_KIND_REFERENCE = 2,
    FC_CAN_KIND_STATE = 3
} fc_can_kind;

typedef struct {
    uint32_t id;
    uint8_t dlc;
    uint8_t data[8];
} fc_can_frame;

typedef struct {
    fc_real state_lsb;     /* value of one count of a state signal, > 0 */
    fc_real reference_lsb; /* value of one count of a reference signal, > 0 */
} fc_can_codec;

/* What a received frame carried. */
typedef struct {
    int kind;    /* fc_can_kind */
    int agent;   /* 1..127 for state frames, else 0 */
    int part;    /* 0..FC_CAN_MAX_PARTS-1 for reference and state frames */
    uint8_t counter;
    fc_real value[FC_CAN_VALUES_PER_FRAME];
} fc_can_message;

fc_status fc_can_codec_init(fc_can_codec *c, fc_real state_lsb, fc_real reference_lsb);

/* Frames needed for n_values values (1..6): 1 or 2. */
int fc_can_parts(int n_values);

/* The CRC-8 of the protocol over the ID and the first len bytes. */
uint8_t fc_can_crc8(uint32_t id, const uint8_t *data, int len);

fc_status fc_can_pack_sync(uint8_t counter, fc_can_frame *out);

/* values: the part's up to three values (n_values 1..3); unused slots are 0.
 * A value outside the int16 range of its lsb gives FC_E_CAN_RANGE (no frame). */
fc_status fc_can_pack_reference(const fc_can_codec *c, int part, const fc_real *values,
                                int n_values, uint8_t counter, fc_can_frame *out);
fc_status fc_can_pack_state(const fc_can_codec *c, int agent, int part, const fc_real *values,
                            int n_values, uint8_t counter, fc_can_frame *out);

/* Decodes and checks a frame: unknown ID -> FC_E_CAN_ID, wrong length ->
 * FC_E_CAN_DLC, failed CRC -> FC_E_CAN_CRC; *msg is untouched on error. */
fc_status fc_can_unpack(const fc_can_codec *c, const fc_can_frame *f, fc_can_message *msg);

/* Tick of a counter, as the latest tick <= now with that counter modulo 256. */
long fc_can_counter_tick(uint8_t counter, long now);

#endif /* PYFC_FC_CAN_H */
