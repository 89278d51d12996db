/* _bus.c - the encoded network's loop and the fault draws (see _bus.h). Not part of c_core. */
#include <math.h>
#include <stddef.h>

#include "_bus.h"

/* ------------------------------------------------------------------ PCG32 */
uint32_t pyfc_rng_next(pyfc_rng *r)
{
    const uint64_t old = r->state;
    r->state = old * UINT64_C(6364136223846793005) + r->inc;
    const uint32_t xorshifted = (uint32_t)(((old >> 18u) ^ old) >> 27u);
    const uint32_t rot = (uint32_t)(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
}

void pyfc_rng_seed(pyfc_rng *r, uint64_t seed, uint64_t stream)
{
    r->state = 0u;
    r->inc = (stream << 1u) | 1u;
    (void)pyfc_rng_next(r);
    r->state += seed;
    (void)pyfc_rng_next(r);
}

double pyfc_rng_uniform(pyfc_rng *r)
{
    return (double)pyfc_rng_next(r) * (1.0 / 4294967296.0);
}

uint32_t pyfc_rng_below(pyfc_rng *r, uint32_t bound)
{
    if (bound <= 1u)
        return 0u;
    const uint32_t threshold = (uint32_t)(0u - bound) % bound; /* 2^32 mod bound */
    for (;;) {
        const uint32_t x = pyfc_rng_next(r);
        if (x >= threshold)
            return x % bound;
    }
}

void pyfc_faults_draw(pyfc_rng *r, const pyfc_fault_rates *f, int n_bits, pyfc_fault_draw *out)
{
    out->dropped = 0;
    out->flip_bit = -1;
    out->copies = 1;
    if (f->loss > 0.0 && pyfc_rng_uniform(r) < f->loss) {
        out->dropped = 1;
        return;
    }
    if (f->corrupt > 0.0 && pyfc_rng_uniform(r) < f->corrupt)
        out->flip_bit = (int)pyfc_rng_below(r, (uint32_t)(n_bits > 0 ? n_bits : 1));
    if (f->duplicate > 0.0 && pyfc_rng_uniform(r) < f->duplicate)
        out->copies = 2;
}

/* ------------------------------------------------------------------ the loop */
typedef struct {
    pyfc_bus_slot *slot;
    int len, cap;
} bus_t;

static int bus_put(bus_t *b, const fc_can_frame *f, int sender)
{
    if (b->len >= b->cap)
        return 0;
    b->slot[b->len].frame = *f;
    b->slot[b->len].sender = sender;
    b->len++;
    return 1;
}

static int silent_at(const pyfc_bus_node *nd, double t)
{
    for (int w = 0; w < nd->n_silent; w++)
        if (nd->silent_from[w] <= t && t < nd->silent_to[w])
            return 1;
    return 0;
}

/* Transmitter.send: silence, the fault draws per frame, the delay queue, then what is due. */
static int transmit(const pyfc_bus_net *net, pyfc_bus_node *nd, int self, const fc_can_frame *frames, int n,
                    long tick, double t, bus_t *bus)
{
    if (silent_at(nd, t)) {
        nd->tx.silenced += n;
        n = 0;
    }
    for (int j = 0; j < n; j++) {
        pyfc_fault_draw d;
        pyfc_faults_draw(&nd->rng, &net->rates, 8 * frames[j].dlc, &d);
        if (d.dropped) {
            nd->tx.dropped++;
            continue;
        }
        fc_can_frame f = frames[j];
        if (d.flip_bit >= 0) {
            f.data[d.flip_bit / 8] = (uint8_t)(f.data[d.flip_bit / 8] ^ (1u << (d.flip_bit % 8)));
            nd->tx.corrupted++;
        }
        nd->tx.duplicated += d.copies - 1;
        for (int c = 0; c < d.copies; c++) {
            if (nd->q_len >= PYFC_BUS_QUEUE)
                return 0;
            pyfc_bus_queued *q = &nd->queue[(nd->q_head + nd->q_len) % PYFC_BUS_QUEUE];
            q->due = tick + net->delay;
            q->frame = f;
            nd->q_len++;
        }
    }
    /* the delay is the same for every frame, so the queue is in order of due ticks */
    while (nd->q_len > 0 && nd->queue[nd->q_head].due <= tick) {
        if (!bus_put(bus, &nd->queue[nd->q_head].frame, self))
            return 0;
        nd->tx.sent++;
        nd->q_head = (nd->q_head + 1) % PYFC_BUS_QUEUE;
        nd->q_len--;
    }
    return 1;
}

/* Codec._message: the frame as sent, secured when authentication is on */
static fc_status wire(const pyfc_bus_net *net, fc_can_frame *f, long tick)
{
    if (!net->auth)
        return FC_OK;
    fc_can_frame inner = *f;
    return fc_secoc_protect(&net->secoc, &inner, tick, f);
}

/* Node.transmit: the event trigger, the state frames, Transmitter.send. */
static fc_status node_transmit(const pyfc_bus_net *net, pyfc_bus_node *nd, int self, long tick, double t,
                               bus_t *bus, int *stage)
{
    const int order = net->order;
    if (nd->event_threshold > 0.0 && nd->has_sent) { /* in the plant's precision, as Node compares float64 */
        double moved = 0.0;
        for (int l = 0; l < order; l++) {
            const double d = fabs((double)(nd->x[l] - nd->last_sent[l]));
            if (!(d <= moved)) /* NaN-propagating max, like numpy's */
                moved = d;
        }
        if (moved <= nd->event_threshold && tick - nd->last_sent_tick < nd->event_max_ticks) {
            if (transmit(net, nd, self, NULL, 0, tick, t, bus)) /* still releases delayed frames */
                return FC_OK;
            *stage = PYFC_BUS_STAGE_BUS;
            return FC_E_WORKSPACE;
        }
    }
    fc_can_frame frames[FC_CAN_MAX_PARTS];
    fc_real x[FC_MAX_ORDER]; /* the state as the agent's arithmetic holds it */
    for (int l = 0; l < order; l++)
        x[l] = (fc_real)nd->x[l];
    const int parts = net->codec.state.parts;
    long marked = 0;
    for (int p = 0; p < parts; p++) {
        unsigned oor = 0;
        fc_status st = fc_can_pack_state(&net->codec, nd->id, p, x, (uint8_t)(tick & 0xFF), &frames[p], &oor);
        if (st == FC_OK)
            st = wire(net, &frames[p], tick);
        if (st != FC_OK) {
            *stage = PYFC_BUS_STAGE_STATE;
            return st;
        }
        marked += oor != 0;
    }
    nd->tx.out_of_range += marked;
    if (!transmit(net, nd, self, frames, parts, tick, t, bus)) {
        *stage = PYFC_BUS_STAGE_BUS;
        return FC_E_WORKSPACE;
    }
    if (!silent_at(nd, t)) {
        for (int l = 0; l < order; l++)
            nd->last_sent[l] = nd->x[l];
        nd->last_sent_tick = tick;
        nd->has_sent = 1;
    }
    return FC_OK;
}

/* Node.absorb of one frame heard on the bus. */
static void node_absorb(pyfc_bus_node *nd, const pyfc_bus_slot *s, long tick)
{
    nd->rx.frames++;
    if (s->status != FC_OK) {
        if (s->status == FC_E_CAN_CRC)
            nd->rx.crc++;
        else if (s->status == FC_E_AUTH)
            nd->rx.auth++;
        else if (s->status == FC_E_CAN_DLC)
            nd->rx.dlc++;
        else
            nd->rx.id++;
        return;
    }
    if (s->msg.kind == FC_CAN_KIND_SYNC)
        nd->rx.sync++;
    else if (s->msg.kind == FC_CAN_KIND_REFERENCE)
        (void)fc_can_link_accept(&nd->reference, &s->msg, tick);
    else
        (void)fc_can_link_accept(&nd->links, &s->msg, tick);
}

int pyfc_bus_run(pyfc_bus_net *net, pyfc_bus_node *nodes, fc_agent *agents, const fc_plant *plant,
                 const fc_real *yr, long yr_stride, long first_tick, long ticks, pyfc_bus_slot *bus_slots,
                 int bus_len, fc_real *work, size_t work_len, fc_plant_real *plant_work, size_t plant_work_len,
                 fc_real *u, fc_real *qu, const pyfc_sim_record *rec, long *ticks_done, int *failed, int *stage)
{
    if (ticks_done)
        *ticks_done = 0;
    if (failed)
        *failed = -1;
    if (stage)
        *stage = PYFC_BUS_STAGE_NONE;
    if (!net || !nodes || !agents || !yr || !bus_slots || !plant_work || !u || !qu || !failed || !stage ||
        net->n_agents < 1 || net->order < 1 || net->order > FC_MAX_ORDER || first_tick < 0 || ticks < 0 ||
        yr_stride < 0 || bus_len < 1 || (!plant && ticks > 1))
        return (int)FC_E_NULL;
    if (rec && (rec->rules < 0 || rec->rules > FC_MAX_RULES))
        return (int)FC_E_FUZZY_RULES;
    const int N = net->n_agents, order = net->order;
    if (plant) {
        const int plant_states = fc_plant_states(plant); /* 0: fc_plant_rk4 says why */
        if (plant_states != 0 && plant_states != order)
            return (int)FC_E_PLANT_ORDER;
    }
    if (plant_work_len < 4 * (size_t)order + 1)
        return (int)FC_E_WORKSPACE;
    fc_plant_real *held = plant_work + 4 * order; /* q(u) in the plant's scalar */
    const fc_real zeros[FC_MAX_ORDER + 1] = {0};
    const fc_real dt_ctrl = (fc_real)net->dt;
    for (long k = 0; k < ticks; k++) {
        const long tick = first_tick + k;
        const fc_plant_real t = (fc_plant_real)tick * net->dt; /* as Node: k * dt in double */
        const uint8_t counter = (uint8_t)(tick & 0xFF);
        bus_t bus = {bus_slots, 0, bus_len};
        fc_status st;
        /* the master: SYNC and the reference (never faulted) */
        fc_can_frame f;
        (void)fc_can_pack_sync(counter, &f);
        if ((st = wire(net, &f, tick)) != FC_OK) {
            *stage = PYFC_BUS_STAGE_REFERENCE;
            return (int)st;
        }
        int ok = bus_put(&bus, &f, -1);
        for (int p = 0; ok && p < net->codec.reference.parts; p++) {
            unsigned oor = 0;
            st = fc_can_pack_reference(&net->codec, p, yr + k * yr_stride, counter, &f, &oor);
            if (st == FC_OK)
                st = wire(net, &f, tick);
            if (st != FC_OK) {
                *stage = PYFC_BUS_STAGE_REFERENCE;
                return (int)st;
            }
            net->master_out_of_range += oor != 0;
            ok = bus_put(&bus, &f, -1);
        }
        if (!ok) {
            *stage = PYFC_BUS_STAGE_BUS;
            return (int)FC_E_WORKSPACE;
        }
        net->master_sent += 1 + net->codec.reference.parts;
        /* every node sends */
        for (int i = 0; i < N; i++) {
            st = node_transmit(net, &nodes[i], i, tick, (double)t, &bus, stage);
            if (st != FC_OK) {
                *failed = i;
                return (int)st;
            }
        }
        for (int j = 0; j < bus.len; j++) /* decoding is pure: once for every receiver */
            bus_slots[j].status = (int)(net->auth ? fc_secoc_unpack(&net->secoc, &net->codec, &bus_slots[j].frame,
                                                                     tick, &bus_slots[j].msg, NULL)
                                                   : fc_can_unpack(&net->codec, &bus_slots[j].frame, &bus_slots[j].msg));
        /* every node hears the others, steps, and advances its plant */
        for (int i = 0; i < N; i++) {
            pyfc_bus_node *nd = &nodes[i];
            fc_agent *ag = &agents[i];
            for (int j = 0; j < bus.len; j++)
                if (bus_slots[j].sender != i)
                    node_absorb(nd, &bus_slots[j], tick);
            if (nd->next_restart < nd->n_restarts && (double)t >= nd->restart_at[nd->next_restart]) {
                nd->next_restart++;
                fc_agent_reset(ag); /* estimates and quantizer back to their initial values */
            }
            fc_real x_nb[FC_CAN_LINK_MAX_SLOTS * FC_CAN_MAX_VALUES], a_nb[FC_CAN_LINK_MAX_SLOTS];
            fc_real ref[FC_CAN_MAX_VALUES], x[FC_MAX_ORDER];
            (void)fc_can_link_snapshot(&nd->links, tick, x_nb, a_nb, NULL);
            (void)fc_can_link_snapshot(&nd->reference, tick, ref, NULL, NULL);
            for (int l = 0; l < order; l++)
                x[l] = (fc_real)nd->x[l]; /* the measurement: a copy in the double build */
            fc_agent_output out;
            st = fc_agent_step(ag, x, x_nb, a_nb, nd->mu, nd->mu > 0 ? ref : zeros, dt_ctrl, work, work_len, &out);
            if (st != FC_OK) {
                *failed = i;
                *stage = PYFC_BUS_STAGE_STEP;
                return (int)st;
            }
            u[i] = out.u;
            qu[i] = out.qu;
            if (plant) {
                *held = (fc_plant_real)qu[i];
                st = fc_plant_rk4(plant, 1, t, net->dt, net->substeps, nd->x, held, plant_work);
                if (st != FC_OK) {
                    *failed = i;
                    *stage = PYFC_BUS_STAGE_PLANT;
                    return (int)st;
                }
            }
        }
        if (rec) {
            for (int i = 0; i < N; i++) {
                const size_t row = (size_t)k * (size_t)N + (size_t)i;
                if (rec->u)
                    rec->u[row] = (double)u[i];
                if (rec->qu)
                    rec->qu[row] = (double)qu[i];
                for (int l = 0; rec->x && l < order; l++)
                    rec->x[row * (size_t)order + (size_t)l] = (double)nodes[i].x[l];
            }
            pyfc_sim_record_estimates(agents, N, order, rec, k);
        }
        if (ticks_done)
            *ticks_done = k + 1;
    }
    return (int)FC_OK;
}
