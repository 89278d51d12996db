/* fc_can_link.h - what an agent knows of its neighbours (or of the reference)
 * from the frames it received: the last valid value, its age, lost or alive.
 *
 * A state is valid once every part of one tick has arrived with a good check
 * from a configured neighbour, and no value of it was "not available". The
 * rules, per received message (fc_can_link_accept), in this order:
 *   - state table: the agent's own ID -> own; an ID outside 1..n_agents ->
 *     foreign; an ID not among the neighbours -> not_neighbour; never used;
 *   - a value marked "not available" (out of range at the sender) ->
 *     out_of_range: the frame is dropped, the last valid state stays;
 *   - its tick (the counter mapped to the latest tick <= now + 1: a neighbour
 *     may be one tick ahead) not newer than the last valid state's, or older
 *     than now - 255 -> stale (counted in replayed too); a second copy of a part
 *     already held -> stale
 *     (the first copy wins);
 *   - else the part is held until its tick is complete.
 * At the control instant (fc_can_link_snapshot) each slot takes its newest
 * complete tick <= now and forgets every held tick up to it. A slot with no
 * valid state for more than `timeout` ticks is lost: its weight is 0 until a
 * fresh state arrives (a recovery, counted only after a counted loss). A slot
 * never heard is lost but not counted. At most FC_CAN_LINK_PENDING incomplete
 * ticks are held per slot; a new tick beyond that replaces the oldest.
 *
 * Caller-owned, fixed capacity, no heap: init (validates), reset, accept,
 * snapshot, has_fresh. */
#ifndef PYFC_FC_CAN_LINK_H
#define PYFC_FC_CAN_LINK_H

#include "fc_can.h"

#define FC_CAN_LINK_MAX_SLOTS FC_MAX_NEIGHBOURS
#ifndef FC_CAN_LINK_PENDING
#define FC_CAN_LINK_PENDING 4
#endif
#if FC_CAN_LINK_PENDING < 1 || FC_CAN_LINK_PENDING > 64
#error "FC_CAN_LINK_PENDING must be in 1..64"
#endif
#define FC_CAN_LINK_NEVER (-1000000000L) /* the tick of a slot never heard */
/* Ticks ("now") run from 0 to FC_CAN_LINK_TICK_MAX, so that the ages below fit in a
 * long: 1.1e9 with a 32-bit long (130 days at 100 Hz), about 9.2e18 with 64 bits. */
#define FC_CAN_LINK_TICK_MAX (LONG_MAX + FC_CAN_LINK_NEVER - 1L)

typedef struct {
    int kind;      /* FC_CAN_KIND_STATE: neighbours' states; FC_CAN_KIND_REFERENCE: the master's reference */
    int own;       /* state: this agent's ID, 1..113 */
    int n_agents;  /* state: the network's IDs are 1..n_agents */
    int n_slots;   /* state: 0..FC_CAN_LINK_MAX_SLOTS neighbours; reference: 1 */
    int agent[FC_CAN_LINK_MAX_SLOTS];      /* state: neighbour IDs in slot order */
    fc_real weight[FC_CAN_LINK_MAX_SLOTS]; /* a_ij of each slot, finite >= 0 (reference: unused) */
    long timeout;  /* ticks without a valid value before a slot is lost, >= 1; 0: never lost */
} fc_can_link_config;

typedef struct {
    long accepted, stale, out_of_range, lost_events, recoveries;
    long own, foreign, not_neighbour; /* state tables only */
    long replayed; /* of stale: a tick the slot had already taken (a replay, or a copy arriving after its
                      tick was used), as opposed to a second copy of a part still held */
} fc_can_link_stats;

typedef enum {
    FC_CAN_LINK_ACCEPTED = 0,
    FC_CAN_LINK_STALE = 1,
    FC_CAN_LINK_OUT_OF_RANGE = 2,
    FC_CAN_LINK_OWN = 3,
    FC_CAN_LINK_FOREIGN = 4,
    FC_CAN_LINK_NOT_NEIGHBOUR = 5,
    FC_CAN_LINK_IGNORED = 6 /* another kind of frame, or a part the layout does not have: not counted */
} fc_can_link_outcome;

typedef struct {
    long tick;     /* FC_CAN_LINK_NEVER: a free entry */
    unsigned parts; /* bit p: part p held */
    fc_real value[FC_CAN_MAX_VALUES];
} fc_can_link_pending;

typedef struct {
    fc_can_link_config cfg;
    fc_can_group group; /* the layout of the values (from the codec) */
    fc_real value[FC_CAN_LINK_MAX_SLOTS][FC_CAN_MAX_VALUES]; /* last valid value per slot */
    long tick[FC_CAN_LINK_MAX_SLOTS];                        /* its tick */
    uint8_t lost[FC_CAN_LINK_MAX_SLOTS], counted_lost[FC_CAN_LINK_MAX_SLOTS];
    fc_can_link_pending pending[FC_CAN_LINK_MAX_SLOTS][FC_CAN_LINK_PENDING];
    fc_can_link_stats stats;
} fc_can_link;

/* Checks cfg and takes the group of its kind from the codec; then reset. */
fc_status fc_can_link_init(fc_can_link *lt, const fc_can_link_config *cfg, const fc_can_codec *codec);

/* Forgets every value and held part, zeroes the statistics. */
void fc_can_link_reset(fc_can_link *lt);

/* Takes one decoded message received during tick `now`; returns what became of it
 * (IGNORED, not counted, for a now outside 0..FC_CAN_LINK_TICK_MAX). */
fc_can_link_outcome fc_can_link_accept(fc_can_link *lt, const fc_can_message *msg, long now);

/* The view for the control step of tick `now`: x[n_slots][n_values], a[n_slots]
 * (the weight, 0 when lost), age[n_slots] = now - tick of the value. Any
 * output may be NULL. Advances the loss and recovery bookkeeping. FC_E_CAN_TICK (nothing changed)
 * for a now outside 0..FC_CAN_LINK_TICK_MAX. */
fc_status fc_can_link_snapshot(fc_can_link *lt, long now, fc_real *x, fc_real *a, long *age);

/* 1 when every slot that is not lost and not yet at tick `now` holds all
 * parts of tick `now` (the lockstep wait), else 0. */
int fc_can_link_has_fresh(const fc_can_link *lt, long now);

#endif /* PYFC_FC_CAN_LINK_H */
