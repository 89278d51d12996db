/* pil_main.c - processor-in-the-loop firmware (docs/pil.md): one agent's
 * controller as a node of the CAN network, its plant on the host.
 *
 * The agent's configuration is generated from a scenario by `pyfc pil`
 * (fw_pil_config.h, pyfc/can/pil.py), the float32 configuration that the
 * host's float32 build runs. Frames come and go through fw_port.h only (here
 * slcan over UART0). Per tick k:
 *   1. SENSOR(k) from the host: x(t_k) as float32; the agent sends its STATE(k)
 *      frames to the network at once (the neighbours need them for their step);
 *   2. neighbours' STATE(k) and the REFERENCE go into the C core's link tables
 *      (fc_can_link, the rules of every pyfc transport), as they arrive;
 *   3. when every live neighbour's state of tick k (and, if pinned, the
 *      reference) is in, or a SYNC of a later tick arrives (the master moved on:
 *      a frame was lost), it steps fc_agent_step and sends ACTUATOR(k): q(u), u.
 * At the host's close ("C") after a run it reports over semihosting (steps,
 * stack high-water mark, UART bytes) and exits. Static memory only. */
#include <stdint.h>

#include "pyfc/fc.h"
#include "fw_startup.h"
#include "fw_port.h"
#include "fw_pil_config.h" /* generated: PIL_*, pil_agent_config, the layouts and link configurations */

#define SLOTS_A (PIL_SLOTS > 0 ? PIL_SLOTS : 1)

static fc_agent agent;
static fc_agent_output out;
static fc_can_codec codec;
static fc_can_link links, reference;
static fc_real work[PIL_WORK_LEN];

static void put_u(uint32_t v)
{
    char b[12];
    int n = 11;
    b[n] = 0;
    do {
        b[--n] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v);
    fw_put(b + n);
}
static void put_kv(const char *k, uint32_t v)
{
    fw_put(k);
    put_u(v);
    fw_put("\n");
}
static void __attribute__((noreturn)) fail(const char *what, long tick, fc_status st)
{
    fw_put("ERROR ");
    fw_put(what);
    fw_put(" tick ");
    put_u((uint32_t)tick);
    fw_put(": ");
    fw_put(fc_status_name((int)st));
    fw_put("\n");
    fw_exit(1);
}

/* ---- instruction-count markers (insncount.c): one window per step ---- */
volatile uint32_t fw_marker;
void fw_bench_begin(void);
void fw_bench_end(void);
void __attribute__((noinline)) fw_bench_begin(void) { fw_marker = 1u; }
void __attribute__((noinline)) fw_bench_end(void) { fw_marker = 2u; }

/* ---- painted stack ---- */
extern uint32_t _ebss, _estack; /* link.ld: the stack lies between them */
#define STACK_PAINT 0x5AA5C33Cu
static void paint_stack(void)
{
    uint32_t sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    for (uint32_t *p = &_ebss; (uintptr_t)p < sp - 64u; p++)
        *p = STACK_PAINT;
}
static uint32_t stack_peak(void)
{
    const uint32_t *p = &_ebss;
    while (p < &_estack && *p == STACK_PAINT)
        p++;
    return (uint32_t)((uintptr_t)&_estack - (uintptr_t)p);
}

static void report(uint32_t steps, uint32_t bad, uint32_t forced)
{
    const fw_port_stats *s = fw_port_get_stats();
    put_kv("pil steps ", steps);
    put_kv("pil stepped_on_later_sync ", forced);
    put_kv("pil frames_refused ", bad);
    put_kv("pil stack_peak ", stack_peak());
    put_kv("pil uart_rx_bytes ", s->rx_bytes);
    put_kv("pil uart_tx_bytes ", s->tx_bytes);
    put_kv("pil port_rx_frames ", s->rx_frames);
    put_kv("pil port_tx_frames ", s->tx_frames);
    put_kv("pil port_errors ", s->errors);
    put_kv("pil links_accepted ", (uint32_t)links.stats.accepted);
    put_kv("pil links_stale ", (uint32_t)links.stats.stale);
    put_kv("pil links_lost_events ", (uint32_t)links.stats.lost_events);
    fw_put("pil done\n");
}

int fw_main(void)
{
    paint_stack();
    fc_status st;
    if ((st = fc_agent_init(&agent, &pil_agent_config)) != FC_OK)
        fail("fc_agent_init", 0, st);
    if (fc_agent_workspace_size(&agent) > PIL_WORK_LEN)
        fail("PIL_WORK_LEN", 0, FC_E_WORKSPACE);
    if ((st = fc_can_codec_init(&codec, &pil_state_layout, &pil_reference_layout)) != FC_OK)
        fail("fc_can_codec_init", 0, st);
    if ((st = fc_can_link_init(&links, &pil_link_config, &codec)) != FC_OK ||
        (st = fc_can_link_init(&reference, &pil_reference_link_config, &codec)) != FC_OK)
        fail("fc_can_link_init", 0, st);
    fw_port_init();
    fw_bench_begin(); /* window 0: the empty marker pair, the overhead to subtract */
    fw_bench_end();
    fw_put("pil ready\n");

    long k = 0; /* the tick to step next */
    int have_sensor = 0, later_sync = 0;
    uint32_t steps = 0, bad = 0, forced = 0;
    fc_real x[PIL_ORDER];
    for (;;) {
        fc_can_frame f;
        const int r = fw_port_poll(&f);
        if (r == FW_PORT_CLOSED && steps > 0) {
            report(steps, bad, forced);
            fw_exit(0);
        }
        if (r != FW_PORT_FRAME)
            continue;
        fc_can_message m;
        long tick;
        if (f.id > FC_CAN_ID_SENSOR && f.id <= FC_CAN_ID_ACTUATOR + FC_CAN_MAX_AGENT) {
            if (fc_can_unpack_pil(PIL_ORDER, &f, &m) != FC_OK || m.kind != FC_CAN_KIND_SENSOR ||
                m.agent != PIL_AGENT || m.invalid || fc_can_counter_tick(m.counter, k, &tick) != FC_OK ||
                tick != k || have_sensor) {
                bad++;
                continue;
            }
            for (int l = 0; l < PIL_ORDER; l++)
                x[l] = m.value[l];
            have_sensor = 1;
            for (int p = 0; p < codec.state.parts; p++) {
                fc_can_frame sf;
                if ((st = fc_can_pack_state(&codec, PIL_AGENT, p, x, (uint8_t)(k & 0xFF), &sf, NULL)) != FC_OK)
                    fail("fc_can_pack_state", k, st);
                if (fw_port_send(&sf) != 0)
                    fail("fw_port_send state", k, FC_E_CAN_ID);
            }
        } else if (fc_can_unpack(&codec, &f, &m) == FC_OK) {
            if (m.kind == FC_CAN_KIND_STATE)
                (void)fc_can_link_accept(&links, &m, k);
            else if (m.kind == FC_CAN_KIND_REFERENCE)
                (void)fc_can_link_accept(&reference, &m, k);
            else if (fc_can_counter_tick(m.counter, k + 128, &tick) == FC_OK && tick > k)
                later_sync = 1; /* SYNC: the master has moved past tick k */
        } else {
            bad++;
            continue;
        }
        if (!have_sensor)
            continue;
        const int complete = (PIL_MU == (fc_real)0 || fc_can_link_has_fresh(&reference, k)) &&
                             fc_can_link_has_fresh(&links, k);
        if (!complete && !later_sync)
            continue;
        forced += !complete;
        fc_real x_nb[SLOTS_A * PIL_ORDER], a_nb[SLOTS_A], yr[PIL_ORDER + 1];
        if ((st = fc_can_link_snapshot(&links, k, x_nb, a_nb, NULL)) != FC_OK ||
            (st = fc_can_link_snapshot(&reference, k, yr, NULL, NULL)) != FC_OK)
            fail("fc_can_link_snapshot", k, st);
        fw_bench_begin();
        st = fc_agent_step(&agent, x, x_nb, a_nb, PIL_MU, yr, PIL_DT, work, PIL_WORK_LEN, &out);
        fw_bench_end();
        if (st != FC_OK)
            fail("fc_agent_step", k, st);
        fc_can_frame af;
        if ((st = fc_can_pack_actuator(PIL_AGENT, out.qu, out.u, (uint8_t)(k & 0xFF), &af)) != FC_OK)
            fail("fc_can_pack_actuator", k, st);
        if (fw_port_send(&af) != 0)
            fail("fw_port_send actuator", k, FC_E_CAN_ID);
        steps++;
        k++;
        have_sensor = later_sync = 0;
    }
}

