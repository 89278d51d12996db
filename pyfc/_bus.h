/* _bus.h - the encoded network at C speed (pyfc run --bus codec) and the fault
 * injector's random draws. Simulation tools, not part of the firmware core
 * (c_core/): the loop drives the core's codec (fc_can), link tables
 * (fc_can_link), controller and plant tick after tick, with the rules of the
 * Python path (pyfc/can: Master, Node, Transmitter) call for call, so that
 * `--bus codec` and `--bus virtual` give the same run bit for bit.
 *
 * pyfc/_build_core.py preprocesses this header with -DPYFC_BUS_CDEF and
 * appends the result to the cffi cdef: below the guard there must be nothing
 * but declarations in the core's own types (no system headers). */
#ifndef PYFC_BUS_H
#define PYFC_BUS_H

#ifndef PYFC_BUS_CDEF
#include "pyfc/fc.h"
#include "_sim.h" /* pyfc_sim_record (in the cdef, _sim.h's declarations come first) */
#endif

/* ---- the random draws: PCG32 (M. E. O'Neill, pcg-random.org, pcg32_random_r,
 * pcg32_srandom_r, pcg32_boundedrand_r): a 64-bit LCG with the XSH-RR output. */
typedef struct {
    uint64_t state, inc;
} pyfc_rng;

/* pcg32_srandom_r(seed, stream): every (seed, agent) pair is its own stream. */
void pyfc_rng_seed(pyfc_rng *r, uint64_t seed, uint64_t stream);
uint32_t pyfc_rng_next(pyfc_rng *r);
/* next() * 2^-32: in [0, 1), exact in double */
double pyfc_rng_uniform(pyfc_rng *r);
/* unbiased in [0, bound), bound >= 1 (rejection, as pcg32_boundedrand_r) */
uint32_t pyfc_rng_below(pyfc_rng *r, uint32_t bound);

typedef struct {
    double loss, corrupt, duplicate; /* probabilities per frame */
} pyfc_fault_rates;

typedef struct {
    int dropped;  /* 1: the frame is lost */
    int flip_bit; /* -1, or the payload bit flipped (bit % 8 of byte bit / 8) */
    int copies;   /* 1, or 2 when duplicated */
} pyfc_fault_draw;

/* The draws for one frame of n_bits payload bits, in this order: loss (only if
 * its rate > 0; a lost frame draws nothing more), corruption (if > 0) and
 * then its bit, duplication (if > 0). */
void pyfc_faults_draw(pyfc_rng *r, const pyfc_fault_rates *f, int n_bits, pyfc_fault_draw *out);

/* ---- the loop */
#define PYFC_BUS_MAX_WINDOWS 16 /* silent windows, and restarts, per agent */
#define PYFC_BUS_QUEUE 512      /* frames in flight per agent: delay <= 100 ticks, <= 2 parts x 2 copies */

enum {
    PYFC_BUS_STAGE_NONE = 0,
    PYFC_BUS_STAGE_REFERENCE = 1, /* the master packs the reference */
    PYFC_BUS_STAGE_STATE = 2,     /* an agent packs its state */
    PYFC_BUS_STAGE_STEP = 3,      /* an agent's controller step */
    PYFC_BUS_STAGE_PLANT = 4,     /* an agent's plant */
    PYFC_BUS_STAGE_BUS = 5        /* the bus or a transmit queue is full */
};

typedef struct {
    long sent, dropped, duplicated, corrupted, silenced, out_of_range;
} pyfc_bus_tx;

typedef struct {
    long frames, sync, crc, dlc, id, auth; /* frames heard; decode failures by status (auth: FC_E_AUTH) */
} pyfc_bus_rx;

typedef struct {
    long due;
    fc_can_frame frame;
} pyfc_bus_queued;

/* One agent as a node on the bus (pyfc/can/node.py, Node). */
typedef struct {
    /* set by the caller */
    int id;                /* CAN agent ID, 1..113 */
    fc_real mu;            /* pinning gain; 0: the reference is not used */
    int n_silent;          /* windows [from, to) s in which nothing is sent */
    double silent_from[PYFC_BUS_MAX_WINDOWS], silent_to[PYFC_BUS_MAX_WINDOWS];
    int n_restarts;        /* times (s, ascending) at which the controller resets */
    double restart_at[PYFC_BUS_MAX_WINDOWS];
    double event_threshold; /* send only when some |x_l - x_l,sent| exceeds it; 0: every tick */
    long event_max_ticks;   /* send at least this often */
    fc_plant_real x[FC_MAX_ORDER]; /* the plant state (the controller and the codec see it as fc_real) */
    pyfc_rng rng;            /* seeded (seed, id) */
    fc_can_link links;       /* the neighbours' states (fc_can_link_init) */
    fc_can_link reference;   /* the master's reference */
    /* kept by the loop (zero at the start) */
    int next_restart;
    int has_sent;
    long last_sent_tick;
    fc_plant_real last_sent[FC_MAX_ORDER];
    int q_head, q_len;
    pyfc_bus_queued queue[PYFC_BUS_QUEUE];
    pyfc_bus_tx tx;
    pyfc_bus_rx rx;
} pyfc_bus_node;

typedef struct {
    int n_agents, order;
    fc_can_codec codec;
    pyfc_fault_rates rates;
    long delay; /* ticks every frame is late */
    int substeps;
    fc_plant_real dt; /* the plant's; the controllers take (fc_real)dt */
    int auth;         /* 1: every frame secured with `secoc` (fc_secoc_init'ed by the caller) */
    fc_secoc secoc;
    long master_sent, master_out_of_range; /* kept by the loop */
} pyfc_bus_net;

/* A frame on the bus this tick, decoded once for every receiver. */
typedef struct {
    fc_can_frame frame;
    int sender; /* node index, -1: the master */
    int status;
    fc_can_message msg;
} pyfc_bus_slot;

/* What a call records, row k for its k-th tick (pyfc/record.py's Chunk layout): _sim.h's
 * pyfc_sim_record, any pointer NULL. */

/* `ticks` control periods from tick first_tick. Per tick, as pyfc/can/inprocess.py:
 *   the master: SYNC, then the reference frames of yr + k * yr_stride;
 *   each node in order: its state frames (unless the event trigger holds them), through
 *     its faults and transmit queue onto the bus;
 *   each node in order: every frame on the bus but its own (decode; SYNC; the reference
 *     and the states into its link tables), a restart if due, the link snapshots,
 *     fc_agent_step, and its plant (fc_plant_rk4 with one agent).
 * The plant's state is fc_plant_real (double in pyfc's builds); the agent packs it, and
 * its controller reads it, rounded to fc_real, as the Python Node does. plant NULL: the
 * plant is the caller's (then ticks must be 1 and the states are not advanced). work: the
 * max agent workspace, fc_real; plant_work: 4 * order + 1 fc_plant_real; u, qu: n_agents.
 * Returns the status; *ticks_done counts the completed ticks, *failed the failing node
 * (-1: the master or none) and *stage where it failed (PYFC_BUS_STAGE_*). */
int pyfc_bus_run(pyfc_bus_net *net, pyfc_bus_node *nodes, fc_agent *agents, const fc_plant *plant,
                 const fc_real *yr, long yr_stride, long first_tick, long ticks, pyfc_bus_slot *bus,
                 int bus_len, fc_real *work, size_t work_len, fc_plant_real *plant_work, size_t plant_work_len,
                 fc_real *u, fc_real *qu, const pyfc_sim_record *rec, long *ticks_done, int *failed, int *stage);

#endif /* PYFC_BUS_H */
