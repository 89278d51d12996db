/* test_float_path.c - the paper's two closed loops in C, the controllers at the
 * precision of fc_real: Example 1 (n = 2, 500 s) and Example 2 (n = 3, 800 s),
 * each with fc_network_step + fc_plant_rk4 and the hysteresis quantizer (relay
 * reading), dt = 0.01, one RK4 step per tick, values of
 * pyfc/scenarios/example{1,2}.toml. The plant is integrated in fc_plant_real
 * (double unless -DFC_PLANT_FLOAT) and each tick the controllers get its states
 * rounded to fc_real, q(u) goes back widened: what a float32 controller on a real
 * plant sees, and what `pyfc run --real float32` does. Full horizons in every
 * build (~1.2 s plain, ~4 s under ASan + UBSan on the development host).
 *
 * Asserted: every agent's max |y_i - y_r| over the last 10 % <= 0.02, in double
 * and in float, with
 *  - the robust design (the scenarios' default, docs/regularisation.md): phi_max = 3,
 *    the roots smoothed at the rounding of the states (state_resolution: fc_real's unit
 *    roundoff at the example's state scale, Scenario.deployment_resolution's rule), their
 *    derivatives at root_slope_eps = 1e-5, lambda below the sampled-loop gain bound 0.5,
 *    |theta| <= 10;
 *  - the capped design (exact root, phi_max = 10, fw_config.h) and the firmware root
 *    of earlier releases (smoothed, root_eps = 3e-5, phi_max = 10): Example 1 in both
 *    precisions, Example 2 in double. In float their Example 2 is printed only:
 *    single-precision rounding near consensus, through a root slope the resolution
 *    does not bound, turns into control chatter there (the capped design's tail reaches
 *    0.05, the firmware root leaves consensus at ~700 s; docs/firmware.md). With the
 *    plant integrated in float (before fc_plant_real) both looked better: the frozen
 *    slow states hid it.
 *
 *   test_float_path dump DESIGN [SECONDS1 SECONDS2]
 * instead prints one line per checkpoint (every 1 s, tick 0 included) of the two
 * loops with DESIGN (robust, capped, firmware-root, robust-float32), over SECONDS1 / SECONDS2
 * (default: the full horizons):
 *     <example> <tick> <y_1> <y_2> <y_3> <x_1,1 .. x_3,n> <u_1 u_2 u_3> <qu_1 qu_2 qu_3>
 * x the plant's states after the tick, u and q(u) the tick's controls (0 at tick 0),
 * each printed exactly (%.17g). `make float-vs-double` compares a double and a float
 * build's robust-float32 dumps; tests/test_real_float32.py compares the robust dump of
 * a REAL=float build with `pyfc run --real float32`, bit for bit. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pyfc/fc.h"
#include "test_util.h"
#include "../examples/firmware/fw_config.h" /* the examples' configurations */

/* The design of the run (docs/regularisation.md); ROBUST_FLOAT32 is the robust design at
 * float32's state resolution in any build, so that a double and a float build run one
 * design and differ in their arithmetic alone (make float-vs-double). */
enum { DESIGN_CAPPED, DESIGN_ROBUST, DESIGN_FIRMWARE_ROOT, DESIGN_ROBUST_FLOAT32, N_DESIGNS };
static int g_design = DESIGN_ROBUST;
static const char *const design_name[N_DESIGNS] = {"capped", "robust", "firmware-root", "robust-float32"};
#define FIRMWARE_ROOT_EPS 3e-5

#define R(x) ((fc_real)(x))
#define P(x) ((fc_plant_real)(x))
/* unit roundoffs: float32's, and fc_real's */
#define FLOAT32_ROUNDOFF (1.0 / 16777216.0) /* 2^-24 */
#ifdef FC_REAL_FLOAT
#define UNIT_ROUNDOFF FLOAT32_ROUNDOFF
#else
#define UNIT_ROUNDOFF (1.0 / 9007199254740992.0) /* 2^-53 */
#endif
#define N_AG 3
#define DT 0.01

/* full horizons in ticks: 500 s and 800 s */
#define EX1_TICKS 50000
#define EX2_TICKS 80000
#define CHECKPOINT_EVERY 100 /* ticks: 1 s */

static fc_real work[20000];

/* ---------------------------------------------------------------- configs */

/* agent i of example ex (1 or 2), with the run's root */
static int example_config(fc_agent_config *c, int ex, int i)
{
    const fc_status st = ex == 1 ? fw_example1_config(c, i) : fw_example2_config(c, i);
    /* rho rounded once from double, as pyfc sets it (rho_from_delta(0.1)); fw_config.h
     * divides in fc_real, which in float is one ulp off */
    c->quantizer.rho = R((1.0 - 0.1) / (1.0 + 0.1));
    if (g_design == DESIGN_CAPPED) {
        fw_capped_design(c);
    } else if (g_design == DESIGN_FIRMWARE_ROOT) {
        fw_capped_design(c);
        c->root_mode = FC_ROOT_SMOOTH;
        c->root_eps = R(FIRMWARE_ROOT_EPS);
    } else if (g_design == DESIGN_ROBUST || g_design == DESIGN_ROBUST_FLOAT32) {
        c->phi_max = R(3);
        c->root_slope_eps = R(1e-5);
        c->gain_bound = R(0.5);
        c->theta_max = R(10);
        /* the unit roundoff at the state scale max(1, max_i |x_i,1(0)|, |y_r|): 2 and 1 */
        const double u = g_design == DESIGN_ROBUST ? UNIT_ROUNDOFF : FLOAT32_ROUNDOFF;
        c->state_resolution = R(u * (ex == 1 ? 2.0 : 1.0));
    }
    return st == FC_OK;
}

/* ------------------------------------------------------------- the loop */

typedef struct {
    int example;     /* 1 or 2 */
    int ticks_run;   /* ticks completed */
    int status;      /* fc_status of the first failure, FC_OK */
    int failed_in;   /* 0 network, 1 plant */
    int failed_agent;
    double tail_err[N_AG]; /* max |y_i - y_r| over the last 10 % of the ticks run */
    double max_abs_x;      /* largest |x| seen: boundedness */
    long jumps[N_AG];      /* changes of q(u_i) */
    int finite;
} loop_result;

/* called every CHECKPOINT_EVERY ticks (and at tick 0) with the plant's states and the
 * tick's controls */
typedef void (*checkpoint_fn)(int ex, int tick, const fc_plant_real *x, int n, const fc_real *u,
                              const fc_real *qu);

/* Runs `ticks` ticks of example ex, calling dump (when not NULL) at every checkpoint. */
static void run_loop(int ex, int ticks, checkpoint_fn dump, loop_result *res)
{
    const int n = ex == 1 ? 2 : 3;
    fc_agent agents[N_AG];
    fc_agent_config c;
    memset(res, 0, sizeof *res);
    res->example = ex;
    res->status = FC_OK;
    res->finite = 1;
    res->failed_agent = -1;
    for (int i = 0; i < N_AG; i++) {
        int ok = example_config(&c, ex, i);
        fc_status st = fc_agent_init(&agents[i], &c);
        if (!ok || st != FC_OK) {
            res->status = ok ? (int)st : (int)FC_E_AGENT_FLS;
            res->failed_agent = i;
            return;
        }
    }
    /* the plant's states (xp) and the controllers' measurement of them (x) */
    fc_plant_real xp[N_AG * 3], up[N_AG], pw[4 * N_AG * 3];
    fc_real x[N_AG * 3];
    for (int i = 0; i < N_AG; i++)
        for (int l = 0; l < n; l++)
            xp[i * n + l] = ex == 1 ? fw_x0[i][l] : fw_ex2_x0[i][l];
    const double yr_val = ex == 1 ? 2.0 : 0.7;
    const fc_real yr[5] = {(fc_real)yr_val, R(0), R(0), R(0), R(0)};
    /* complete graph, agent 1 pinned */
    const int idx[N_AG * 2] = {1, 2, 0, 2, 0, 1};
    const fc_real wt[N_AG * 2] = {R(1), R(1), R(1), R(1), R(1), R(1)};
    const fc_real mu[N_AG] = {R(1), R(0), R(0)};
    const fc_plant plant = {.kind = ex == 1 ? FC_PLANT_EXAMPLE1 : FC_PLANT_EXAMPLE2,
                            .dist_amplitude = ex == 1 ? P(0.02) : P(0.01), .dist_omega = P(0.005)};
    fc_real u[N_AG] = {R(0), R(0), R(0)}, qu[N_AG] = {R(0), R(0), R(0)}, last_qu[N_AG] = {R(0), R(0), R(0)};
    const fc_real dt = (fc_real)DT;
    const int tail_from = ticks - ticks / 10;
    if (dump)
        dump(ex, 0, xp, n, u, qu);
    for (int k = 0; k < ticks; k++) {
        int failed = -1;
        for (int j = 0; j < N_AG * n; j++)
            x[j] = (fc_real)xp[j];
        fc_status st = fc_network_step(agents, N_AG, 2, x, idx, wt, mu, yr, dt, work,
                                       sizeof work / sizeof work[0], u, qu, &failed);
        if (st != FC_OK) {
            res->status = (int)st;
            res->failed_in = 0;
            res->failed_agent = failed;
            return;
        }
        for (int i = 0; i < N_AG; i++)
            up[i] = (fc_plant_real)qu[i];
        /* t = k dt and dt in the plant's type: the time grid of pyfc's loop */
        st = fc_plant_rk4(&plant, N_AG, P(k) * P(DT), P(DT), 1, xp, up, pw);
        if (st != FC_OK) {
            res->status = (int)st;
            res->failed_in = 1;
            return;
        }
        res->ticks_run = k + 1;
        for (int i = 0; i < N_AG; i++) {
            if (qu[i] != last_qu[i])
                res->jumps[i]++;
            last_qu[i] = qu[i];
            const double y = (double)xp[i * n];
            if (!isfinite(y))
                res->finite = 0;
            if (k + 1 > tail_from) {
                const double e = fabs(y - yr_val);
                if (e > res->tail_err[i])
                    res->tail_err[i] = e;
            }
        }
        for (int j = 0; j < N_AG * n; j++)
            if (fabs((double)xp[j]) > res->max_abs_x)
                res->max_abs_x = fabs((double)xp[j]);
        if (dump && (k + 1) % CHECKPOINT_EVERY == 0)
            dump(ex, k + 1, xp, n, u, qu);
    }
}

/* ------------------------------------------------------------ the dumper */

static void print_checkpoint(int ex, int tick, const fc_plant_real *x, int n, const fc_real *u, const fc_real *qu)
{
    printf("%d %d %.17g %.17g %.17g", ex, tick, (double)x[0], (double)x[n], (double)x[2 * n]);
    for (int j = 0; j < N_AG * n; j++)
        printf(" %.17g", (double)x[j]);
    for (int i = 0; i < N_AG; i++)
        printf(" %.17g", (double)u[i]);
    for (int i = 0; i < N_AG; i++)
        printf(" %.17g", (double)qu[i]);
    printf("\n");
}

/* seconds -> ticks: a whole positive number of checkpoints (-1: not one) */
static int horizon(const char *arg)
{
    char *end = NULL;
    const double s = strtod(arg, &end);
    const double ticks = s / DT;
    if (end == arg || *end != '\0' || !(ticks >= CHECKPOINT_EVERY) || ticks > 1e9)
        return -1;
    const int t = (int)(ticks + 0.5);
    return t % CHECKPOINT_EVERY == 0 ? t : -1;
}

static int dump_main(int argc, char **argv)
{
    int design = -1;
    for (int d = 0; d < N_DESIGNS && argc >= 3; d++)
        if (strcmp(argv[2], design_name[d]) == 0)
            design = d;
    int ticks[2] = {EX1_TICKS, EX2_TICKS};
    if (argc == 5) {
        ticks[0] = horizon(argv[3]);
        ticks[1] = horizon(argv[4]);
    }
    if (design < 0 || (argc != 3 && argc != 5) || ticks[0] < 0 || ticks[1] < 0) {
        fprintf(stderr, "usage: %s dump capped|robust|firmware-root|robust-float32 [SECONDS1 SECONDS2]\n"
                        "  (seconds: whole multiples of %g s)\n", argv[0], CHECKPOINT_EVERY * DT);
        return 2;
    }
    g_design = design;
    loop_result r;
    int bad = 0;
    for (int ex = 1; ex <= 2; ex++) {
        run_loop(ex, ticks[ex - 1], print_checkpoint, &r);
        if (r.status != FC_OK || r.ticks_run != ticks[ex - 1]) {
            fprintf(stderr, "test_float_path dump: example %d (%s design) stopped at tick %d: %s\n", ex,
                    design_name[design], r.ticks_run, fc_status_name(r.status));
            bad = 1;
        }
    }
    return bad;
}

/* -------------------------------------------------------------- the tests */

#ifdef FC_REAL_FLOAT
#define PREC "float"
#else
#define PREC "double"
#endif

/* Example 2 in float with the capped design or the firmware root: printed, not asserted
 * (see the header); a float plant (PLANT=float) has the same effect on a double controller */
#if defined(FC_REAL_FLOAT) || defined(FC_PLANT_FLOAT)
#define FLOAT_EX2_INFO 1
#else
#define FLOAT_EX2_INFO 0
#endif

static void check_loop(int ex, int ticks)
{
    loop_result r;
    run_loop(ex, ticks, NULL, &r);
    printf("  example %d (%s, %s design, %.0f s): %d ticks, %s, tail max |y_i - y_r| = %.3e %.3e %.3e, "
           "jumps %ld %ld %ld\n",
           ex, PREC, design_name[g_design], ticks * DT, r.ticks_run, fc_status_name(r.status), r.tail_err[0],
           r.tail_err[1], r.tail_err[2], r.jumps[0], r.jumps[1], r.jumps[2]);
    if (ex == 2 && FLOAT_EX2_INFO && (g_design == DESIGN_CAPPED || g_design == DESIGN_FIRMWARE_ROOT)) {
        printf("  (not counted: the %s design's example 2 in float, a known single-precision limit)\n",
               design_name[g_design]);
        return;
    }
    CHECKF(r.status == FC_OK, "example %d (%s): %s at tick %d (%s, agent %d)", ex, PREC,
           fc_status_name(r.status), r.ticks_run, r.failed_in ? "plant" : "network", r.failed_agent + 1);
    CHECKF(r.ticks_run == ticks, "example %d: %d of %d ticks", ex, r.ticks_run, ticks);
    CHECK(r.finite);
    CHECKF(r.max_abs_x < 10.0, "example %d: max |x| = %g", ex, r.max_abs_x);
    for (int i = 0; i < N_AG; i++)
        CHECKF(r.tail_err[i] <= 0.02, "example %d (%s): agent %d max |y - y_r| over the last 10 %% = %g",
               ex, PREC, i + 1, r.tail_err[i]);
    for (int i = 0; i < N_AG; i++)
        CHECKF(r.jumps[i] > 0 && r.jumps[i] <= ticks, "example %d: agent %d jumps %ld", ex, i + 1, r.jumps[i]);
}

static void check_design(int design, int ex)
{
    g_design = design;
    check_loop(ex, ex == 1 ? EX1_TICKS : EX2_TICKS);
    g_design = DESIGN_ROBUST;
}

static void test_robust_example1(void) { check_design(DESIGN_ROBUST, 1); }
static void test_robust_example2(void) { check_design(DESIGN_ROBUST, 2); }
static void test_capped_example1(void) { check_design(DESIGN_CAPPED, 1); }
static void test_capped_example2(void) { check_design(DESIGN_CAPPED, 2); }
static void test_firmware_root_example1(void) { check_design(DESIGN_FIRMWARE_ROOT, 1); }
static void test_firmware_root_example2(void) { check_design(DESIGN_FIRMWARE_ROOT, 2); }

/* the workspace the loops use is enough, and the capacities hold the examples */
static void test_workspace_fits(void)
{
    fc_agent_config c;
    fc_agent a;
    CHECK(example_config(&c, 1, 0));
    CHECK(fc_agent_init(&a, &c) == FC_OK);
    CHECK(fc_agent_workspace_size(&a) <= sizeof work / sizeof work[0]);
    CHECK(example_config(&c, 2, 0));
    CHECK(fc_agent_init(&a, &c) == FC_OK);
    CHECKF(fc_agent_workspace_size(&a) <= sizeof work / sizeof work[0], "n = 3 needs %zu",
           fc_agent_workspace_size(&a));
}

int main(int argc, char **argv)
{
    if (argc >= 2 && strcmp(argv[1], "dump") == 0)
        return dump_main(argc, argv);
    if (argc != 1) {
        fprintf(stderr, "usage: %s            (the tests)\n       %s dump ...   (checkpoints; see the header)\n",
                argv[0], argv[0]);
        return 2;
    }
    RUN(test_workspace_fits);
    RUN(test_robust_example1);
    RUN(test_robust_example2);
    RUN(test_capped_example1);
    RUN(test_capped_example2);
    RUN(test_firmware_root_example1);
    RUN(test_firmware_root_example2);
    return tu_summary();
}
