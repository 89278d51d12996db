/* insncount.c - QEMU TCG plugin: count guest instructions, in total and inside
 * windows delimited by two addresses (the first instruction of fw_bench_begin
 * and of fw_bench_end in main.c).  Written against the v1 plugin API of QEMU
 * 7.2 (Debian bookworm ships plugin support in qemu-system-* but no plugins or
 * header, so the few API functions used are declared here).  Adapted from
 * /work/shared/rig/fw/insncount.c: up to MAXWIN windows, a window opened
 * twice without an end is reported as lost.
 *
 *   qemu-system-arm ... -plugin ./insncount.so,start=0xADDR,end=0xADDR -d plugin
 *
 * Prints "insns total N" and one "window K: N" line per window at exit.
 */
#include <inttypes.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* --- the few declarations we need from qemu-plugin.h (API version 1) --- */
typedef uint64_t qemu_plugin_id_t;
typedef struct qemu_info_t qemu_info_t;
struct qemu_plugin_tb;
struct qemu_plugin_insn;
enum qemu_plugin_cb_flags { QEMU_PLUGIN_CB_NO_REGS, QEMU_PLUGIN_CB_R_REGS, QEMU_PLUGIN_CB_RW_REGS };
enum qemu_plugin_op { QEMU_PLUGIN_INLINE_ADD_U64 };
typedef void (*qemu_plugin_udata_cb_t)(qemu_plugin_id_t id, void *userdata);
typedef void (*qemu_plugin_vcpu_udata_cb_t)(unsigned int vcpu_index, void *userdata);
typedef void (*qemu_plugin_vcpu_tb_trans_cb_t)(qemu_plugin_id_t id, struct qemu_plugin_tb *tb);
void qemu_plugin_register_vcpu_tb_trans_cb(qemu_plugin_id_t id, qemu_plugin_vcpu_tb_trans_cb_t cb);
void qemu_plugin_register_vcpu_insn_exec_cb(struct qemu_plugin_insn *insn, qemu_plugin_vcpu_udata_cb_t cb,
                                            enum qemu_plugin_cb_flags flags, void *userdata);
void qemu_plugin_register_vcpu_insn_exec_inline(struct qemu_plugin_insn *insn, enum qemu_plugin_op op,
                                                void *ptr, uint64_t imm);
void qemu_plugin_register_atexit_cb(qemu_plugin_id_t id, qemu_plugin_udata_cb_t cb, void *userdata);
size_t qemu_plugin_tb_n_insns(const struct qemu_plugin_tb *tb);
struct qemu_plugin_insn *qemu_plugin_tb_get_insn(const struct qemu_plugin_tb *tb, size_t idx);
uint64_t qemu_plugin_insn_vaddr(const struct qemu_plugin_insn *insn);
void qemu_plugin_outs(const char *string);
#define EXPORT __attribute__((visibility("default")))
EXPORT int qemu_plugin_version = 1;

/* single vCPU (Cortex-M): plain counters are exact */
static uint64_t insns, start_addr, end_addr, win_open_at;
static bool have_window, in_window;
#define MAXWIN (1u << 17) /* a 500 s PIL run: 50,000 steps */
static uint64_t win[MAXWIN];
static unsigned nwin, nlost;

static void on_start(unsigned int vcpu, void *u)
{
    (void)vcpu; (void)u;
    if (in_window) nlost++;
    in_window = true;
    win_open_at = insns;
}
static void on_end(unsigned int vcpu, void *u)
{
    (void)vcpu; (void)u;
    if (in_window) { if (nwin < MAXWIN) win[nwin++] = insns - win_open_at; else nlost++; }
    in_window = false;
}

static void tb_trans(qemu_plugin_id_t id, struct qemu_plugin_tb *tb)
{
    (void)id;
    size_t n = qemu_plugin_tb_n_insns(tb);
    for (size_t i = 0; i < n; i++) {
        struct qemu_plugin_insn *insn = qemu_plugin_tb_get_insn(tb, i);
        if (have_window) {
            uint64_t va = qemu_plugin_insn_vaddr(insn);
            if (va == start_addr) qemu_plugin_register_vcpu_insn_exec_cb(insn, on_start, QEMU_PLUGIN_CB_NO_REGS, NULL);
            if (va == end_addr) qemu_plugin_register_vcpu_insn_exec_cb(insn, on_end, QEMU_PLUGIN_CB_NO_REGS, NULL);
        }
        qemu_plugin_register_vcpu_insn_exec_inline(insn, QEMU_PLUGIN_INLINE_ADD_U64, &insns, 1);
    }
}

static void at_exit(qemu_plugin_id_t id, void *u)
{
    (void)id; (void)u;
    char line[64];
    snprintf(line, sizeof line, "insns total %" PRIu64 "\n", insns);
    qemu_plugin_outs(line);
    snprintf(line, sizeof line, "windows %u lost %u\n", nwin, nlost);
    qemu_plugin_outs(line);
    for (unsigned k = 0; k < nwin; k++) {
        snprintf(line, sizeof line, "window %u: %" PRIu64 "\n", k, win[k]);
        qemu_plugin_outs(line);
    }
}

EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info, int argc, char **argv)
{
    (void)info;
    for (int i = 0; i < argc; i++) {
        /* thumb symbol addresses have bit 0 set: instructions live at the even address */
        if (!strncmp(argv[i], "start=", 6)) start_addr = strtoull(argv[i] + 6, NULL, 0) & ~1ull;
        else if (!strncmp(argv[i], "end=", 4)) end_addr = strtoull(argv[i] + 4, NULL, 0) & ~1ull;
        else { fprintf(stderr, "insncount: unknown argument %s\n", argv[i]); return -1; }
    }
    have_window = start_addr && end_addr;
    qemu_plugin_register_vcpu_tb_trans_cb(id, tb_trans);
    qemu_plugin_register_atexit_cb(id, at_exit, NULL);
    return 0;
}
