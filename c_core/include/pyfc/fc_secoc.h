/* fc_secoc.h - authenticated protocol frames, in the manner of AUTOSAR SecOC.
 *
 * A secured frame is the codec's frame (fc_can.h: values, counter, check)
 * unchanged, then zero padding, then the MAC truncated to mac_bytes (4..16,
 * its first bytes) in the last mac_bytes of a CAN FD frame of the smallest FD
 * length >= inner length + mac_bytes, under the inner frame's ID:
 *
 *   data[0 .. inner-1]     the inner frame (classic or FD), its check included
 *   data[inner .. L-m-1]   zero
 *   data[L-m .. L-1]       MAC[0 .. m-1]
 *
 * MAC input: the 11-bit ID (2 bytes big-endian) || data[0 .. L-m-1] (the inner
 * frame and the padding, so that a flipped padding bit fails too) || the
 * freshness value, the 64-bit tick (8 bytes big-endian). The built-in MAC is
 * AES-128-CMAC (fc_aes.h); a firmware may supply its own (fc_secoc_init_custom).
 *
 * The truncated freshness on the wire is the 8-bit counter the inner frame
 * already carries. The receiver reconstructs the tick as the link table does,
 * the latest tick <= now + 1 with that counter (SYNC: <= now + 128, so that an
 * agent that lags behind the master still recognises its SYNCs), and verifies.
 * A replayed frame thus fails the MAC (256 ticks or more old: the reconstructed
 * tick is another), or verifies with its own old tick, which the link table
 * rejects as stale.
 *
 * Every protocol frame is secured (SYNC, reference, states). Classic CAN has no
 * room: an int16/int24 frame uses all 8 bytes, so a secured classic-encoded
 * frame is an FD frame (16 bytes with the default 8-byte MAC). A classic-only
 * build (FC_CAN_MAX_DATA 8) refuses authentication (FC_E_AUTH_FD).
 *
 * Caller-owned, no heap; every error leaves the outputs untouched. */
#ifndef PYFC_FC_SECOC_H
#define PYFC_FC_SECOC_H

#include "fc_aes.h"
#include "fc_can.h"

#define FC_SECOC_MAC_MIN 4
#define FC_SECOC_MAC_MAX 16
#define FC_SECOC_MAC_DEFAULT 8
#define FC_SECOC_SYNC_AHEAD 128 /* a SYNC's tick may lie up to this far past the receiver's now */
#define FC_SECOC_FRESHNESS 8    /* bytes of the freshness value in the MAC input */

/* A MAC of msg[0..len-1] into mac (16 bytes; the first mac_bytes are sent). Any
 * status but FC_OK is returned by protect/unpack as it is. */
typedef fc_status (*fc_secoc_mac_fn)(void *ctx, const uint8_t *msg, size_t len, uint8_t mac[FC_AES_BLOCK]);

typedef struct {
    int mac_bytes;          /* 4..16 */
    fc_secoc_mac_fn mac_fn; /* NULL: the built-in AES-128-CMAC below */
    void *mac_ctx;
    fc_cmac cmac;
    uint8_t ready;          /* 1 after a successful init */
} fc_secoc;

/* The built-in AES-128-CMAC with a 16-byte key. FC_E_AUTH_MAC_BYTES, FC_E_AUTH_FD
 * (FC_CAN_MAX_DATA cannot hold a secured classic frame), FC_E_NULL. */
fc_status fc_secoc_init(fc_secoc *s, const uint8_t key[FC_AES_KEY], int mac_bytes);

/* A MAC of the firmware's own (e.g. hardware AES-CMAC); fn must not be NULL. */
fc_status fc_secoc_init_custom(fc_secoc *s, fc_secoc_mac_fn fn, void *ctx, int mac_bytes);

/* The secured frame's length for an inner frame of inner_dlc bytes, or -1 when no
 * FD length (<= 64) holds it. */
int fc_secoc_length(int inner_dlc, int mac_bytes);

/* FC_OK when every secured frame of the codec (SYNC, reference, state) fits
 * FC_CAN_MAX_DATA, else FC_E_AUTH_FD. */
fc_status fc_secoc_check_codec(const fc_secoc *s, const fc_can_codec *c);

/* out = the secured frame of `inner` (an fc_can_pack_* frame whose counter is
 * tick mod 256) with freshness `tick` (>= 0, else FC_E_CAN_TICK). */
fc_status fc_secoc_protect(const fc_secoc *s, const fc_can_frame *inner, long tick, fc_can_frame *out);

/* Checks and decodes a secured frame received during tick `now` (0..FC_CAN_LINK_TICK_MAX,
 * else FC_E_CAN_TICK): an ID outside the codec's -> FC_E_CAN_ID; not FD or not the
 * secured length -> FC_E_CAN_DLC; the inner frame's own checks (fc_can_unpack); then
 * the MAC with the reconstructed tick -> FC_E_AUTH. *msg and *tick (may be NULL: the
 * reconstructed freshness) are untouched on error. */
fc_status fc_secoc_unpack(const fc_secoc *s, const fc_can_codec *c, const fc_can_frame *f, long now,
                          fc_can_message *msg, long *tick);

#endif /* PYFC_FC_SECOC_H */
